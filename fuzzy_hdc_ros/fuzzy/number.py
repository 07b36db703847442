"""FuzzyNumber: a validated, immutable Python face of the level-wise levelwise."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy import levelwise
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels, check_levels
from fuzzy_hdc_ros.fuzzy.signum import sgn

#: a fuzzy value as users give it: a number, or 3 (triangle) or 4 (trapezoid) numbers
FuzzyValue = float | Sequence[float] | str


def as_trapezoid(value: FuzzyValue, what: str = "value") -> tuple[float, float, float, float]:
    """``(a, b, c, d)`` of a crisp number, a triangle ``(a, b, c)`` or a trapezoid.

    Accepts a number, a sequence of 1, 3 or 4 numbers, or the same as text (``"140,175,210"``).
    Raises InvalidInputError naming ``what`` unless the numbers are finite and ordered.
    """
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise InvalidInputError(
                f"{what}: {value!r} is not a number or a list of numbers"
            ) from None
    elif isinstance(value, bool):
        raise InvalidInputError(f"{what}: expected a number, got {value!r}")
    elif isinstance(value, (int, float, np.integer, np.floating)):
        nums = [float(value)]
    else:
        try:
            nums = [float(v) for v in value]
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"{what}: expected a number or 3 or 4 numbers, got {value!r}"
            ) from None
    if len(nums) == 1:
        nums *= 4
    elif len(nums) == 3:
        nums = [nums[0], nums[1], nums[1], nums[2]]
    elif len(nums) != 4:
        raise InvalidInputError(
            f"{what}: give one number, a triangle a,b,c or a trapezoid a,b,c,d; "
            f"got {len(nums)} numbers"
        )
    a, b, c, d = nums
    if not all(np.isfinite(nums)):
        raise InvalidInputError(f"{what}: every number must be finite, got {value!r}")
    if not a <= b <= c <= d:
        raise InvalidInputError(
            f"{what}: a trapezoid needs ordered numbers a <= b <= c <= d, got {value!r}"
        )
    return a, b, c, d


def cuts_at(a: float, b: float, c: float, d: float, levels: np.ndarray) -> np.ndarray:
    """(K, 2) cuts of the trapezoid (a, b, c, d) at ascending levels in [0, 1]:
    ``[a + (b-a) r, d - (d-c) r]`` (no order check: see :func:`trapezoid_cuts`)."""
    r = np.asarray(levels, dtype=float)
    # exact at r = 0 and r = 1; clipping and running extrema keep the cuts nested and
    # ordered despite round-off (a + (b - a) r can overshoot b by an ulp)
    lo = np.maximum.accumulate(np.minimum(a * (1 - r) + b * r, b))
    hi = np.minimum.accumulate(np.maximum(d * (1 - r) + c * r, c))
    return np.ascontiguousarray(np.stack([lo, hi], axis=1))


def trapezoid_cuts(a: float, b: float, c: float, d: float, k: int) -> np.ndarray:
    """(K, 2) cuts of the trapezoid (a, b, c, d) at the K standard levels.

    Raises InvalidInputError unless a <= b <= c <= d are finite.
    """
    vals = np.array([a, b, c, d], dtype=float)
    if not np.all(np.isfinite(vals)) or not (a <= b <= c <= d):
        raise InvalidInputError(
            f"a trapezoid (a, b, c, d) needs finite a <= b <= c <= d, got ({a}, {b}, {c}, {d})"
        )
    return cuts_at(a, b, c, d, alpha_levels(k))


def _nest(cuts: np.ndarray) -> np.ndarray:
    """The smallest change that makes cuts ordered and nested, from the core outwards."""
    out = cuts.copy()
    lo, hi = out[-1]
    out[-1] = min(lo, hi), max(lo, hi)
    for j in range(out.shape[0] - 2, -1, -1):
        out[j, 0] = min(out[j, 0], out[j + 1, 0])
        out[j, 1] = max(out[j, 1], out[j + 1, 1])
    return out


class FuzzyNumber:
    """A fuzzy number held by its alpha-cuts at K levels r_0 = 0 < ... < r_{K-1} = 1."""

    __slots__ = ("_cuts",)

    def __init__(self, cuts: np.ndarray | Sequence[Sequence[float]], *, check: bool = True):
        arr = np.array(cuts, dtype=np.float64, order="C")
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise InvalidInputError(f"cuts must have shape (K, 2), got {arr.shape}")
        check_levels(arr.shape[0])
        if check and not levelwise.is_fuzzy(arr):
            raise InvalidInputError("cuts are not a fuzzy number (need lower <= upper, nested)")
        arr.flags.writeable = False
        self._cuts = arr

    # constructors
    @classmethod
    def trapezoid(cls, a: float, b: float, c: float, d: float, k: int) -> FuzzyNumber:
        return cls(trapezoid_cuts(a, b, c, d, k), check=False)

    @classmethod
    def triangle(cls, a: float, b: float, c: float, k: int) -> FuzzyNumber:
        return cls.trapezoid(a, b, b, c, k)

    @classmethod
    def crisp(cls, x: float, k: int) -> FuzzyNumber:
        return cls.trapezoid(x, x, x, x, k)

    @classmethod
    def signum(cls, vbar: float, eps: float, delta: float, k: int) -> FuzzyNumber:
        """Sgn_{eps,delta} of equation (1) at the crisp point vbar."""
        out = np.empty((check_levels(k), 2))
        sgn(np.array([[vbar, vbar]] * k), eps, delta, alpha_levels(k), out)
        return cls(out, check=False)

    # views
    @property
    def cuts(self) -> np.ndarray:
        return self._cuts

    @property
    def k(self) -> int:
        return self._cuts.shape[0]

    @property
    def lower(self) -> np.ndarray:
        return self._cuts[:, 0]

    @property
    def upper(self) -> np.ndarray:
        return self._cuts[:, 1]

    @property
    def levels(self) -> np.ndarray:
        return alpha_levels(self.k)

    def width(self, level: int = 0) -> float:
        return float(self._cuts[level, 1] - self._cuts[level, 0])

    def core_mid(self) -> float:
        return float(levelwise.core_mid(self._cuts))

    def is_crisp(self) -> bool:
        return bool(np.all(self._cuts[:, 0] == self._cuts[:, 1]))

    # arithmetic
    def _other(self, y: FuzzyNumber | float) -> np.ndarray:
        if isinstance(y, FuzzyNumber):
            if y.k != self.k:
                raise InvalidInputError(f"level counts differ: {self.k} and {y.k}")
            return y._cuts
        return np.full((self.k, 2), float(y))

    def _new(self, fn: Callable[..., object], *args: object) -> FuzzyNumber:
        out = np.empty_like(self._cuts)
        fn(*args, out)
        return FuzzyNumber(out, check=False)

    def __add__(self, y: FuzzyNumber | float) -> FuzzyNumber:
        return self._new(levelwise.add, self._cuts, self._other(y))

    __radd__ = __add__

    def __sub__(self, y: FuzzyNumber | float) -> FuzzyNumber:
        """x - y = x + (-1) y (widths add), never the Hukuhara difference."""
        return self._new(levelwise.sub, self._cuts, self._other(y))

    def __rsub__(self, y: float) -> FuzzyNumber:
        return self._new(levelwise.sub, self._other(y), self._cuts)

    def __neg__(self) -> FuzzyNumber:
        return self * -1.0

    def __mul__(self, y: FuzzyNumber | float) -> FuzzyNumber:
        if isinstance(y, FuzzyNumber):
            return self._new(levelwise.mul, self._cuts, self._other(y))
        return self._new(levelwise.scale, float(y), self._cuts)

    __rmul__ = __mul__

    def __abs__(self) -> FuzzyNumber:
        return self._new(levelwise.fabs, self._cuts)

    def hdiff(self, y: FuzzyNumber, rtol: float = 1e-12) -> FuzzyNumber | None:
        """The Hukuhara difference self ⊖ y, or None when it does not exist.

        Order or nesting violations up to ``rtol`` times the operands' magnitude count as
        round-off: the result is then repaired (running extrema, ordered cuts) and returned.
        ``rtol=0`` is the exact test the solver uses.
        """
        out = np.empty_like(self._cuts)
        if levelwise.hdiff(self._cuts, y._cuts, out):
            return FuzzyNumber(out, check=False)
        tol = rtol * (1.0 + max(np.abs(self._cuts).max(), np.abs(y._cuts).max()))
        lo = np.maximum.accumulate(out[:, 0])
        hi = np.minimum.accumulate(out[:, 1])
        if (
            np.all(np.isfinite(out))
            and max((lo - out[:, 0]).max(), (out[:, 1] - hi).max(), (lo - hi).max()) <= tol
        ):
            return FuzzyNumber(_nest(out), check=False)
        return None

    def branch_ii(self, g: FuzzyNumber) -> FuzzyNumber | None:
        """The Euler branch (ii) ``self ⊖ (-1) g`` (exact existence test, as the solver), or
        None when it is not a fuzzy number."""
        out = np.empty_like(self._cuts)
        if levelwise.branch_ii(self._cuts, self._other(g), out):
            return FuzzyNumber(out, check=False)
        return None

    def ghdiff(self, y: FuzzyNumber) -> tuple[np.ndarray, bool]:
        """Generalized Hukuhara difference cuts and whether they are a fuzzy number."""
        out = np.empty_like(self._cuts)
        ok = levelwise.ghdiff(self._cuts, self._other(y), out)
        return out, bool(ok)

    def distance(self, y: FuzzyNumber) -> float:
        """Hausdorff distance D(self, y)."""
        return float(levelwise.hausdorff(self._cuts, self._other(y)))

    def map(self, f: Callable[[np.ndarray], np.ndarray], increasing: bool = True) -> FuzzyNumber:
        """Apply a monotone map level-wise (endpoints swap when f is decreasing)."""
        lo = np.asarray(f(self._cuts[:, 0]), dtype=float)
        hi = np.asarray(f(self._cuts[:, 1]), dtype=float)
        cuts = np.stack([lo, hi] if increasing else [hi, lo], axis=1)
        return FuzzyNumber(cuts)

    def __eq__(self, y: object) -> bool:
        return isinstance(y, FuzzyNumber) and np.array_equal(self._cuts, y._cuts)

    def __hash__(self) -> int:
        return hash(self._cuts.tobytes())

    def __repr__(self) -> str:
        lo, hi = self._cuts[0]
        clo, chi = self._cuts[-1]
        return f"FuzzyNumber(K={self.k}, support=[{lo:.6g}, {hi:.6g}], core=[{clo:.6g}, {chi:.6g}])"
