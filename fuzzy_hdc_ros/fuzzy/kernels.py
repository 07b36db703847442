"""Level-wise fuzzy arithmetic on (K, 2) arrays ``[[lower, upper], ...]`` (numba kernels).

Results go to an ``out`` array (which may alias an input where noted) so that the solver
allocates nothing per step. Conventions follow docs/MODEL.md: ``x - y`` means ``x + (-1) y``;
the Hukuhara difference is :func:`hdiff`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def is_valid(x: np.ndarray) -> bool:
    """True when every cut is finite, ordered, and the cuts are nested (lower up, upper down)."""
    k = x.shape[0]
    for j in range(k):
        lo = x[j, 0]
        hi = x[j, 1]
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            return False
        if j > 0 and (lo < x[j - 1, 0] or hi > x[j - 1, 1]):
            return False
    return True


@njit(cache=True)
def add(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """out = x + y (endpoint-wise). ``out`` may alias x or y."""
    for j in range(x.shape[0]):
        out[j, 0] = x[j, 0] + y[j, 0]
        out[j, 1] = x[j, 1] + y[j, 1]


@njit(cache=True)
def scale(lam: float, x: np.ndarray, out: np.ndarray) -> None:
    """out = lam * x; the endpoints swap for lam < 0. ``out`` may alias x."""
    for j in range(x.shape[0]):
        a = lam * x[j, 0]
        b = lam * x[j, 1]
        if lam >= 0.0:
            out[j, 0] = a
            out[j, 1] = b
        else:
            out[j, 0] = b
            out[j, 1] = a


@njit(cache=True)
def axpy(lam: float, x: np.ndarray, out: np.ndarray) -> None:
    """out += lam * x (a fuzzy sum with a scalar multiple; widths add)."""
    for j in range(x.shape[0]):
        if lam >= 0.0:
            out[j, 0] += lam * x[j, 0]
            out[j, 1] += lam * x[j, 1]
        else:
            out[j, 0] += lam * x[j, 1]
            out[j, 1] += lam * x[j, 0]


@njit(cache=True)
def sub(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """out = x - y = x + (-1) y: ``(x_- - y_+, x_+ - y_-)``; widths add. May alias x or y."""
    for j in range(x.shape[0]):
        lo = x[j, 0] - y[j, 1]
        hi = x[j, 1] - y[j, 0]
        out[j, 0] = lo
        out[j, 1] = hi


@njit(cache=True)
def mul(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """out = x * y, level-wise interval product (min/max of the four endpoint products)."""
    for j in range(x.shape[0]):
        a = x[j, 0] * y[j, 0]
        b = x[j, 0] * y[j, 1]
        c = x[j, 1] * y[j, 0]
        d = x[j, 1] * y[j, 1]
        out[j, 0] = min(min(a, b), min(c, d))
        out[j, 1] = max(max(a, b), max(c, d))


@njit(cache=True)
def fabs(x: np.ndarray, out: np.ndarray) -> None:
    """out = |x|, level-wise: the image of each cut under the absolute value."""
    for j in range(x.shape[0]):
        lo = x[j, 0]
        hi = x[j, 1]
        if lo >= 0.0:
            out[j, 0] = lo
            out[j, 1] = hi
        elif hi <= 0.0:
            out[j, 0] = -hi
            out[j, 1] = -lo
        else:
            out[j, 0] = 0.0
            out[j, 1] = max(-lo, hi)


@njit(cache=True)
def hdiff(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> bool:
    """out = x ⊖ y = ``(x_- - y_-, x_+ - y_+)``; returns False when it is not a fuzzy number.

    When False, ``out`` holds the (invalid) endpoint differences for inspection only.
    """
    for j in range(x.shape[0]):
        out[j, 0] = x[j, 0] - y[j, 0]
        out[j, 1] = x[j, 1] - y[j, 1]
    return is_valid(out)


@njit(cache=True)
def ghdiff(x: np.ndarray, y: np.ndarray, out: np.ndarray) -> bool:
    """Generalized Hukuhara difference (Stefanini 2010), level-wise.

    Each cut is ``[min(x_- - y_-, x_+ - y_+), max(...)]``, which always exists for intervals;
    returns whether the cuts form a (nested) fuzzy number.
    """
    for j in range(x.shape[0]):
        a = x[j, 0] - y[j, 0]
        b = x[j, 1] - y[j, 1]
        out[j, 0] = min(a, b)
        out[j, 1] = max(a, b)
    return is_valid(out)


@njit(cache=True)
def hausdorff(x: np.ndarray, y: np.ndarray) -> float:
    """D(x, y) = max over levels of max(|x_- - y_-|, |x_+ - y_+|)."""
    d = 0.0
    for j in range(x.shape[0]):
        d = max(d, abs(x[j, 0] - y[j, 0]), abs(x[j, 1] - y[j, 1]))
    return d


@njit(cache=True)
def width0(x: np.ndarray) -> float:
    """Width of the support (the 0-level cut)."""
    return x[0, 1] - x[0, 0]


@njit(cache=True)
def core_mid(x: np.ndarray) -> float:
    """Midpoint of the core (the 1-level cut)."""
    k = x.shape[0] - 1
    return 0.5 * (x[k, 0] + x[k, 1])
