"""The text ``ros2 bag info`` prints (rosbag2's ``format_bag_meta_data``, which no Python
library prints) for an MCAP bag, from its summary (no scan when present)."""

from __future__ import annotations

import time

from fuzzy_hdc_ros.bag.catalog import is_service_event
from fuzzy_hdc_ros.bag.reader import BagReader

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
