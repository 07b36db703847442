"""``exp`` for loops that must compile to vector code.

Written here because numba compiles ``math.exp`` to a call of the C library's scalar ``exp``
(the PyPI builds have no vector math library), and one call in a loop keeps LLVM from
vectorizing the whole loop. :func:`exp_neg` is arithmetic and selects only: the range
reduction ``x = -k ln 2 + r`` with ``|r| <= ln(2) / 2`` (k rounded by the 1.5 * 2^52 trick,
ln 2 in two parts), a degree-13 Taylor polynomial of ``exp(r)`` evaluated by Estrin's scheme
(a short dependency chain), and ``2^-k`` as a product of exact powers of two picked by the
bits of k (AVX2 has no vector conversion between doubles and 64-bit integers). It agrees
with the C library's ``exp`` to within two units in the last place (test_vecmath.py).
"""

from __future__ import annotations

import math

from numba import njit

_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471803691238  # ln 2 in two parts: k * _LN2_HI is exact for k < 2^21
_LN2_LO = 1.9082149292705877e-10
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (t + _ROUND) - _ROUND rounds t to an integer
#: below this exp underflows to subnormals; exp_neg returns exp(-708) = 3.3e-308 there
FLOOR = -708.0
_C0, _C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8, _C9, _C10, _C11, _C12, _C13 = (
    1.0 / math.factorial(i) for i in range(14)
)
#: 2^-(2^b), b = 0 .. 9 (module constants: numba folds them into the code)
_P0, _P1, _P2, _P3, _P4, _P5, _P6, _P7, _P8, _P9 = (2.0 ** -(2**b) for b in range(10))


@njit(cache=True, inline="always", error_model="numpy")
def _pick(bit: bool, factor: float) -> float:
    return factor if bit else 1.0


@njit(cache=True, inline="always", error_model="numpy")
def exp_neg(x: float) -> float:
    """exp(x) for x <= 0 (x > 0 is taken as 0, x < FLOOR as FLOOR)."""
    x = min(max(x, FLOOR), 0.0)
    k = (-x * _LOG2E + _ROUND) - _ROUND  # 0 .. 1022
    r = (x + k * _LN2_HI) + k * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    q = ((_C0 + _C1 * r) + (_C2 + _C3 * r) * r2) + ((_C4 + _C5 * r) + (_C6 + _C7 * r) * r2) * r4
    q += (((_C8 + _C9 * r) + (_C10 + _C11 * r) * r2) + (_C12 + _C13 * r) * r4) * r8
    b9 = k >= 512.0
    k -= 512.0 if b9 else 0.0
    b8 = k >= 256.0
    k -= 256.0 if b8 else 0.0
    b7 = k >= 128.0
    k -= 128.0 if b7 else 0.0
    b6 = k >= 64.0
    k -= 64.0 if b6 else 0.0
    b5 = k >= 32.0
    k -= 32.0 if b5 else 0.0
    b4 = k >= 16.0
    k -= 16.0 if b4 else 0.0
    b3 = k >= 8.0
    k -= 8.0 if b3 else 0.0
    b2 = k >= 4.0
    k -= 4.0 if b2 else 0.0
    b1 = k >= 2.0
    k -= 2.0 if b1 else 0.0
    lo = (_pick(k >= 1.0, _P0) * _pick(b1, _P1)) * (_pick(b2, _P2) * _pick(b3, _P3))
    mid = (_pick(b4, _P4) * _pick(b5, _P5)) * (_pick(b6, _P6) * _pick(b7, _P7))
    return q * ((lo * mid) * (_pick(b8, _P8) * _pick(b9, _P9)))
