"""``fuzzy-hdc info BAG``: what ``ros2 bag info`` prints, read from the bag's summary.

BAG is a ``.mcap`` file or a bag directory (``metadata.yaml`` and its ``.mcap``).

The summary CRC is checked; ``--verify`` also reads every chunk (chunk CRCs, message indexes,
the data-section CRC and the summary's counts) and prints what it found.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``info``."""
    parser.add_argument(
        "bag_path", metavar="BAG", help="an MCAP bag: a .mcap file or a bag directory"
    )
    parser.add_argument(
        "-t", "--topic-name", action="store_true", help="only print the topic names"
    )
    parser.add_argument(
        "--verify",
        action="store_true",
        help="read every chunk and check all CRCs and indexes (exit 1 when damage is found)",
    )


def run(args: argparse.Namespace) -> int:
    """Print the bag's information; a bag without (intact) summary is scanned, with a warning."""
    from fuzzy_hdc_ros.bag.catalog import is_service_event
    from fuzzy_hdc_ros.bag.info import format_info
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.cli.bag_output import print_unchecked, warnings_as_lines

    with warnings_as_lines(), BagReader(args.bag_path) as reader:
        if args.verify:
            reader.verify()
        if args.topic_name:
            for cid in sorted(reader.channels):
                t = reader.channels[cid]
                if not is_service_event(t.name, t.type):
                    print(t.name)
        else:
            print(format_info(reader, None if reader.directory else args.bag_path))
        if args.verify:
            print(f"Integrity:         {reader.integrity.describe()}")
        print_unchecked(
            reader, "" if args.verify else " (info reads the summary; --verify reads all)"
        )
        damaged = bool(reader.integrity.damage)
    return 1 if args.verify and damaged else 0
