"""Model parameters that may be fuzzy numbers: declaration, validation, cuts and packing.

A parameter field is declared with :func:`param`; ``fuzzy=True`` lets it hold a triangle or a
trapezoid besides a number (``as_trapezoid``: a number, 3 or 4 numbers, or the same as
text). :class:`FuzzyParams` is the base of every model's frozen parameter dataclass: it
normalizes the values (a float when crisp, the tuple ``(a, b, c, d)`` when fuzzy), checks
every field's range over its whole support, naming the parameter and the levels that leave
it, and gives the per-level cuts the compiled right-hand sides read.

The right-hand sides evaluate a fuzzy parameter level-wise, with the interval arithmetic of
the state: at level r_k they see the parameter's r_k-cut. A crisp parameter is the
degenerate cut ``[p, p]`` at every level, and the interval operations on it reduce to the
same floating-point operations as with a plain number (bit for bit).

The attainable set (:mod:`fuzzy_hdc_ros.solver.extension`) runs crisp samples instead, with
each model's crisp right-hand side (:mod:`.crisp`) and one value per sample of every
uncertain parameter.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import field
from typing import Any

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid, cuts_at

#: a parameter value: a number, or the trapezoid (a, b, c, d) of a fuzzy one
Value = float | tuple[float, float, float, float]


def param(
    default: float,
    unit: str,
    description: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    fuzzy: bool = False,
    source: str = "",
) -> Any:
    """A model parameter field: default, SI unit, description, range (``lo_open``: the lower
    bound is excluded) and whether it may be a fuzzy number. The node declares these as ROS
    parameters and the docs list them."""
    meta = {
        "unit": unit,
        "description": description,
        "min": lo,
        "max": hi,
        "lo_open": lo_open,
        "fuzzy": fuzzy,
        "source": source,
    }
    return field(default=default, metadata=meta)


def _allowed(lo: float | None, hi: float | None, lo_open: bool) -> str:
    """The valid range as text: ``in [0, 1]``, ``> 0``, ``<= 5``."""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"<= {hi:g}"


def _fmt(v: float) -> str:
    return f"{v:.6g}"


class FuzzyParams:
    """Base of a model's frozen parameter dataclass (see the module docstring).

    Subclasses may define ``_check(self)`` for constraints between fields; it runs after the
    ranges are checked and should use :meth:`support` for fuzzy fields.
    """

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            object.__setattr__(self, f.name, self._normalize(f, getattr(self, f.name)))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            self._check_range(f)
        self._check()

    def _check(self) -> None:
        """Constraints between fields (none by default)."""

    @staticmethod
    def _normalize(f: dataclasses.Field, value: Any) -> Value:
        meta = f.metadata
        if isinstance(value, bool):
            raise InvalidInputError(f"{f.name} must be a number, got {value!r}")
        abcd = as_trapezoid(value, f.name)
        if abcd[0] == abcd[3]:
            return abcd[0]
        if not meta.get("fuzzy", False):
            raise InvalidInputError(
                f"{f.name} cannot be fuzzy (it must be one number, got {value!r})"
            )
        return abcd

    def _check_range(self, f: dataclasses.Field) -> None:
        meta = f.metadata
        a, b, c, d = self.trapezoid(f.name)
        lo, hi, open_ = meta.get("min"), meta.get("max"), meta.get("lo_open", False)
        unit = meta.get("unit", "")
        unit = "" if unit in ("", "1") else f" {unit}"
        crisp = a == d
        shown = _fmt(a) if crisp else f"({', '.join(_fmt(v) for v in (a, b, c, d))})"
        below = lo is not None and (a < lo or (open_ and a <= lo))
        above = hi is not None and d > hi
        if not (below or above):
            return
        allowed = _allowed(lo, hi, open_) + unit
        if crisp:
            raise InvalidInputError(f"{f.name} must be {allowed}, got {shown}")
        if below:
            upto = 1.0 if (b < lo or (open_ and b <= lo)) else (lo - a) / (b - a)
            where = f"below {lo:g}"
        else:
            upto = 1.0 if c > hi else (d - hi) / (d - c)
            where = f"above {hi:g}"
        raise InvalidInputError(
            f"{f.name} = {shown}{unit}: its cuts from alpha = 0 up to alpha = "
            f"{upto:.3g} reach {where} (it must be {allowed} at every level)"
        )

    # ------------------------------------------------------------------ views
    def trapezoid(self, name: str) -> tuple[float, float, float, float]:
        """``(a, b, c, d)`` of a field (a crisp value repeated four times)."""
        v = getattr(self, name)
        if isinstance(v, tuple):
            return v
        return (v, v, v, v)

    def is_fuzzy(self, name: str) -> bool:
        return isinstance(getattr(self, name), tuple)

    def support(self, name: str) -> tuple[float, float]:
        a, _, _, d = self.trapezoid(name)
        return a, d

    def nominal(self, name: str) -> float:
        """The midpoint of the core: the value helpers that need one number use."""
        _, b, c, _ = self.trapezoid(name)
        return 0.5 * (b + c)

    def cut(self, name: str, levels: np.ndarray) -> np.ndarray:
        """(K, 2) cuts of a field at the levels (crisp: ``[p, p]``, exactly)."""
        v = getattr(self, name)
        if not isinstance(v, tuple):
            return np.full((len(levels), 2), float(v))
        return cuts_at(*v, levels)

    def fuzzy_values(self) -> dict[str, list[float]]:
        """The fuzzy fields and their trapezoids (for model_config and bag metadata)."""
        return {
            f.name: list(getattr(self, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
            if self.is_fuzzy(f.name)
        }

    def fuzzy_names(self) -> list[str]:
        return list(self.fuzzy_values())

    def nominal_params(self) -> Any:
        """The same parameters with every fuzzy field at its nominal value (crisp)."""
        crisp = {n: self.nominal(n) for n in self.fuzzy_names()}
        return dataclasses.replace(self, **crisp) if crisp else self  # type: ignore[type-var]

    def as_values(self) -> dict[str, float | list[float]]:
        """Every field as a parameter value (a float, or the trapezoid as a list)."""
        out: dict[str, float | list[float]] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else float(v)
        return out


def fuzzy_fields(params_type: type) -> list[str]:
    """Names of the fields of a params dataclass that may be fuzzy."""
    return [f.name for f in dataclasses.fields(params_type) if f.metadata.get("fuzzy")]


def cut_blocks(params: FuzzyParams, names: Iterable[str], levels: np.ndarray) -> np.ndarray:
    """The packed cuts of ``names``: for each, K pairs ``[lo, hi]`` (level-major), flattened."""
    blocks = [params.cut(name, levels) for name in names]
    return np.concatenate([b.ravel() for b in blocks]) if blocks else np.zeros(0)


def check_positive_gap(params: FuzzyParams, big: str, small: str, strict: bool = True) -> None:
    """``big > small`` (or ``>=``) for every value in the supports (one-line error)."""
    b_lo, _ = params.support(big)
    _, s_hi = params.support(small)
    if b_lo < s_hi or (strict and b_lo == s_hi):
        op = ">" if strict else ">="
        where = "" if not (params.is_fuzzy(big) or params.is_fuzzy(small)) else " over the supports"
        raise InvalidInputError(f"{big} ({_fmt(b_lo)}) must be {op} {small} ({_fmt(s_hi)}){where}")
