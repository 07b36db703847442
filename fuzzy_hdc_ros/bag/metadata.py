"""rosbag2's bag metadata (version 9): the ``rosbag2`` MCAP metadata record (key
``serialized_metadata``) and a bag directory's ``metadata.yaml``.

Both hold the same YAML (rosbag2_storage's ``YAML::convert<BagMetadata>``); ``metadata.yaml``
nests it under ``rosbag2_bagfile_information`` (``MetadataIo::write_metadata``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from fuzzy_hdc_ros.bag import yamlcpp
from fuzzy_hdc_ros.bag.qos import QosProfile

VERSION = 9
#: the top-level key of a bag directory's metadata.yaml
FILE_KEY = "rosbag2_bagfile_information"
#: rosbag2's starting_time when no message was written (time_point::max())
NO_START = 2**63 - 1


@dataclass
class TopicRecord:
    """One entry of ``topics_with_message_count``."""

    name: str
    type: str
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0
    serialization_format: str = "cdr"


def build(
    *,
    file_name: str,
    topics: list[TopicRecord],
    start_ns: int | None,
    end_ns: int | None,
    ros_distro: str = "jazzy",
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The metadata as a mapping in rosbag2's key order (one file, ``file_name``)."""
    count = sum(t.message_count for t in topics)
    if start_ns is None or end_ns is None:
        start, duration = NO_START, 0
    else:
        start, duration = start_ns, end_ns - start_ns
    node: dict[str, Any] = {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": [q.to_yaml_node() for q in t.offered_qos_profiles],
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }
    return node


def serialize(**fields: Any) -> str:
    """The YAML text rosbag2 (Jazzy) stores in the ``rosbag2`` metadata record (the fields of
    :func:`build`)."""
    return yamlcpp.dump(build(**fields))


def file_text(node: dict[str, Any]) -> str:
    """The text of a bag directory's ``metadata.yaml`` for a mapping from :func:`build`."""
    return yamlcpp.dump({FILE_KEY: node})


def parse(text: str) -> dict[str, Any]:
    """Parse ``serialized_metadata`` (any version); ValueError when it is not a mapping."""
    node = yamlcpp.load(text)
    if not isinstance(node, dict):
        raise ValueError("serialized_metadata is not a YAML mapping")
    return node


def parse_file(text: str) -> dict[str, Any]:
    """Parse a ``metadata.yaml`` (any version); ValueError when it has no
    ``rosbag2_bagfile_information`` mapping."""
    node = yamlcpp.load(text)
    inner = node.get(FILE_KEY) if isinstance(node, dict) else None
    if not isinstance(inner, dict):
        raise ValueError(f"no {FILE_KEY} mapping")
    return inner
