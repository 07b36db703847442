"""Sweep specs: YAML in, a checked list of normalized scenarios out (nothing runs here).

A spec has up to six sections::

    base:        # every scenario (nested groups or dotted keys: params: {mu: 0.4} = params.mu)
    axes:        # crossed: a list, {values: [...]}, {start, stop, step}, {start, stop, num},
                 # {start, stop, num, scale: log} or {start, stop, factor} per key
    cases:       # a list of partial scenarios, each crossed with the axes
    reference:   # keys to change to turn each scenario into its reference (core error)
    extension:   # keys (samples, seed, ...) of the attainable set each gH scenario is
                 # compared with ({} for the defaults): the contain/ratio columns
    table:       # {columns: [...], metrics: [paper]}: the Markdown table (--markdown)

Everything is checked before anything starts: an unknown key, an empty axis, a range whose
step is zero or points away from ``stop``, a value of the wrong type, each gives a
:class:`SpecError` naming the key.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fuzzy_hdc_ros.offline.sweep import table
from fuzzy_hdc_ros.offline.sweep.keys import GROUPS, SpecError, normalize
from fuzzy_hdc_ros.offline.sweep.store import scenario_key

MAX_AXIS_VALUES = 10_000
MAX_SCENARIOS = 100_000
SECTIONS = ("description", "base", "axes", "cases", "reference", "extension", "table")
#: keys the extension section may not set: the paired runs must share their sample times
NOT_IN_EXTENSION = {
    "label": "a paired run is no row of its own",
    "solution": "it is extension",
    "dt": "the paired runs share their sample times",
    "sample_period": "the paired runs share their sample times",
}
RANGE_KEYS = ("start", "stop", "step", "num", "factor", "scale")


@dataclass(frozen=True)
class Sweep:
    """The scenarios of a spec in table order, each with its reference scenario and the
    extension run it is compared with (or None)."""

    name: str
    scenarios: list[dict[str, Any]]
    references: list[dict[str, Any] | None]
    columns: tuple[str, ...] | None = None
    description: str = ""
    extensions: list[dict[str, Any] | None] | None = None
    metrics: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.extensions is None:
            object.__setattr__(self, "extensions", [None] * len(self.scenarios))

    def runs(self) -> dict[str, dict[str, Any]]:
        """Every distinct run the table needs, by store key: the scenarios, then their
        references and extension runs (these are rows only if they are scenarios too)."""
        out = {scenario_key(s): s for s in self.scenarios}
        for extra in (*self.references, *self.extensions):
            if extra is not None:
                out.setdefault(scenario_key(extra), extra)
        return out


class _Loader(yaml.SafeLoader):
    """YAML 1.1 reads ``1e-5`` (no dot) as text; here it is the number it looks like."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load(path: str | Path) -> Sweep:
    """Read and check a spec file (SpecError: one line naming the file and the key)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        doc = yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "not valid YAML"
        raise SpecError(f"{path}: {problem}{at}") from None
    try:
        return parse(doc, path.stem, path.parent)
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None


def parse(doc: Any, name: str = "sweep", base_dir: str | Path | None = None) -> Sweep:
    """Check a spec (the YAML document as Python objects) and expand it; a relative
    ``params_file`` is read from ``base_dir`` (the spec file's directory)."""
    if not isinstance(doc, Mapping):
        raise SpecError(
            "a sweep spec is a mapping with base, axes, cases, reference, extension, table"
        )
    for key in doc:
        if key not in SECTIONS:
            raise SpecError(f"{key}: unknown section; known: {', '.join(SECTIONS)}")
    description = doc.get("description") or ""
    if not isinstance(description, str):
        raise SpecError("description: expected text")
    base = _flatten(doc.get("base") or {}, "base")
    axes = [(k, _axis(v, where), where) for k, (v, where) in _flatten_axes(doc.get("axes"))]
    cases = _cases(doc.get("cases"))
    for i, case in enumerate(cases):
        for k in case:
            if any(k == a for a, _, _ in axes):
                raise SpecError(f"cases[{i}].{k}: also an axis; set it in one place")
    n = len(cases) * math.prod(len(v) for _, v, _ in axes)
    if n > MAX_SCENARIOS:
        raise SpecError(f"axes: {n} scenarios, more than the limit of {MAX_SCENARIOS}")
    reference = _reference(doc.get("reference"))
    extension = _extension(doc.get("extension"))
    scenarios, references, extensions = [], [], []

    def changed(values, origin, over):
        """The scenario with the keys of a reference or extension section changed."""
        kept = {k: v for k, v in values.items() if k != "label"}
        return normalize(
            kept | {k: v for k, (v, _) in over.items()},
            origin | {k: w for k, (_, w) in over.items()},
            base_dir,
        )

    for case in cases:
        for combo in itertools.product(*(v for _, v, _ in axes)):
            here = {k: (x, where) for (k, _, where), x in zip(axes, combo, strict=True)}
            raw = base | case | here
            values = {k: v for k, (v, _) in raw.items()}
            origin = {k: w for k, (_, w) in raw.items()}
            scenario = normalize(values, origin, base_dir)
            scenarios.append(scenario)
            references.append(None if reference is None else changed(values, origin, reference))
            paired = extension is not None and scenario["solution"] == "gh"
            extensions.append(changed(values, origin, extension) if paired else None)
    cols, metrics = _table(doc.get("table"))
    available = table.columns(scenarios, reference is not None, extension is not None, metrics)
    if cols is not None:
        table.check_columns(cols, available)
    return Sweep(name, scenarios, references, cols, description, extensions, metrics)


def _flatten(m: Any, where: str) -> dict[str, tuple[Any, str]]:
    """Dotted keys -> (value, where); ``params: {mu: 1}`` becomes ``params.mu``."""
    if not isinstance(m, Mapping):
        raise SpecError(f"{where}: expected a mapping of keys to values, got {m!r}")
    out: dict[str, tuple[Any, str]] = {}
    for key, value in m.items():
        if not isinstance(key, str):
            raise SpecError(f"{where}.{key}: keys are names")
        items = [(key, value)]
        if key in GROUPS:
            if not isinstance(value, Mapping):
                raise SpecError(f"{where}.{key}: expected a mapping of names to values")
            items = [(f"{key}.{k}", v) for k, v in value.items()]
        for k, v in items:
            if k in out:
                raise SpecError(f"{where}.{k}: given twice")
            out[k] = (v, f"{where}.{k}")
    return out


def _flatten_axes(axes: Any) -> list[tuple[str, tuple[Any, str]]]:
    if axes is None:
        return []
    return list(_flatten(axes, "axes").items())


def _cases(cases: Any) -> list[dict[str, tuple[Any, str]]]:
    if cases is None:
        return [{}]
    if not isinstance(cases, Sequence) or isinstance(cases, str) or not cases:
        raise SpecError("cases: expected a non-empty list of mappings")
    return [_flatten(c, f"cases[{i}]") for i, c in enumerate(cases)]


def _reference(ref: Any) -> dict[str, tuple[Any, str]] | None:
    if ref is None:
        return None
    out = _flatten(ref, "reference")
    if not out:
        raise SpecError("reference: give the keys that make a scenario's reference")
    if "label" in out:
        raise SpecError("reference.label: a reference has no label")
    return out


def _extension(ext: Any) -> dict[str, tuple[Any, str]] | None:
    if ext is None:
        return None
    out = _flatten(ext, "extension")
    for key, why in NOT_IN_EXTENSION.items():
        if key in out:
            raise SpecError(f"extension.{key}: not set here ({why})")
    return out | {"solution": ("extension", "extension")}


def _table(tab: Any) -> tuple[tuple[str, ...] | None, tuple[str, ...]]:
    """The table section: its Markdown columns (None: the default) and derived metrics."""
    if tab is None:
        return None, ()
    if not isinstance(tab, Mapping) or set(tab) - {"columns", "metrics"}:
        raise SpecError("table: expected {columns: [NAME, ...], metrics: [SET, ...]}")
    cols = tab.get("columns")
    if cols is not None and (
        not isinstance(cols, list) or not cols or not all(isinstance(c, str) for c in cols)
    ):
        raise SpecError("table.columns: expected a non-empty list of column names")
    metrics = tab.get("metrics", [])
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise SpecError("table.metrics: expected a list of names")
    for m in metrics:
        if m not in table.DERIVED:
            raise SpecError(
                f"table.metrics: unknown metric set {m!r}; known: {', '.join(table.DERIVED)}"
            )
    return (None if cols is None else tuple(cols)), tuple(dict.fromkeys(metrics))


def _axis(value: Any, where: str) -> list[Any]:
    """The values of one axis: a list, or a mapping with values or a range."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"values", *RANGE_KEYS})
        if unknown:
            raise SpecError(f"{where}.{unknown[0]}: unknown; use values or {', '.join(RANGE_KEYS)}")
        if "values" in value:
            if len(value) > 1:
                raise SpecError(f"{where}: values and a range at once")
            value = value["values"]
        else:
            value = _range(value, where)
    if not isinstance(value, list):
        raise SpecError(f"{where}: an axis is a list, {{values: [...]}} or a range, got {value!r}")
    if not value:
        raise SpecError(f"{where}: empty axis")
    if len(value) > MAX_AXIS_VALUES:
        raise SpecError(f"{where}: {len(value)} values, more than {MAX_AXIS_VALUES}")
    return value


def _number(r: Mapping[str, Any], key: str, where: str) -> int | float:
    v = r.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SpecError(f"{where}.{key}: expected a finite number, got {v!r}")
    return v


def _count(n: float, where: str) -> int:
    if n > MAX_AXIS_VALUES:
        raise SpecError(f"{where}: more than {MAX_AXIS_VALUES} values")
    return int(n)


def _range(r: Mapping[str, Any], where: str) -> list[int | float]:
    """``{start, stop}`` with exactly one of ``step``, ``num`` (``scale: log``) or
    ``factor``; stop is included when the progression reaches it."""
    for key in ("start", "stop"):
        if key not in r:
            raise SpecError(f"{where}.{key}: a range needs start and stop")
    kinds = [k for k in ("step", "num", "factor") if k in r]
    if len(kinds) != 1:
        raise SpecError(f"{where}: a range takes one of step, num or factor")
    start, stop = _number(r, "start", where), _number(r, "stop", where)
    scale = r.get("scale", "linear")
    if scale not in ("linear", "log") or (scale == "log" and kinds != ["num"]):
        raise SpecError(f"{where}.scale: linear or log (log goes with num), got {scale!r}")
    if kinds == ["step"]:
        step = _number(r, "step", where)
        if step == 0:
            raise SpecError(f"{where}.step: must not be 0")
        if (stop - start) * step < 0:
            raise SpecError(f"{where}.step: {step!r} points away from stop ({start!r} -> {stop!r})")
        d0, dstep = Decimal(repr(start)), Decimal(repr(step))
        n = _count(float((Decimal(repr(stop)) - d0) / dstep), where) + 1
        values = [d0 + i * dstep for i in range(n)]
        if all(isinstance(x, int) for x in (start, stop, step)):
            return [int(v) for v in values]
        return [float(v) for v in values]
    if kinds == ["num"]:
        num = r["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SpecError(f"{where}.num: expected an integer >= 1, got {num!r}")
        _count(num, where)
        if scale == "log":
            if start <= 0 or stop <= 0:
                raise SpecError(f"{where}: a log range needs start and stop > 0")
            return [float(v) for v in np.geomspace(start, stop, num)]
        return [float(v) for v in np.linspace(start, stop, num)]
    factor = _number(r, "factor", where)
    if factor <= 0 or factor == 1:
        raise SpecError(f"{where}.factor: must be > 0 and not 1, got {factor!r}")
    if start <= 0 or stop <= 0:
        raise SpecError(f"{where}: a factor range needs start and stop > 0")
    if (stop - start) * (factor - 1) < 0:
        raise SpecError(f"{where}.factor: {factor!r} points away from stop ({start!r} -> {stop!r})")
    n = _count(math.floor(math.log(stop / start) / math.log(factor) + 1e-9), where) + 1
    d0, dfac = Decimal(repr(start)), Decimal(repr(factor))
    return [float(d0 * dfac**i) for i in range(n)]
