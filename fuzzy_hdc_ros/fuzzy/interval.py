"""Scalar interval arithmetic for compiled right-hand sides: one cut ``(lo, hi)`` at a time.

Every function takes and returns plain floats (tuples), so model code stays free of array
views and temporaries (see the performance note in docs/HDC.md). All are inlined into the
caller. Inputs are assumed ordered (``lo <= hi``); outputs are ordered.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def mul(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] * [b]``: min and max of the four endpoint products."""
    p = alo * blo
    q = alo * bhi
    r = ahi * blo
    s = ahi * bhi
    return min(min(p, q), min(r, s)), max(max(p, q), max(r, s))


@njit(cache=True, inline="always")
def scale(c: float, lo: float, hi: float) -> tuple[float, float]:
    """``c * [x]`` for a crisp c; the endpoints swap for c < 0."""
    if c >= 0.0:
        return c * lo, c * hi
    return c * hi, c * lo


@njit(cache=True, inline="always")
def div_pos(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] / [b]`` for a positive interval ``0 < blo <= bhi``."""
    if alo >= 0.0:
        return alo / bhi, ahi / blo
    if ahi <= 0.0:
        return alo / blo, ahi / bhi
    return alo / blo, ahi / blo


@njit(cache=True, inline="always")
def iabs(lo: float, hi: float) -> tuple[float, float]:
    """``|[x]|``: the image of the cut under the absolute value."""
    if lo >= 0.0:
        return lo, hi
    if hi <= 0.0:
        return -hi, -lo
    return 0.0, max(-lo, hi)


@njit(cache=True, inline="always")
def exp_neg(lo: float, hi: float, scale_: float) -> tuple[float, float]:
    """``exp(-[x] / scale_)`` for scale_ > 0: a decreasing map, so the endpoints swap."""
    e_hi = math.exp(-lo / scale_)
    if hi == lo:
        return e_hi, e_hi
    return math.exp(-hi / scale_), e_hi


@njit(cache=True, inline="always")
def signed_sqrt(x: float, dp_lin: float, inv_sqrt_dp: float) -> float:
    """Regularized ``R(x) = sign(x) sqrt(|x|)``: linear ``x / sqrt(dp_lin)`` for |x| < dp_lin.

    Continuous and increasing; ``dp_lin = 0`` is the exact form. ``inv_sqrt_dp`` must be
    ``1 / sqrt(dp_lin)`` (any value when dp_lin = 0).
    """
    ax = abs(x)
    if ax < dp_lin:
        return x * inv_sqrt_dp
    r = math.sqrt(ax)
    return r if x >= 0.0 else -r
