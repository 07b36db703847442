"""A finalized copy of a bag that was not closed (SIGKILL, full disk, truncated copy), which no
library makes: mcap's and rosbags' readers refuse such a file.

Like ``ros2 bag reindex``, but for one MCAP file (alone or in a bag directory) and into a new
bag (a ``.mcap`` file or a bag directory, :func:`~.writer.open_bag`): the messages
:class:`~.reader.BagReader` recovers (every complete chunk, CRC-checked) are written again
with :class:`~.writer.BagWriter`, topics with their recorded types, definitions, type hashes
and offered QoS, so the copy has chunk and message indexes, statistics, a summary and the
``rosbag2`` metadata record, and mcap's own reader and ``rosbags`` open it.
"""

from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from fuzzy_hdc_ros.bag import layout
from fuzzy_hdc_ros.bag.catalog import Progress, Recovery
from fuzzy_hdc_ros.bag.errors import BagError
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.writer import open_bag

#: custom_data key of the copy: the spans the source lost, as JSON ``[[start_ns, end_ns,
#: why], ...]`` (re-simulation treats them as gaps)
LOST_SPANS = "fuzzy_hdc.lost_spans"


@dataclass
class ReindexResult:
    """What :func:`reindex_bag` wrote, and what it could not: ``first_ns`` and ``last_ns``
    the log times of the first and last message kept; ``progress`` the source's last writer
    progress record (how far its writer had got, :class:`~.catalog.Progress`); ``lost`` the
    spans lost inside the recording (damaged chunks: start, end, why)."""

    output: Path
    messages: int = 0
    topics: int = 0
    recovery: Recovery | None = None
    damage: list[str] = field(default_factory=list)
    first_ns: int | None = None
    last_ns: int | None = None
    progress: Progress | None = None
    lost: list[tuple[int, int, str]] = field(default_factory=list)


def lost_spans(reader: BagReader, custom: dict[str, str]) -> list[tuple[int, int, str]]:
    """The spans a bag lost inside it: those an earlier reindex recorded (``custom``'s
    LOST_SPANS) and the damaged chunks the reader met, by start time."""
    spans = []
    with contextlib.suppress(ValueError, TypeError):
        spans = [(int(a), int(b), str(w)) for a, b, w in json.loads(custom.get(LOST_SPANS, "[]"))]
    for offset, a, b in reader.integrity.damaged_chunks:
        if a is not None and b is not None:
            spans.append(
                (int(a), int(b), f"chunk at offset {offset} of {reader.path.name} damaged")
            )
    return sorted(spans)


def default_output(path: str | Path) -> Path:
    """``run.mcap`` -> ``run.reindexed.mcap``; the bag directory ``run`` -> the bag directory
    ``run.reindexed`` (next to it)."""
    path = Path(path)
    if path.is_dir():
        return path.with_name(f"{path.name}.reindexed")
    return path.with_name(f"{path.stem}.reindexed.mcap")


def reindex_bag(
    path: str | Path,
    output: str | Path | None = None,
    *,
    overwrite: bool = False,
    compression: str | None = None,
) -> ReindexResult:
    """Write a finalized copy of the bag at ``path`` (default :func:`default_output`).

    ``path`` and ``output`` are ``.mcap`` files or bag directories. ``compression``: of the
    copy's chunks (default: that of the source's first chunk; none, rosbag2's default, when
    the source has no chunk). BagError when the source is not a ROS 2 bag (``cdr`` messages)
    or the output exists and ``overwrite`` is False. The copy keeps topics, types, definitions,
    offered QoS, log and publish times and data; message sequence numbers are not kept.
    """
    out = default_output(path) if output is None else Path(output)
    tgt = layout.target(out)
    with BagReader(path) as reader:
        source_places = {reader.path.resolve()}
        if reader.directory is not None:
            source_places.add(reader.directory.resolve())
        if any(p.exists() and p.resolve() in source_places for p in (tgt.mcap, tgt.shown)):
            raise BagError(f"{out}: reindex writes a copy; give another output")
        channels = [reader.channels[c] for c in sorted(reader.channels)]
        for info in channels:
            if info.serialization_format != "cdr" or not info.type:
                raise BagError(
                    f"{path}: topic {info.name} is not a ROS 2 topic (encoding "
                    f"{info.serialization_format!r}, schema {info.type!r}); cannot reindex"
                )
        if compression is None:
            first = reader.chunk_indexes[0].compression if reader.chunk_indexes else "none"
            compression = first or "none"
        meta = reader.metadata or {}
        custom = meta.get("custom_data")
        custom = {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
        result = ReindexResult(out, recovery=reader.recovery, progress=reader.progress)
        for _ in reader.chunks():  # every chunk checked first: the damaged ones' spans
            pass
        result.lost = lost_spans(reader, custom)
        if result.lost:
            custom[LOST_SPANS] = json.dumps([list(x) for x in result.lost])
        with open_bag(
            out,
            compression=compression,
            overwrite=overwrite,
            ros_distro=reader.ros_distro or "jazzy",
            custom_data=custom or None,
        ) as writer:
            for info in channels:
                writer.add_topic(
                    info.name,
                    info.type,
                    info.offered_qos_profiles or None,
                    definition=(info.schema_encoding, info.schema_text),
                    type_hash=info.type_hash,
                )
            result.topics = len(writer.topics)
            for m in reader.messages(raw=True):
                result.messages += writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
                t = m.log_time_ns
                result.first_ns = t if result.first_ns is None else min(result.first_ns, t)
                result.last_ns = t if result.last_ns is None else max(result.last_ns, t)
        result.damage = list(reader.integrity.damage)
    return result
