"""``fuzzy-hdc demo``: the main job, in one command that ends by itself."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", default="out/demo", help="directory for the results")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from fuzzy_hdc_ros.paper import reproduce

    out = Path(args.output)
    paths = reproduce(out / "figures")
    print(f"demo: reproduced the seed paper's experiments: {len(paths)} files in {out}/figures")
    return 0
