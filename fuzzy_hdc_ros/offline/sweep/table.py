"""The results table: one row per scenario, its inputs and what the store holds for it.

Columns: ``scenario`` (its index in the spec), ``key`` (the store key), the scenario's keys
(flattened: ``params.mu``, ``initial.position``, ...; a column that holds a fuzzy number
anywhere is text ``a,b,c,d``), ``status`` (ok, diverged, error; lost or missing when the
store has nothing), ``error``, the metrics of :mod:`.scenario`, the comparison with the
reference scenario where the spec names one (core error, width ratio), the enclosure of the
extension envelope where the spec pairs each gH scenario with its ``solution: extension``
run, a spec's derived metric sets (``table.metrics``), and ``wall_time_s`` (the only column
that differs between two runs of the same sweep).
"""

from __future__ import annotations

import functools
import math
import os
import re
import struct
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.offline import paper
from fuzzy_hdc_ros.offline.enclosure import cut_gap
from fuzzy_hdc_ros.offline.sweep.keys import SpecError, table_order
from fuzzy_hdc_ros.offline.sweep.scenario import STATE_METRICS
from fuzzy_hdc_ros.offline.sweep.store import Store, Stored, scenario_key

#: stored references kept in memory while the table is built (an LRU cache)
REFERENCE_CACHE = 256
#: relative: a run's sample counts as within the reference's span up to this much past its
#: last sample (the two grids' times differ in their last bits)
TIME_TOLERANCE = 1e-9
OUTCOME = ("status", "error", "divergence_time", "t_final", "fallbacks")
#: per-state columns of a scenario with a reference
REFERENCE_METRICS = ("core_error", "core_error_rel", "max_width_ratio")
#: per-state columns of a gH scenario paired with its extension run: the containment share
#: and median width ratio at level 0 (the support) and 1 (the core), the stored levels
ENCLOSURE_METRICS = ("contain0", "ratio0", "contain1", "ratio1")


@dataclass(frozen=True)
class Derived:
    """A set of metrics computed from a stored result (spec ``table.metrics: [NAME]``)."""

    columns: tuple[str, ...]
    models: tuple[str, ...]
    compute: Callable[[Stored], dict[str, float]]
    help: str


def _paper(st: Stored) -> dict[str, float]:
    return paper.stored_metrics(st.t, st.support, st.core, st.state_names)


#: the derived metric sets by name
DERIVED: dict[str, Derived] = {
    "paper": Derived(
        paper.STORED_COLUMNS,
        ("dry_friction",),
        _paper,
        "the seed paper's Section 4 numbers that are not widths (offline/paper.py)",
    ),
}


def against_reference(run: Stored | None, ref: Stored | None) -> dict[str, float]:
    """Per state: ``core_error``, the largest |core midpoint - the reference's| over the
    run's samples up to the reference's last sample (the reference linearly interpolated in
    time, held at its ends); ``core_error_rel``, that divided by the range of the
    reference's core midpoint; ``max_width_ratio``, the run's largest support width over the
    reference's. NaN when either has no samples."""
    if run is None:
        return {}
    names = run.state_names
    out = {f"{m}.{n}": math.nan for m in REFERENCE_METRICS for n in names}
    if ref is None or len(run.t) == 0 or len(ref.t) == 0:
        return out
    m = run.t <= ref.t[-1] + TIME_TOLERANCE * max(1.0, abs(ref.t[-1]))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i, n in enumerate(names):
            ref_mid = 0.5 * (ref.core[:, i, 0] + ref.core[:, i, 1])
            w_run = np.float64(run.meta.get(f"max_width.{n}", math.nan))
            out[f"max_width_ratio.{n}"] = float(w_run / ref.meta.get(f"max_width.{n}", math.nan))
            if not m.any():
                continue
            mid = 0.5 * (run.core[m, i, 0] + run.core[m, i, 1])
            err = np.abs(mid - np.interp(run.t[m], ref.t, ref_mid)).max()
            out[f"core_error.{n}"] = float(err)
            out[f"core_error_rel.{n}"] = float(err / np.ptp(ref_mid))
    return out


def enclosure(gh: Stored, ext: Stored) -> dict[str, float]:
    """Per state, ``contain0``/``ratio0`` and ``contain1``/``ratio1``:
    :func:`~fuzzy_hdc_ros.offline.enclosure.cut_gap` of the gH support (core) around the
    extension run's, at the samples both runs have, the common initial state left out (as
    the uncertainty study's ``gap``). NaN when they share no such sample."""
    names = gh.state_names
    n = min(len(gh.t), len(ext.t))
    same = n > 1 and np.array_equal(gh.t[:n], ext.t[:n])
    out: dict[str, float] = {}
    for i, name in enumerate(names):
        for level, g, e in ((0, gh.support, ext.support), (1, gh.core, ext.core)):
            c, r = cut_gap(g[1:n, i], e[1:n, i]) if same else (math.nan, math.nan)
            out[f"contain{level}.{name}"], out[f"ratio{level}.{name}"] = c, r
    return out


def _outcome(stored: Stored | None, lost: str | None) -> dict[str, Any]:
    if stored is None:
        return {"status": "lost" if lost is not None else "missing", "error": lost or ""}
    meta = stored.meta
    row = {k: meta[k] for k in OUTCOME if k in meta}
    for metric in STATE_METRICS:
        row |= {f"{metric}.{n}": meta[f"{metric}.{n}"] for n in stored.state_names
                if f"{metric}.{n}" in meta}  # fmt: skip
    return row


def _derived(stored: Stored | None, names: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name in names:
        d = DERIVED[name]
        if stored is None or len(stored.t) == 0:
            out |= {c: math.nan for c in d.columns}
        else:
            out |= d.compute(stored)
    return out


def rows(
    scenarios: Sequence[Mapping[str, Any]],
    references: Sequence[Mapping[str, Any] | None],
    store: Store,
    lost: Mapping[str, str] | None = None,
    bands: Mapping[str, str] | None = None,
    extensions: Sequence[Mapping[str, Any] | None] | None = None,
    metrics: Sequence[str] = (),
) -> list[dict[str, Any]]:
    """The table's rows as dicts (the columns in the order they first appear)."""
    lost = lost or {}
    extensions = extensions if extensions is not None else [None] * len(scenarios)

    @functools.lru_cache(maxsize=REFERENCE_CACHE)
    def shared(key: str) -> Stored | None:
        """A reference or extension run with its arrays (often the same for many rows)."""
        return store.read(key)

    out = []
    triples = zip(scenarios, references, extensions, strict=True)
    for i, (scenario, reference, twin) in enumerate(triples):
        key = scenario_key(scenario)
        arrays = reference is not None or twin is not None or bool(metrics)
        stored = store.read(key, arrays=arrays)
        row: dict[str, Any] = {"scenario": i, "key": key, **scenario}
        row |= _outcome(stored, lost.get(key))
        if reference is not None:
            rkey = scenario_key(reference)
            row |= against_reference(stored, shared(rkey))
            row["reference"] = rkey
        if twin is not None:
            ekey = scenario_key(twin)
            ext = shared(ekey)
            if stored is not None:
                names = stored.state_names
                row |= (
                    enclosure(stored, ext)
                    if ext is not None
                    else {f"{m}.{n}": math.nan for m in ENCLOSURE_METRICS for n in names}
                )
            row["extension"] = ekey
        if metrics:
            row |= _derived(stored, metrics)
        if stored is not None:
            row["wall_time_s"] = stored.meta.get("wall_time_s", math.nan)
        if bands is not None and key in bands:
            row["bands_file"] = bands[key]
        out.append(row)
    return out


def _column_order(rows: Iterable[Mapping[str, Any]], scenarios) -> list[str]:
    """scenario, key, the scenario keys (table order of their models), the outcome, the
    per-state metrics grouped by metric, then everything else as it first appears."""
    models = list(dict.fromkeys(s["model"] for s in scenarios))
    states = list(dict.fromkeys(n for m in models for n in registry.get(m).state_names))
    inputs = list(dict.fromkeys(k for m in models for k in table_order(registry.get(m))))
    metrics = (*STATE_METRICS, *REFERENCE_METRICS, *ENCLOSURE_METRICS)
    per_state = [f"{m}.{n}" for m in metrics for n in states]
    first = ["scenario", "key", *inputs, *OUTCOME, *per_state, "reference", "extension"]
    seen = list(dict.fromkeys(k for r in rows for k in r))
    tail = [k for k in seen if k not in first and k not in ("wall_time_s", "bands_file")]
    order = [*first, *tail, "wall_time_s", "bands_file"]
    present = set(seen)
    return [c for c in order if c in present]


def _text(v: Any) -> str:
    if isinstance(v, list):
        return ",".join(repr(float(x)) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


def _array(values: list[Any]) -> pa.Array:
    present = [v for v in values if v is not None]
    if any(isinstance(v, (list, tuple)) for v in present) or not present:
        return pa.array([None if v is None else _text(v) for v in values], pa.string())
    if all(isinstance(v, str) for v in present):
        return pa.array(values, pa.string())
    if all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.array([None if v is None else _text(v) for v in values], pa.string())


def build(
    scenarios: Sequence[Mapping[str, Any]],
    references: Sequence[Mapping[str, Any] | None],
    store: Store,
    lost: Mapping[str, str] | None = None,
    bands: Mapping[str, str] | None = None,
    extensions: Sequence[Mapping[str, Any] | None] | None = None,
    metrics: Sequence[str] = (),
) -> pa.Table:
    """The results table (pyarrow) of a sweep's scenarios from what the store holds."""
    rs = rows(scenarios, references, store, lost, bands, extensions, metrics)
    cols = _column_order(rs, scenarios)
    return pa.table({c: _array([r.get(c) for r in rs]) for c in cols})


def _bits(column: pa.ChunkedArray) -> list[Any]:
    """A column's values, floats as their IEEE-754 bytes (NaN equals NaN, -0.0 is not 0.0)."""
    values = column.to_pylist()
    if pa.types.is_floating(column.type):
        return [None if v is None else struct.pack("<d", v) for v in values]
    return values


def same_table(a: pa.Table, b: pa.Table, ignore: Sequence[str] = ("wall_time_s",)) -> bool:
    """The two tables have the same columns, types and values bit for bit (``ignore``
    aside: the wall time differs from run to run)."""
    a = a.drop_columns([c for c in ignore if c in a.column_names])
    b = b.drop_columns([c for c in ignore if c in b.column_names])
    if a.schema != b.schema:
        return False
    return all(_bits(a.column(c)) == _bits(b.column(c)) for c in a.column_names)


def columns(
    scenarios: Sequence[Mapping[str, Any]],
    with_reference: bool,
    with_extension: bool = False,
    metrics: Sequence[str] = (),
) -> list[str]:
    """Every column a table of these scenarios can have (to check a spec's table.columns)."""
    models = list(dict.fromkeys(s["model"] for s in scenarios))
    states = list(dict.fromkeys(n for m in models for n in registry.get(m).state_names))
    names = ["scenario", "key", *dict.fromkeys(k for s in scenarios for k in s), *OUTCOME]
    names += [f"{m}.{n}" for m in STATE_METRICS for n in states]
    if with_reference:
        names += [f"{m}.{n}" for m in REFERENCE_METRICS for n in states] + ["reference"]
    if with_extension:
        names += [f"{m}.{n}" for m in ENCLOSURE_METRICS for n in states] + ["extension"]
    for m in metrics:
        d = DERIVED[m]
        if other := [x for x in models if x not in d.models]:
            raise SpecError(
                f"table.metrics: {m} is for {', '.join(d.models)} scenarios, not {other[0]}"
            )
        names += d.columns
    return [*names, "wall_time_s", "bands_file"]


def check_columns(wanted: Sequence[str], available: Sequence[str]) -> None:
    for c in wanted:
        if c not in available:
            raise SpecError(f"table.columns: unknown column {c!r}; known: {', '.join(available)}")


def _atomic(path: Path, write) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_parquet(table: pa.Table, path: str | Path) -> Path:
    import pyarrow.parquet as pq

    return _atomic(Path(path), lambda p: pq.write_table(table, p))


def write_csv(table: pa.Table, path: str | Path) -> Path:
    import pyarrow.csv as pcsv

    return _atomic(Path(path), lambda p: pcsv.write_csv(table, p))


def markdown(table: pa.Table, columns: Sequence[str] | None = None) -> str:
    """A Markdown table of the chosen columns (default: the inputs that vary, the status
    and the per-state metrics); numbers to 4 significant digits."""
    data = table.to_pydict()
    if columns is None:
        skip = {"scenario", "key", "reference", "extension", "wall_time_s", "bands_file", "error"}
        columns = [
            c for c in data if c not in skip and (len({repr(v) for v in data[c]}) > 1
                                                  or c.split(".")[0] in STATE_METRICS)
        ]  # fmt: skip
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    for i in range(table.num_rows):
        cells = []
        for c in columns:
            v = data[c][i]
            cells.append("" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def update_markdown(path: str | Path, name: str, text: str) -> Path:
    """Write ``text`` to ``path``; if the file has ``<!-- sweep-table NAME -->`` ...
    ``<!-- /sweep-table -->``, only the block between the markers is replaced."""
    path = Path(path)
    begin, end = f"<!-- sweep-table {name} -->", "<!-- /sweep-table -->"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if pattern.search(old):
        new = pattern.sub(lambda _: f"{begin}\n{text}{end}", old, count=1)
    else:
        new = text
    return _atomic(path, lambda p: p.write_text(new, encoding="utf-8"))
