"""The interval arithmetic of one alpha-cut ``(lo, hi)``: the one implementation that the
models' right-hand sides, the solver's Euler branches and :class:`~.number.FuzzyNumber` run.

Every function takes and returns plain floats (tuples), so compiled code stays free of
array views and temporaries; all are inlined into the caller. Inputs are assumed ordered
(``lo <= hi``); outputs are ordered, except the two differences (:func:`hdiff`,
:func:`branch_ii`), whose order is what decides whether the difference exists.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def add(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] + [b]``: endpoint by endpoint (widths add)."""
    return alo + blo, ahi + bhi


@njit(cache=True, inline="always")
def sub(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] - [b] = [a] + (-1)[b]``: ``(a_- - b_+, a_+ - b_-)``, widths add (never the
    Hukuhara difference)."""
    return alo - bhi, ahi - blo


@njit(cache=True, inline="always")
def hdiff(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """The cut of the Hukuhara difference ``a ⊖ b``: ``(a_- - b_-, a_+ - b_+)``; it is a
    cut only when the result is ordered (and, over all levels, nested)."""
    return alo - blo, ahi - bhi


@njit(cache=True, inline="always")
def ghdiff(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """The generalized Hukuhara difference of two cuts (Stefanini 2010): the ordered pair of
    the two endpoint differences; it always exists for intervals."""
    p = alo - blo
    q = ahi - bhi
    return min(p, q), max(p, q)


@njit(cache=True, inline="always")
def branch_ii(xlo: float, xhi: float, glo: float, ghi: float) -> tuple[float, float]:
    """The cut of ``x ⊖ (-1) g``, the Euler branch (ii): ``(x_- + g_+, x_+ + g_-)``; the width
    shrinks by the width of g. Ordered (and nested over the levels) only when it exists."""
    return xlo + ghi, xhi + glo


@njit(cache=True, inline="always")
def mul(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] * [b]``: min and max of the four endpoint products.

    A degenerate nonzero factor (a crisp parameter, a crisp sample) repeats two of the
    products, so two of them give the same result bit for bit. A zero cut ``[-0.0, 0.0]``
    compares equal but its products differ in sign: it takes the general path.
    """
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


@njit(cache=True, inline="always")
def mul_crisp(c: float, lo: float, hi: float) -> tuple[float, float]:
    """``[c, c] * [lo, hi]``: :func:`mul` of a degenerate cut (its four products are two
    repeated), bit for bit, in two products."""
    p = c * lo
    q = c * hi
    return min(p, q), max(p, q)


@njit(cache=True, inline="always")
def scale(c: float, lo: float, hi: float) -> tuple[float, float]:
    """``c * [x]`` for a crisp c; the endpoints swap for c < 0."""
    if c >= 0.0:
        return c * lo, c * hi
    return c * hi, c * lo


@njit(cache=True, inline="always")
def div_pos(alo: float, ahi: float, blo: float, bhi: float) -> tuple[float, float]:
    """``[a] / [b]`` for a positive interval ``0 < blo <= bhi``."""
    if alo == ahi and blo == bhi:  # degenerate cuts (crisp values): one division
        q = alo / blo
        return q, q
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
def exp_neg(lo: float, hi: float, s_lo: float, s_hi: float) -> tuple[float, float]:
    """``exp(-[x] / [s])`` for ``0 <= lo`` and ``0 < s_lo``: decreasing in x, increasing in s,
    so the low end is ``exp(-hi / s_lo)`` and the high end ``exp(-lo / s_hi)``."""
    e_hi = math.exp(-lo / s_hi)
    if hi == lo and s_lo == s_hi:
        return e_hi, e_hi
    return math.exp(-hi / s_lo), e_hi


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
