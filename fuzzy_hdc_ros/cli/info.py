"""``fuzzy-hdc info BAG``: what ``ros2 bag info`` prints (rosbag2's ``format_bag_meta_data``,
which no Python library prints), read from the bag's summary.

BAG is a ``.mcap`` file or a bag directory (``metadata.yaml`` and its ``.mcap``).

The summary CRC is checked; ``--verify`` also reads every chunk (chunk CRCs, message indexes,
the data-section CRC and the summary's counts) and prints what it found.
"""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.reader import BagReader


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


def is_service_event(topic: str, type_name: str) -> bool:
    """rosbag2's test for a service-event channel (``.../_service_event``, ``*/srv/*_Event``)."""
    return (
        topic.endswith("/_service_event")
        and len(topic) > len("/_service_event")
        and "/srv/" in type_name
        and type_name.endswith("_Event")
    )


_INDENT = 19


def format_size(size: int) -> str:
    """rosbag2's ``format_file_size``: B, KiB, MiB, ... with one decimal above bytes."""
    value, units, i = float(size), ["B", "KiB", "MiB", "GiB", "TiB"], 0
    while value >= 1024 and i < 4:
        value /= 1024
        i += 1
    return f"{value:.0f} {units[i]}" if i == 0 else f"{value:.1f} {units[i]}"


def _seconds(ns: int) -> str:
    sec, frac = divmod(ns, 10**9)
    return f"{sec}.{frac:09d}"


def format_time_point(ns: int) -> str:
    """``Mon dd yyyy HH:MM:SS.nnnnnnnnn (sec.nnnnnnnnn)`` in local time, like rosbag2."""
    sec, frac = divmod(ns, 10**9)
    try:
        tm = time.localtime(sec)
        date = time.strftime("%b %e %Y", tm)
        clock = time.strftime("%H:%M:%S", tm)
    except (OverflowError, OSError, ValueError):
        date, clock = "?", "?"
    return f"{date} {clock}.{frac:09d} ({_seconds(ns)})"


def format_info(reader: BagReader, shown_path: str | None = None) -> str:
    """The text ``ros2 bag info`` prints (``format_bag_meta_data``), without the final newline.

    ``Files`` is ``shown_path`` (default: the file name inside a bag directory, as rosbag2
    prints its ``relative_file_paths``, else the file's path); ``Bag size`` counts every file
    of a bag directory.
    """
    if shown_path is None:
        shown_path = reader.path.name if reader.directory is not None else str(reader.path)
    topics = [reader.channels[c] for c in sorted(reader.channels)]
    services = [t for t in topics if is_service_event(t.name, t.type)]
    plain = [t for t in topics if not is_service_event(t.name, t.type)]
    start = reader.start_ns or 0
    end = start + reader.duration_ns
    lines = [
        "",
        f"Files:             {shown_path}",
        f"Bag size:          {format_size(reader.bag_size)}",
        "Storage id:        mcap",
        f"ROS Distro:        {reader.ros_distro or 'unknown'}",
        f"Duration:          {_seconds(reader.duration_ns)}s",
        f"Start:             {format_time_point(start)}",
        f"End:               {format_time_point(end)}",
        f"Messages:          {reader.message_count - sum(t.message_count for t in services)}",
    ]
    pad = " " * _INDENT
    topic_lines = [
        f"Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | "
        f"Serialization Format: {t.serialization_format}"
        for t in plain
    ]
    lines.append("Topic information: " + (topic_lines[0] if topic_lines else ""))
    lines += [pad + x for x in topic_lines[1:]]
    lines.append(f"Service:           {len(services)}")
    service_lines = [
        f"Service: {t.name[: -len('/_service_event')]} | Type: {t.type[: -len('_Event')]} | "
        f"Event Count: {t.message_count} | Serialization Format: {t.serialization_format}"
        for t in services
    ]
    if service_lines:
        lines.append("Service information: " + service_lines[0])
        lines += [" " * (_INDENT + 2) + x for x in service_lines[1:]]
    else:
        lines.append("Service information: ")
    return "\n".join(lines)
