"""rosbag2's bag metadata (version 9) as PyYAML's ``safe_dump`` writes it; the mapping is
built here because rosbags' writer builds it only inside its ``close``.

The ``rosbag2`` MCAP metadata record (key ``serialized_metadata``) and a bag directory's
``metadata.yaml`` (nested under ``rosbag2_bagfile_information``) hold the same mapping, keys in
rosbag2_storage's order, without a final newline.
"""

from __future__ import annotations

from typing import Any

import yaml

VERSION = 9
#: the top-level key of a bag directory's metadata.yaml
FILE_KEY = "rosbag2_bagfile_information"
#: rosbag2's starting_time when no message was written (time_point::max())
NO_START = 2**63 - 1


def dump(value: dict[str, Any] | list[Any]) -> str:
    """The YAML document for a mapping or a sequence (block style), without a final newline."""
    return yaml.safe_dump(value, sort_keys=False, allow_unicode=True, width=2**31).rstrip("\n")


def load(text: str) -> Any:
    """Parse YAML safely (libyaml's loader when PyYAML has it)."""
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def build(
    *,
    file_name: str,
    topics: list[dict[str, Any]],
    start_ns: int | None,
    end_ns: int | None,
    ros_distro: str = "jazzy",
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The metadata of one file: ``topics`` are ``{"topic_metadata": ..., "message_count": n}``
    entries of ``topics_with_message_count``."""
    count = sum(t["message_count"] for t in topics)
    empty = start_ns is None or end_ns is None
    start, duration = (NO_START, 0) if empty else (start_ns, end_ns - start_ns)  # type: ignore[operator]
    span = {"nanoseconds_since_epoch": start}, {"nanoseconds": duration}
    files = {"path": file_name, "starting_time": {**span[0]}, "duration": {**span[1]}}
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": span[1],
        "starting_time": span[0],
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{**files, "message_count": count}],  # copies: safe_dump writes no anchors
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }


def parse(text: str, key: str | None = None) -> dict[str, Any]:
    """Parse ``serialized_metadata`` (any version), or with ``key`` a ``metadata.yaml``'s
    mapping under it; ValueError when it is not a mapping."""
    node = load(text)
    if key is not None:
        node = node.get(key) if isinstance(node, dict) else None
    if not isinstance(node, dict):
        raise ValueError(f"no {key} mapping" if key else "serialized_metadata is not a mapping")
    return node
