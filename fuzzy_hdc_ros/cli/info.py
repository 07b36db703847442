"""``fuzzy-hdc info FILE``: what ``ros2 bag info`` prints, read from the bag's summary."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``info``."""
    parser.add_argument("bag_path", metavar="FILE", help="an MCAP bag (.mcap)")
    parser.add_argument(
        "-t", "--topic-name", action="store_true", help="only print the topic names"
    )


def run(args: argparse.Namespace) -> int:
    """Print the bag's information; a bag without summary is scanned (with a note)."""
    import sys
    import warnings

    from fuzzy_hdc_ros.bag.info import format_info
    from fuzzy_hdc_ros.bag.reader import BagReader, is_service_event

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with BagReader(args.bag_path) as reader:
            if args.topic_name:
                for t in sorted(reader._by_channel.values(), key=lambda t: t.channel_id):
                    if not is_service_event(t.name, t.type):
                        print(t.name)
            else:
                print(format_info(reader, args.bag_path))
            if reader.recovery is not None:
                print(f"note: {reader.recovery.describe()}", file=sys.stderr)
    for w in caught:
        if "no summary" not in str(w.message):
            print(f"warning: {w.message}", file=sys.stderr)
    return 0
