"""``fuzzy-hdc plot FILE -o out.png``: alpha-level bands of the bounds topics over time."""

from __future__ import annotations

import argparse
import math
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``plot``."""
    parser.add_argument(
        "bag_path", metavar="BAG", help="an MCAP bag: a .mcap file or a bag directory"
    )
    parser.add_argument("-o", "--output", required=True, help="image to write (.png, .svg, ...)")
    parser.add_argument(
        "--max-points",
        type=int,
        default=2000,
        help="time bins per topic (each keeps the envelope of its cuts; default 2000)",
    )
    parser.add_argument("--title", default=None, help="figure title (default: the file name)")
    parser.add_argument(
        "--overlay",
        metavar="FILE",
        help="a second bag (e.g. the extension method's attainable set) drawn over the bands, "
        "aligned with the first by their time stamps (by their starts when their times do "
        "not overlap, e.g. an offline bag beside a node's)",
    )
    parser.add_argument(
        "--start", type=float, metavar="S", help="from S s on the time axis (default: its 0)"
    )
    parser.add_argument("--end", type=float, metavar="S", help="up to S s on the time axis")


def run(args: argparse.Namespace) -> int:
    """Load the bands (decimated, every chunk CRC-checked) and write the figure; damaged
    chunks are skipped with a warning."""
    from pathlib import Path

    from fuzzy_hdc_ros.errors import InvalidInputError

    if args.max_points < 10:
        raise InvalidInputError("--max-points must be at least 10")
    for name in ("start", "end"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise InvalidInputError(f"--{name} must be finite, got {v}")
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise InvalidInputError(f"--end {args.end:g} must be after --start {args.start:g}")
    from fuzzy_hdc_ros.bag.bands import load_aligned
    from fuzzy_hdc_ros.cli.bag_output import print_unchecked, warnings_as_lines
    from fuzzy_hdc_ros.offline.plotting import plot_bands

    paths = [args.bag_path, *([args.overlay] if args.overlay else [])]
    with warnings_as_lines():
        loaded, aligned = load_aligned(paths, args.max_points, args.start, args.end)
    for data in loaded:
        print_unchecked(data)
    xlabel = "time since bag start [s]"
    if len(paths) == 2 and aligned:
        xlabel = "time since the earlier bag's start [s]"
    elif len(paths) == 2:
        print(
            f"{args._prog}: {paths[0]} and {paths[1]} have no time in common: aligned by "
            "their starts",
            file=sys.stderr,
        )
    data, over = loaded[0], (loaded[1] if len(loaded) == 2 else None)
    title = Path(args.bag_path).name if args.title is None else args.title
    labels = (Path(args.bag_path).stem, Path(args.overlay).stem) if args.overlay else ("", "")
    out = plot_bands(data, args.output, title=title, overlay=over, labels=labels, xlabel=xlabel)
    print(f"wrote {out}")
    return 0
