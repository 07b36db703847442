"""``fuzzy-hdc sweep SPEC.yaml -o DIR``: every scenario of a spec, offline, on Dask, one table.

The spec is checked in full first (a bad key, an empty axis, a wrong-signed step: one line,
exit 2, nothing started). Results already in the store are not computed again; a
scenario that fails is a row with its error. Exit 1 when scenarios were lost (a worker
kept dying, the sweep stalled): run the same command again to compute only those.
"""

from __future__ import annotations

import argparse
import math
import sys

from fuzzy_hdc_ros.errors import InvalidInputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.yaml", help="the sweep spec (docs/SWEEPS.md)")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="RESULTS_DIR",
        help="results.parquet, the store and the bands go here",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask cluster (default: a local cluster)",
    )
    where.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local cluster: worker processes (default: one per core)",
    )
    where.add_argument(
        "--sequential",
        action="store_true",
        help="run in this process, one scenario at a time (no Dask)",
    )
    p.add_argument("--csv", action="store_true", help="also write results.csv")
    p.add_argument(
        "--bands",
        choices=["mcap", "table"],
        help="also write each scenario's full bands: MCAP or the CSV table",
    )
    p.add_argument(
        "--markdown",
        metavar="FILE.md",
        help="write the spec's table.columns as Markdown; a file with "
        "<!-- sweep-table NAME --> ... <!-- /sweep-table --> markers has only "
        "that block replaced (NAME: the spec's file name without .yaml)",
    )
    p.add_argument("--store", metavar="DIR", help="the result store (default RESULTS_DIR/store)")
    p.add_argument("--retries", type=int, default=2, help="Dask retries of a task that raised (2)")
    p.add_argument(
        "--max-batch",
        type=int,
        default=50,
        metavar="N",
        help="Dask: at most N scenarios per task (50; 1: a task per scenario)",
    )
    p.add_argument(
        "--stall-timeout",
        type=float,
        default=3600.0,
        metavar="S",
        help="give up the rest when no scenario finished in S s (3600)",
    )
    p.add_argument(
        "--numba-cache-dir",
        metavar="DIR",
        help="NUMBA_CACHE_DIR for workers whose environment sets none",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="check the spec, count the scenarios missing, run nothing",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")


def _check(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise InvalidInputError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler is not None and "://" not in args.scheduler:
        raise InvalidInputError(
            f"--scheduler must look like tcp://HOST:PORT, got {args.scheduler!r}"
        )
    if args.max_batch < 1:
        raise InvalidInputError(f"--max-batch must be >= 1, got {args.max_batch}")
    if args.retries < 0:
        raise InvalidInputError(f"--retries must be >= 0, got {args.retries}")
    if not (math.isfinite(args.stall_timeout) and args.stall_timeout > 0):
        raise InvalidInputError(f"--stall-timeout must be > 0, got {args.stall_timeout}")


def run(args: argparse.Namespace) -> int:
    from fuzzy_hdc_ros.offline.sweep import spec, table
    from fuzzy_hdc_ros.offline.sweep.run import run_sweep
    from fuzzy_hdc_ros.offline.sweep.store import Store

    _check(args)
    sweep = spec.load(args.spec)
    if args.dry_run:
        from pathlib import Path

        store = Store(args.store or Path(args.output) / "store")
        keys = sweep.runs()
        missing = sum(not store.has(k) for k in keys)
        print(
            f"{args.spec}: {len(sweep.scenarios)} scenarios, {len(keys)} distinct runs "
            f"(references and extension runs included), {missing} not in the store"
        )
        return 0
    res = run_sweep(
        sweep,
        args.output,
        store_dir=args.store,
        sequential=args.sequential,
        scheduler=args.scheduler,
        workers=args.workers,
        bands=args.bands,
        csv=args.csv,
        progress=not args.quiet,
        retries=args.retries,
        stall_timeout=args.stall_timeout,
        max_batch=args.max_batch,
        numba_cache_dir=args.numba_cache_dir,
    )
    if args.markdown:
        text = table.markdown(res.table, sweep.columns)
        res.paths["markdown"] = table.update_markdown(args.markdown, sweep.name, text)
    if not args.quiet:
        counts = ", ".join(f"{n} {s}" for s, n in res.counts().items())
        print(
            f"{len(sweep.scenarios)} scenarios ({len(res.computed)} computed, "
            f"{len(res.cached)} from the store): {counts}",
            file=sys.stderr,
        )
        for path in res.paths.values():
            print(f"wrote {path}", file=sys.stderr)
    if res.lost:
        first = next(iter(res.lost.values()))
        print(
            f"fuzzy-hdc sweep: {len(res.lost)} scenarios lost (first: {first}); run the "
            "same command again to compute them",
            file=sys.stderr,
        )
        return 1
    return 0
