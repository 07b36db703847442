"""A dense reference of dry friction's attainable set: plain numpy, written from equation (2)
and equation (1)'s signum (docs/MODEL.md), nothing from the package.

Every grid point (a, mu, d, pick) is one crisp trajectory of ``y' = v``,
``v' = u(t) + d - a v - mu S(v) - y`` with S the point ``lo + pick (hi - lo)`` of the
signum's r-cut at v, integrated by the trapezoidal rule with the implicit equation for the
new velocity solved exactly: S is linear on each of its four pieces (v < -eps, -eps <= v < 0,
0 <= v < eps, v >= eps), so each piece gives a linear equation, and the solution is the one
that lies in its piece (S is non-decreasing, so there is one).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _pieces(eps, delta, r, pick):
    """S = alpha + beta v on the two inner pieces (v < 0 and v >= 0)."""
    q = 1.0 - 2.0 * pick
    dr = delta * r
    alpha = -q + dr * q
    return alpha, (2.0 * pick + dr * q) / eps, alpha, (2.0 * (1.0 - pick) - dr * q) / eps


def trajectories(
    a,
    mu,
    d,
    pick,
    r,
    y0,
    v0,
    u: Callable[[float], float],
    h: float,
    n: int,
    every: int,
    eps: float,
    delta: float,
) -> np.ndarray:
    """(n // every + 1, 2, S): y and v of every grid point, every ``every`` steps."""
    a_neg, b_neg, a_pos, b_pos = _pieces(eps, delta, r, pick)
    y = np.array(y0, dtype=float) * np.ones_like(a)
    v = np.array(v0, dtype=float) * np.ones_like(a)

    def sgn(v):
        inner = np.where(v < 0, a_neg + b_neg * v, a_pos + b_pos * v)
        return np.where(v <= -eps, -1.0, np.where(v >= eps, 1.0, inner))

    out = [np.stack([y, v])]
    t = 0.0
    f0 = u(t) + d - a * v - mu * sgn(v) - y
    c = 1.0 + 0.5 * h * a + 0.25 * h * h
    m = 0.5 * h * mu
    for i in range(n):
        t1 = t + h
        # v1 c + m S(v1) = v + h/2 f0 + h/2 (u1 + d - y - h/2 v)   (y1 = y + h/2 (v + v1))
        rhs = v + 0.5 * h * f0 + 0.5 * h * (u(t1) + d - y - 0.5 * h * v)
        low, high = (rhs + m) / c, (rhs - m) / c
        neg = (rhs - m * a_neg) / (c + m * b_neg)
        pos = (rhs - m * a_pos) / (c + m * b_pos)
        v1 = np.where(low <= -eps, low, np.where(high >= eps, high,
                      np.where((neg > -eps) & (neg < 0), neg, pos)))  # fmt: skip
        y = y + 0.5 * h * (v + v1)
        v, t = v1, t1
        f0 = u(t) + d - a * v - mu * sgn(v) - y
        if (i + 1) % every == 0:
            out.append(np.stack([y, v]))
    return np.array(out)
