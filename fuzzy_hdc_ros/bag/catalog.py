"""What a bag holds, as its summary or a scan finds it: mcap's Schema, Channel, Message and
Metadata records booked with their rosbag2 meaning (types, QoS, type hashes, counts), which
mcap's ``Summary`` does not carry."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mcap.records import Channel, ChunkIndex, Message, Metadata, Schema

from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.integrity import Integrity
from fuzzy_hdc_ros.bag.qos import QosProfile, parse_profiles

#: the name of the writer's progress records (:meth:`~.writer.BagWriter.write_progress`)
PROGRESS = "fuzzy_hdc.progress"


@dataclass(frozen=True)
class Progress:
    """A writer's progress record: the messages it had accepted and the last one's log time."""

    accepted: int
    last_log_time_ns: int


@dataclass
class TopicInfo:
    """A topic (MCAP channel) of a bag."""

    name: str
    type: str
    channel_id: int
    message_count: int = 0
    serialization_format: str = "cdr"
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_hash: str = ""
    schema_encoding: str = ""
    schema_text: str = ""


class Catalog:
    """The contents of one bag (the base of :class:`~.reader.BagReader`).

    ``topics``: name -> its first channel; ``channels``: id -> topic; ``message_count``,
    ``start_ns``, ``end_ns`` (log times, None for an empty bag); ``metadata``: the parsed
    rosbag2 ``serialized_metadata`` (None when absent). ``stat_counts``: the summary's
    messages per channel (None without summary); ``data_end`` and ``data_crc``: where the data
    section ends and the CRC its DataEnd record holds (None / 0 when unknown); ``loose``:
    messages sit outside chunks.
    """

    def __init__(self, integrity: Integrity) -> None:
        self.integrity = integrity
        self.topics: dict[str, TopicInfo] = {}
        self.channels: dict[int, TopicInfo] = {}
        self._schemas: dict[int, tuple[str, str, str]] = {}
        self.chunk_list: list[ChunkIndex] = []
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.metadata: dict[str, Any] | None = None
        self.stat_counts: dict[int, int] | None = None
        self.data_end: int | None = None
        self.data_crc = 0
        self.loose = False
        #: the latest writer progress record found (a scan books every one)
        self.progress: Progress | None = None

    def add(self, record: Any) -> None:
        """Book a Schema, Channel, Message, rosbag2 or progress Metadata record (others are
        ignored)."""
        if isinstance(record, Message):
            self.count(record.channel_id, 1, record.log_time, record.log_time)
        elif isinstance(record, Schema):
            text = bytes(record.data).decode("utf-8", "replace")
            self._schemas[record.id] = (record.name, record.encoding, text)
        elif isinstance(record, Channel) and record.id not in self.channels:
            self._add_channel(record)
        elif isinstance(record, Metadata) and record.name == PROGRESS:
            try:
                p = Progress(
                    int(record.metadata["accepted"]), int(record.metadata["last_log_time_ns"])
                )
            except (KeyError, ValueError):
                self.integrity.report("a progress record is damaged; ignored")
                return
            if self.progress is None or p.accepted >= self.progress.accepted:
                self.progress = p
        elif isinstance(record, Metadata) and record.name == "rosbag2":
            text = record.metadata.get("serialized_metadata")
            try:
                self.metadata = md.parse(text) if text else self.metadata
            except Exception:  # yaml errors of any kind: the metadata is optional
                self.metadata = None
                self.integrity.report("the rosbag2 metadata is not valid YAML (damaged); ignored")

    def _add_channel(self, ch: Channel) -> None:
        name, enc, text = self._schemas.get(ch.schema_id, ("", "", ""))
        try:
            profiles = parse_profiles(ch.metadata.get("offered_qos_profiles", ""))
        except Exception:  # yaml errors of any kind: the QoS metadata is optional
            profiles = []
        info = TopicInfo(
            name=ch.topic,
            type=name,
            channel_id=ch.id,
            serialization_format=ch.message_encoding,
            offered_qos_profiles=profiles,
            type_hash=ch.metadata.get("topic_type_hash", ""),
            schema_encoding=enc,
            schema_text=text,
        )
        self.channels[ch.id] = info
        self.topics.setdefault(ch.topic, info)

    def count(self, channel: int, n: int, first: int, last: int) -> None:
        """Book ``n`` messages of ``channel`` with log times from ``first`` to ``last``."""
        self.message_count += n
        self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
        self.end_ns = last if self.end_ns is None else max(self.end_ns, last)
        if channel in self.channels:
            self.channels[channel].message_count += n
