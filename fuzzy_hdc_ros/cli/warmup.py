"""``fuzzy-hdc warmup``: compile every numba kernel into numba's on-disk cache, and the
package's Python bytecode into its ``__pycache__``, with a progress bar (tqdm) naming each
step."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--no-bag", action="store_true", help="skip writing a first bag (no mcap needed)"
    )


def run(args: argparse.Namespace) -> int:
    import time

    from fuzzy_hdc_ros.offline.warmup import compile_notice, load
    from fuzzy_hdc_ros.solver.numba_internals import kernel_cached

    t0 = time.monotonic()
    with compile_notice(args._prog):
        done = load(bag=not args.no_bag, bytecode=True, progress=True)
    state = kernel_cached()
    where = f" (cache: {state[1]})" if state is not None else ""
    print(f"warmed up {', '.join(done)} in {time.monotonic() - t0:.1f} s{where}")
    return 0
