"""``fuzzy-hdc plot FILE -o out.png``: alpha-level bands of the bounds topics over time."""

from __future__ import annotations

import argparse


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
        help="a second bag (e.g. the extension method's attainable set) drawn over the bands",
    )


def run(args: argparse.Namespace) -> int:
    """Load the bands (decimated, every chunk CRC-checked) and write the figure; damaged
    chunks are skipped with a warning."""
    from pathlib import Path

    from fuzzy_hdc_ros.errors import InvalidInputError

    if args.max_points < 10:
        raise InvalidInputError("--max-points must be at least 10")
    from fuzzy_hdc_ros.bag.bands import load_bands
    from fuzzy_hdc_ros.bag.plotting import plot_bands
    from fuzzy_hdc_ros.cli.bag_output import print_unchecked, warnings_as_lines

    with warnings_as_lines():
        data = load_bands(args.bag_path, max_points=args.max_points)
    print_unchecked(data)
    over = None
    if args.overlay:
        with warnings_as_lines():
            over = load_bands(args.overlay, max_points=args.max_points)
        print_unchecked(over)
    title = Path(args.bag_path).name if args.title is None else args.title
    labels = (Path(args.bag_path).stem, Path(args.overlay).stem) if args.overlay else ("", "")
    out = plot_bands(data, args.output, title=title, overlay=over, labels=labels)
    print(f"wrote {out}")
    return 0
