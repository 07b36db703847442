"""``make bench``: run the workloads and write docs/BENCHMARKS.md.

``python -m tools.bench`` (from the repository's root) runs every workload of
``tools/bench/registry.py`` and rewrites the page; ``python -m tools.bench NAME ...`` runs
only those and replaces their tables. A workload that fails keeps its old table, and the
exit code is 1.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
import traceback
from pathlib import Path

from tools.bench import page
from tools.bench.registry import WORKLOADS, Row, fmt, load


def _print(name: str, rows: list[Row]) -> None:
    for r in rows:
        target = (
            f"  [target {r.target}: {'met' if r.target.met(r.value) else 'NOT met'}]"
            if (r.target)
            else ""
        )
        print(f"{name:>12}  {r.id:<40} {fmt(r.value):>12} {r.unit}{target}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "workloads",
        nargs="*",
        metavar="WORKLOAD",
        help=f"workloads to run (default: all): {', '.join(WORKLOADS)}",
    )
    ap.add_argument("--page", type=Path, default=page.PAGE, help="the page to write")
    ap.add_argument("--no-page", action="store_true", help="print the rows only")
    args = ap.parse_args(argv)
    names = args.workloads or list(WORKLOADS)
    unknown = [n for n in names if n not in WORKLOADS]
    if unknown:
        print(
            f"bench: unknown workload {unknown[0]!r} (known: {', '.join(WORKLOADS)})",
            file=sys.stderr,
        )
        return 2
    old = args.page.read_text(encoding="utf-8") if args.page.exists() else ""
    here = page.machine()
    partial = set(names) != set(WORKLOADS)
    if partial and not args.no_page and old and page.machine_block(old) != here:
        print(
            f"bench: {args.page} describes another machine or environment; run every "
            "workload (make bench) to rewrite it",
            file=sys.stderr,
        )
        return 2
    bodies = page.blocks(old)
    failed = []
    for name in names:
        workload = load(name)
        print(f"running {name} ...", file=sys.stderr, flush=True)
        when, t0 = datetime.datetime.now(datetime.UTC), time.monotonic()
        try:
            with page.LoadSampler() as sampler:
                rows = workload.rows()
        except Exception:  # a workload's failure must not lose the others' tables
            traceback.print_exc()
            failed.append(name)
            continue
        _print(name, rows)
        ids = [r.id for r in rows]
        if len(set(ids)) != len(ids) or not all(i.startswith(f"{name}.") for i in ids):
            print(
                f"bench: the row ids of {name} must be unique and start with '{name}.'",
                file=sys.stderr,
            )
            failed.append(name)
            continue
        bodies[name] = page.render_block(
            workload, rows, sampler, time.monotonic() - t0, when, page.commit()
        )
        if not args.no_page:  # after every workload: a long run that stops keeps what it has
            text = page.compose(here, bodies, page.all_workloads())
            page.write(args.page, text)
    if failed:
        print(f"bench: failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
