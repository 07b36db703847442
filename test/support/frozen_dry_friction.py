"""The dry-friction interval right-hand side and the interval product as they were before
their level loop lost its branches (commit 4ce9fe1), frozen: the independent reference of
``test/unit/test_branch_free_levels.py``. Plain Python (no numba): every operation in the
order of the compiled original."""

from __future__ import annotations

import numpy as np

_EPS, _DELTA, _LEVELS = 0, 1, 2
_A, _MU, _D = range(3)


def mul(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """The interval product with its shortcuts for a degenerate nonzero factor."""
    if alo == ahi and alo != 0.0:
        p = alo * blo
        q = alo * bhi
        return min(p, q), max(p, q)
    if blo == bhi and blo != 0.0:
        p = alo * blo
        r = ahi * blo
        return min(p, r), max(p, r)
    p = alo * blo
    q = alo * bhi
    r = ahi * blo
    s = ahi * bhi
    return min(min(p, q), min(r, s)), max(max(p, q), max(r, s))


def sgn_cut(vbar: float, eps: float, delta: float, r: float) -> tuple[float, float]:
    """The r-cut of the fuzzy signum, one branch per case."""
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


def _cut(params: np.ndarray, block: int, j: int, k: int) -> tuple[float, float]:
    i = _LEVELS + k + 2 * (block * k + j)
    return float(params[i]), float(params[i + 1])


def rhs(t: float, x: np.ndarray, inputs: np.ndarray, params: np.ndarray, comp: int,
        out: np.ndarray) -> None:  # fmt: skip
    """y' = v; v' = u + d - a v - mu Sgn(v) - y, level-wise, as before."""
    k = x.shape[1]
    if comp != 1:
        for j in range(k):
            out[0, j, 0] = x[1, j, 0]
            out[0, j, 1] = x[1, j, 1]
    if comp != 0:
        eps, delta = float(params[_EPS]), float(params[_DELTA])
        u = float(inputs[0])
        vbar = 0.5 * (float(x[1, k - 1, 0]) + float(x[1, k - 1, 1]))
        for j in range(k):
            s_lo, s_hi = sgn_cut(vbar, eps, delta, float(params[_LEVELS + j]))
            a_lo, a_hi = _cut(params, _A, j, k)
            mu_lo, mu_hi = _cut(params, _MU, j, k)
            d_lo, d_hi = _cut(params, _D, j, k)
            ms_lo, ms_hi = mul(mu_lo, mu_hi, s_lo, s_hi)
            av_lo, av_hi = mul(a_lo, a_hi, float(x[1, j, 0]), float(x[1, j, 1]))
            ud_lo = u if d_lo == 0.0 else u + d_lo
            ud_hi = u if d_hi == 0.0 else u + d_hi
            out[1, j, 0] = ud_lo - ms_hi - av_hi - float(x[0, j, 1])
            out[1, j, 1] = ud_hi - ms_lo - av_lo - float(x[0, j, 0])
