"""The results table: one row per scenario, its inputs and what the store holds for it.

Columns: ``scenario`` (its index in the spec), ``key`` (the store key), the scenario's keys
(flattened: ``params.mu``, ``initial.position``, ...; a column that holds a fuzzy number
anywhere is text ``a,b,c,d``), ``status`` (ok, diverged, error; lost or missing when the
store has nothing), ``error``, the metrics of :mod:`.scenario`, the core error against the
reference scenario where the spec names one, the enclosure of the extension envelope where a
scenario's ``solution: extension`` counterpart was run, and ``wall_time_s`` (the only column
that differs between two runs of the same sweep).
"""

from __future__ import annotations

import functools
import math
import os
import re
import struct
import uuid
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.offline.sweep.keys import SpecError, hashed, table_order
from fuzzy_hdc_ros.offline.sweep.scenario import STATE_METRICS
from fuzzy_hdc_ros.offline.sweep.store import Store, Stored, scenario_key

#: stored references kept in memory while the table is built (an LRU cache)
REFERENCE_CACHE = 256
OUTCOME = ("status", "error", "divergence_time", "t_final", "fallbacks")
#: the key that tells the two kinds of solution apart, and its two values
SOLUTION_KEY, GH, EXTENSION = "solution", "gh", "extension"


def core_error(run: Stored | None, ref: Stored | None) -> dict[str, float]:
    """Per state, the largest |core midpoint - the reference's| over the run's samples up to
    the reference's last sample (the reference linearly interpolated in time); NaN when
    either has no samples."""
    if run is None:
        return {}
    names = run.state_names
    out = {f"core_error.{n}": math.nan for n in names}
    if ref is None or len(run.t) == 0 or len(ref.t) == 0:
        return out
    m = run.t <= ref.t[-1]
    if not m.any():
        return out
    for i, n in enumerate(names):
        mid = 0.5 * (run.core[m, i, 0] + run.core[m, i, 1])
        ref_mid = 0.5 * (ref.core[:, i, 0] + ref.core[:, i, 1])
        out[f"core_error.{n}"] = float(np.abs(mid - np.interp(run.t[m], ref.t, ref_mid)).max())
    return out


def enclosure_against_extension(gh: Stored, ext: Stored) -> dict[str, float]:
    """The hook for ``solution: extension`` (issue 11): per state, the share of the gH run's
    samples at which its support contains the extension envelope's support (the envelope
    interpolated to the gH sample times), and the median ratio of the two support widths.
    NaN where the two runs share no samples."""
    names = gh.state_names
    out: dict[str, float] = {}
    n_common = min(len(gh.t), len(ext.t))
    m = gh.t <= ext.t[-1] if n_common else np.zeros(len(gh.t), bool)
    for i, n in enumerate(names):
        if not m.any():
            out[f"enclosure.{n}"] = out[f"width_ratio.{n}"] = math.nan
            continue
        lo = np.interp(gh.t[m], ext.t, ext.support[:, i, 0])
        hi = np.interp(gh.t[m], ext.t, ext.support[:, i, 1])
        g_lo, g_hi = gh.support[m, i, 0], gh.support[m, i, 1]
        out[f"enclosure.{n}"] = float(np.mean((g_lo <= lo) & (hi <= g_hi)))
        w_ext = hi - lo
        ok = w_ext > 0
        ratio = (g_hi - g_lo)[ok] / w_ext[ok]
        out[f"width_ratio.{n}"] = float(np.median(ratio)) if ok.any() else math.nan
    return out


def _counterpart(scenario: Mapping[str, Any]) -> dict[str, Any] | None:
    """The same scenario solved by the extension method, for a gH scenario that names its
    solution (the ``solution`` key arrives with issue 11); None otherwise."""
    if scenario.get(SOLUTION_KEY, EXTENSION) != GH:
        return None
    return hashed(scenario) | {SOLUTION_KEY: EXTENSION}


def _outcome(stored: Stored | None, lost: str | None) -> dict[str, Any]:
    if stored is None:
        return {"status": "lost" if lost is not None else "missing", "error": lost or ""}
    meta = stored.meta
    row = {k: meta[k] for k in OUTCOME if k in meta}
    for metric in STATE_METRICS:
        row |= {f"{metric}.{n}": meta[f"{metric}.{n}"] for n in stored.state_names
                if f"{metric}.{n}" in meta}  # fmt: skip
    return row


def rows(
    scenarios: Sequence[Mapping[str, Any]],
    references: Sequence[Mapping[str, Any] | None],
    store: Store,
    lost: Mapping[str, str] | None = None,
    bands: Mapping[str, str] | None = None,
) -> list[dict[str, Any]]:
    """The table's rows as dicts (the columns in the order they first appear)."""
    lost = lost or {}

    @functools.lru_cache(maxsize=REFERENCE_CACHE)
    def shared(key: str) -> Stored | None:
        """A reference or counterpart with its arrays (often the same for many rows)."""
        return store.read(key)

    out = []
    for i, (scenario, reference) in enumerate(zip(scenarios, references, strict=True)):
        key = scenario_key(scenario)
        twin = _counterpart(scenario)
        stored = store.read(key, arrays=reference is not None or twin is not None)
        row: dict[str, Any] = {"scenario": i, "key": key, **scenario}
        row |= _outcome(stored, lost.get(key))
        if reference is not None:
            rkey = scenario_key(reference)
            row |= core_error(stored, shared(rkey))
            row["reference"] = rkey
        if twin is not None and stored is not None and (ext := shared(scenario_key(twin))):
            row |= enclosure_against_extension(stored, ext)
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
    per_state = [f"{m}.{n}" for m in (*STATE_METRICS, "core_error") for n in states]
    first = ["scenario", "key", *inputs, *OUTCOME, *per_state, "reference"]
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
) -> pa.Table:
    """The results table (pyarrow) of a sweep's scenarios from what the store holds."""
    rs = rows(scenarios, references, store, lost, bands)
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


def columns(scenarios: Sequence[Mapping[str, Any]], with_reference: bool) -> list[str]:
    """Every column a table of these scenarios can have (to check a spec's table.columns)."""
    models = list(dict.fromkeys(s["model"] for s in scenarios))
    states = list(dict.fromkeys(n for m in models for n in registry.get(m).state_names))
    names = ["scenario", "key", *dict.fromkeys(k for s in scenarios for k in s), *OUTCOME]
    names += [f"{m}.{n}" for m in STATE_METRICS for n in states]
    if with_reference:
        names += [f"core_error.{n}" for n in states] + ["reference"]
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
        skip = {"scenario", "key", "reference", "wall_time_s", "bands_file", "error"}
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
