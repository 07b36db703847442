"""rosbag2's bag metadata (version 9), YAML by PyYAML: builds the mapping that rosbags' writer
builds only inside its ``close`` (no library offers it alone).

The ``rosbag2`` MCAP metadata record (key ``serialized_metadata``) and a bag directory's
``metadata.yaml`` hold the same mapping (rosbag2_storage's ``YAML::convert<BagMetadata>``,
keys in its order); ``metadata.yaml`` nests it under ``rosbag2_bagfile_information``. The text
follows yaml-cpp's block layout (sequences indented under their key, ``""``, ``~``, no final
newline), as rosbag2's own files.
"""

from __future__ import annotations

from typing import Any

import yaml

VERSION = 9
#: the top-level key of a bag directory's metadata.yaml
FILE_KEY = "rosbag2_bagfile_information"
#: rosbag2's starting_time when no message was written (time_point::max())
NO_START = 2**63 - 1


class _Dumper(yaml.SafeDumper):
    """yaml-cpp's block style: a sequence is indented under its key; no anchors."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> Any:
        return super().increase_indent(flow, False)

    def ignore_aliases(self, data: Any) -> bool:
        return True


_Dumper.add_representer(type(None), lambda d, _: d.represent_scalar("tag:yaml.org,2002:null", "~"))
_Dumper.add_representer(
    str, lambda d, s: d.represent_scalar("tag:yaml.org,2002:str", s, style=None if s else '"')
)


def dump(value: dict[str, Any] | list[Any]) -> str:
    """The YAML document for a mapping or a sequence, without a final newline."""
    text = yaml.dump(value, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=float("inf"))
    return text.rstrip("\n")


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
    start, duration = (
        (NO_START, 0) if start_ns is None or end_ns is None else (start_ns, end_ns - start_ns)
    )
    span = {
        "starting_time": {"nanoseconds_since_epoch": start},
        "duration": {"nanoseconds": duration},
    }
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": span["duration"],
        "starting_time": span["starting_time"],
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, **span, "message_count": count}],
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
