"""``fuzzy-hdc reindex BAG [-o OUT]``: a finalized copy of a bag that was not closed.

Like ``ros2 bag reindex``: for a recording killed by SIGKILL, stopped by a full disk or cut
short, it writes the messages the reader recovers (every complete, CRC-checked chunk) to a new
file with indexes, statistics, a summary and the rosbag2 metadata, which mcap's reader and
rosbags open. The source is never changed.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.reindex import ReindexResult


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``reindex``."""
    parser.add_argument(
        "bag_path", metavar="BAG", help="the .mcap file or bag directory to reindex"
    )
    parser.add_argument(
        "-o",
        "--output",
        default=None,
        help="the copy to write: a .mcap file or a bag directory (default FILE.reindexed.mcap, "
        "or DIR.reindexed for a bag directory)",
    )
    parser.add_argument(
        "-f", "--overwrite", action="store_true", help="overwrite an existing output file"
    )
    parser.add_argument(
        "--compression",
        choices=("zstd", "lz4", "none"),
        default=None,
        help="chunk compression of the copy (default: that of the source)",
    )


def run(args: argparse.Namespace) -> int:
    """Write the copy; print what was recovered and what was lost."""
    import sys

    from fuzzy_hdc_ros.bag.errors import BagExistsError
    from fuzzy_hdc_ros.bag.reindex import default_output, reindex_bag
    from fuzzy_hdc_ros.cli.bag_output import warnings_as_lines
    from fuzzy_hdc_ros.errors import InvalidInputError

    out = args.output or default_output(args.bag_path)
    try:
        with warnings_as_lines():
            result = reindex_bag(
                args.bag_path, out, overwrite=args.overwrite, compression=args.compression
            )
    except BagExistsError:
        raise InvalidInputError(f"{out} exists (use -f/--overwrite)") from None
    lost = "" if result.recovery is None else f"; {result.recovery.describe()}"
    print(
        f"Wrote {result.output}: {result.messages} messages on {result.topics} topics{lost}",
        file=sys.stderr,
    )
    print(describe_kept(result), file=sys.stderr)
    for line in lost_in_time(result):
        print(f"lost: {line}", file=sys.stderr)
    return 0


def lost_in_time(result: ReindexResult) -> list[str]:
    """What was lost, in time, one line each (empty when nothing was)."""
    if result.first_ns is None or result.last_ns is None:
        return []
    t0 = result.first_ns
    lines = [
        f"{a * 1e-9 - t0 * 1e-9:.6g} .. {b * 1e-9 - t0 * 1e-9:.6g} s after the first message: {why}"
        for a, b, why in result.lost
    ]
    p = result.progress
    if p is not None and (p.last_log_time_ns > result.last_ns or p.accepted > result.messages):
        span = max(p.last_log_time_ns - result.last_ns, 0) * 1e-9
        upto = (p.last_log_time_ns - t0) * 1e-9
        lines.append(
            f"never reached the file: {max(p.accepted - result.messages, 0)} messages in the "
            f"{span:.3g} s after the last one kept, up to {upto:.6g} s (the writer's last "
            "progress record; what the recording node still held is not counted)"
        )
    elif result.recovery is not None:
        lines.append("no progress record in the file says what came after the last message kept")
    return lines


def describe_kept(result: ReindexResult) -> str:
    """``kept messages up to log time ... (... s after the first)``."""
    if result.first_ns is None or result.last_ns is None:
        return "no message kept"
    return (
        f"the last message kept is at log time {result.last_ns * 1e-9:.9f} s "
        f"({(result.last_ns - result.first_ns) * 1e-9:.6g} s after the first)"
    )
