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
    from fuzzy_hdc_ros.bag.bands import load_bands
    from fuzzy_hdc_ros.bag.plotting import plot_bands
    from fuzzy_hdc_ros.cli.bag_output import print_unchecked, warnings_as_lines

    paths = [args.bag_path, *([args.overlay] if args.overlay else [])]
    spans = [time_span(p) for p in paths]
    origins, xlabel = [s[0] for s in spans], "time since bag start [s]"
    if len(spans) == 2 and overlap(*spans):  # one clock: the same origin for both
        origins = [min(origins)] * 2
        xlabel = "time since the earlier bag's start [s]"
    elif len(spans) == 2:
        print(
            f"{args._prog}: {paths[0]} and {paths[1]} have no time in common: aligned by "
            "their starts",
            file=sys.stderr,
        )
    loaded = []
    for path, o in zip(paths, origins, strict=True):
        since = None if args.start is None else o + round(args.start * 1e9)
        until = None if args.end is None else o + round(args.end * 1e9)
        with warnings_as_lines():
            loaded.append(load_bands(path, args.max_points, o, since, until))
        print_unchecked(loaded[-1])
    data, over = loaded[0], (loaded[1] if len(loaded) == 2 else None)
    title = Path(args.bag_path).name if args.title is None else args.title
    labels = (Path(args.bag_path).stem, Path(args.overlay).stem) if args.overlay else ("", "")
    out = plot_bands(data, args.output, title=title, overlay=over, labels=labels, xlabel=xlabel)
    print(f"wrote {out}")
    return 0


def time_span(path: str) -> tuple[int, int]:
    """The first and last log time (ns) of a bag; BagError when it holds no messages."""
    from fuzzy_hdc_ros.bag.errors import BagError
    from fuzzy_hdc_ros.bag.reader import BagReader

    with BagReader(path) as reader:
        if reader.start_ns is None:
            raise BagError(f"{path}: the bag holds no messages")
        return reader.start_ns, reader.start_ns + reader.duration_ns


def overlap(a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether two time spans share a moment."""
    return a[0] <= b[1] and b[0] <= a[1]
