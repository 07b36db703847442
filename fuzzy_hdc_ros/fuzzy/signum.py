"""The continuous fuzzy signum of the seed paper's equation (1), with the corrected trapezoid.

``Sgn(v) = A ⊖ B * vbar`` with ``A = (-1, -1+delta, 1-delta, 1)`` and
``B = (-2/eps, -(2-delta)/eps, -delta/eps, 0)`` for ``|vbar| < eps`` (docs/MODEL.md), crisp
-1 for ``vbar <= -eps`` and crisp +1 for ``vbar >= eps``. ``vbar`` is the midpoint of the
argument's core. With ``eps == 0`` it is the crisp sign of equation (1): -1 for vbar <= 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fuzzy_hdc_ros.errors import InvalidInputError


@njit(cache=True, inline="always")
def sgn_parts(vbar: float, eps: float) -> tuple[int, float, float, float]:
    """What the cuts of Sgn_{eps,delta} at vbar share over the levels, so that a loop over
    the levels has no branch: ``(sign, a, b, c)`` with the r-cut ``(a + w, b - w)``,
    ``w = delta r c``, bit for bit the cuts of :func:`sgn_cut`; ``sign`` is the crisp value
    (+1 or -1, then a = b = sign and c = 0) or 0 when Sgn is fuzzy."""
    if vbar <= -eps:
        return -1, -1.0, -1.0, 0.0
    if vbar >= eps:
        return 1, 1.0, 1.0, 0.0
    s = vbar / eps
    if s >= 0.0:
        return 0, -1.0 + 2.0 * s, 1.0, 1.0 - s
    return 0, -1.0, 1.0 + 2.0 * s, 1.0 + s


@njit(cache=True, inline="always")
def sgn_coeffs(vbar: float, eps: float) -> tuple[float, float, float]:
    """:func:`sgn_parts` without the sign, as ``(a, b, c)`` with the r-cut ``(a + w, c - w)``,
    ``w = delta r b``."""
    _, a, c, b = sgn_parts(vbar, eps)
    return a, b, c


@njit(cache=True)
def sgn_cut(vbar: float, eps: float, delta: float, r: float) -> tuple[float, float]:
    """(lower, upper) of the r-cut of Sgn_{eps,delta} at the crisp point vbar (closed form)."""
    if vbar <= -eps:
        return -1.0, -1.0
    if vbar >= eps:
        return 1.0, 1.0
    s = vbar / eps
    if s >= 0.0:
        w = delta * r * (1.0 - s)
        return -1.0 + 2.0 * s + w, 1.0 - w
    w = delta * r * (1.0 + s)
    return -1.0 + w, 1.0 + 2.0 * s - w


@njit(cache=True, inline="always")
def sgn_pick(
    x: float, eps: float, inv_eps: float, delta: float, r: float, pick: float
) -> tuple[float, float]:
    """The point ``lo + pick (hi - lo)`` of the r-cut of Sgn at the crisp x, and its slope in x.

    The crisp counterpart of :func:`sgn_cut` for one crisp trajectory that keeps the position
    ``pick`` in [0, 1] inside the cut (the attainable set's samples): a continuous, piecewise
    linear, non-decreasing function of x, for loops over samples that compile to vector code
    (``inv_eps = 1 / eps``: a multiplication instead of two divisions). ``eps == 0``: the
    crisp sign (-1 at 0), slope 0.
    """
    if eps == 0.0:
        return (1.0 if x > 0.0 else -1.0), 0.0
    s = min(max(x * inv_eps, -1.0), 1.0)
    q = 1.0 - 2.0 * pick
    dr = delta * r
    pos = s >= 0.0
    # s >= 0: lo = -1 + 2s + w, hi = 1 - w, w = delta r (1 - s); s < 0: w = delta r (1 + s)
    value = -q + (2.0 * s * (1.0 - pick) if pos else 2.0 * s * pick) + dr * (1.0 - abs(s)) * q
    slope = ((2.0 * (1.0 - pick) - dr * q) if pos else (2.0 * pick + dr * q)) * inv_eps
    return value, (slope if abs(x) < eps else 0.0)


@njit(cache=True)
def sgn(v: np.ndarray, eps: float, delta: float, r: np.ndarray, out: np.ndarray) -> None:
    """out = Sgn_{eps,delta}(v) for a fuzzy v, evaluated at the midpoint of v's core."""
    kc = v.shape[0] - 1
    vbar = 0.5 * (v[kc, 0] + v[kc, 1])
    for j in range(r.shape[0]):
        out[j, 0], out[j, 1] = sgn_cut(vbar, eps, delta, r[j])


def check_signum(eps: float, delta: float, allow_crisp: bool = False) -> None:
    """eps > 0 (or == 0 for the crisp sign when allowed) and 0 <= delta <= 1."""
    if not math.isfinite(eps) or eps < 0 or (eps == 0 and not allow_crisp):
        raise InvalidInputError(f"eps must be > 0, got {eps}")
    if not (math.isfinite(delta) and 0.0 <= delta <= 1.0):
        raise InvalidInputError(f"delta must be in [0, 1], got {delta}")
