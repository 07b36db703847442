"""``BagReader``: read MCAP bags (ours, rosbag2's, the Go writer's).

With a summary section the topic list, counts and times come from it without scanning the
data. Without one (a recorder killed by SIGKILL, a truncated copy) the reader scans forward,
recovers every complete chunk and reports what was lost in :attr:`BagReader.recovery`.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.bag import mcapio, msgdefs
from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.errors import BagError, BagFormatError, TypeNotFoundError
from fuzzy_hdc_ros.bag.qos import QosProfile, parse_profiles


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


@dataclass(frozen=True)
class BagMessage:
    """One message: ``data`` is CDR bytes, ``msg`` the decoded object (None when raw)."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    msg: Any = None


@dataclass
class Recovery:
    """What a forward scan of a bag without summary recovered."""

    complete_chunks: int = 0
    messages: int = 0
    lost_bytes: int = 0
    reason: str = ""
    damaged_chunks: int = 0

    def describe(self) -> str:
        """One line for users."""
        text = (
            f"bag has no summary ({self.reason}); recovered {self.messages} messages in "
            f"{self.complete_chunks} complete chunks, lost the last {self.lost_bytes} bytes"
        )
        if self.damaged_chunks:
            text += f", skipped {self.damaged_chunks} damaged chunks"
        return text


def is_service_event(topic: str, type_name: str) -> bool:
    """rosbag2's test for a service-event channel (``.../_service_event``, ``*/srv/*_Event``)."""
    return (
        topic.endswith("/_service_event")
        and len(topic) > len("/_service_event")
        and "/srv/" in type_name
        and type_name.endswith("_Event")
    )


class BagReader:
    """Open an MCAP bag for reading; BagFormatError when it is not a readable MCAP file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fh = open(self.path, "rb")  # noqa: SIM115 - closed in close()
            self.size = os.fstat(self._fh.fileno()).st_size
        except IsADirectoryError as exc:
            raise BagError(f"{self.path} is a directory; give the .mcap file") from exc
        except OSError as exc:
            raise BagError(f"cannot open {self.path}: {exc.strerror or exc}") from exc
        self._rec = mcapio.FileRecords(self._fh, self.size)
        self.topics: dict[str, TopicInfo] = {}
        self._by_channel: dict[int, TopicInfo] = {}
        self._schemas: dict[int, tuple[str, str, str]] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.metadata: dict[str, Any] | None = None
        self.recovery: Recovery | None = None
        self.chunk_indexes: list[Any] = []
        self._warned_types: set[str] = set()
        try:
            try:
                self.profile, self.library, self._data_start = self._rec.header()
            except BagFormatError as exc:
                raise BagFormatError(f"{self.path}: {exc}") from None
            if not self._read_summary():
                self._scan()
        except BagError:
            self.close()
            raise
        except (OSError, ValueError, EOFError) as exc:
            self.close()
            raise BagFormatError(f"{self.path}: damaged MCAP file ({exc})") from exc

    # ------------------------------------------------------------------ summary
    def _read_summary(self) -> bool:
        from mcap import records as R

        footer = self._rec.footer()
        if footer is None or footer[0] == 0:
            return False
        stats = None
        meta_offsets = []
        try:
            for op, _off, body in self._rec.iter_from(footer[0], self.size - mcapio.FOOTER_SIZE):
                s = mcapio.body_stream(body)
                if op == mcapio.OP_SCHEMA:
                    self._add_schema(R.Schema.read(s))
                elif op == mcapio.OP_CHANNEL:
                    self._add_channel(R.Channel.read(s))
                elif op == mcapio.OP_STATISTICS:
                    stats = R.Statistics.read(s)
                elif op == mcapio.OP_CHUNK_INDEX:
                    self.chunk_indexes.append(R.ChunkIndex.read(s))
                elif op == mcapio.OP_METADATA_INDEX:
                    meta_offsets.append(R.MetadataIndex.read(s))
        except (EOFError, Exception) as exc:  # damaged summary: fall back to a scan
            warnings.warn(f"{self.path}: damaged summary section ({exc}), scanning", stacklevel=3)
            self._reset()
            return False
        if stats is None:
            self._reset()
            return False
        self.message_count = stats.message_count
        if stats.message_count:
            self.start_ns, self.end_ns = stats.message_start_time, stats.message_end_time
        for cid, count in stats.channel_message_counts.items():
            if cid in self._by_channel:
                self._by_channel[cid].message_count = count
        for mi in meta_offsets:
            if mi.name == "rosbag2":
                try:
                    op, body, _ = self._rec.read_at(mi.offset)
                    if op == mcapio.OP_METADATA:
                        self._add_metadata(R.Metadata.read(mcapio.body_stream(body)))
                except (EOFError, Exception):  # metadata is optional
                    pass
        self.chunk_indexes.sort(key=lambda c: (c.message_start_time, c.chunk_start_offset))
        return True

    def _reset(self) -> None:
        self.topics.clear()
        self._by_channel.clear()
        self._schemas.clear()
        self.chunk_indexes.clear()

    def _add_schema(self, schema: Any) -> None:
        self._schemas[schema.id] = (
            schema.name,
            schema.encoding,
            bytes(schema.data).decode("utf-8", "replace"),
        )

    def _add_channel(self, ch: Any) -> None:
        if ch.id in self._by_channel:
            return
        name, enc, text = self._schemas.get(ch.schema_id, ("", "", ""))
        try:
            profiles = parse_profiles(ch.metadata.get("offered_qos_profiles", ""))
        except (ValueError, Exception):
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
        self._by_channel[ch.id] = info
        self.topics.setdefault(ch.topic, info)

    def _add_metadata(self, rec: Any) -> None:
        text = rec.metadata.get("serialized_metadata")
        if text:
            try:
                self.metadata = md.parse(text)
            except (ValueError, Exception):
                self.metadata = None

    # ------------------------------------------------------------------ scanning
    def _scan(self) -> None:
        """Recover topics, counts and times from the data section (no summary)."""
        rec = Recovery()
        for _msg in self._iter_data(recovery=rec, collect=True):
            pass
        self.recovery = rec
        warnings.warn(f"{self.path}: {rec.describe()}", stacklevel=3)

    def _iter_data(
        self, recovery: Recovery | None = None, collect: bool = False
    ) -> Iterator[tuple[int, int, int, bytes]]:
        """``(channel_id, log, publish, data)`` of every message, in file order."""
        from mcap import records as R

        offset = self._data_start
        last_good = offset
        chunks = 0
        try:
            for op, off, body in self._rec.iter_from(offset):
                if op == mcapio.OP_CHUNK:
                    try:
                        inner = mcapio.decompress(mcapio.parse_chunk(body))
                        items = list(mcapio.iter_records(inner))
                    except BagFormatError as exc:
                        if recovery is None:
                            raise BagFormatError(f"{self.path}: {exc} at offset {off}") from exc
                        recovery.damaged_chunks += 1
                        continue
                    chunks += 1
                    for iop, _ioff, ibody in items:
                        yield from self._inner(iop, ibody, collect, R)
                elif op == mcapio.OP_DATA_END or op == mcapio.OP_FOOTER:
                    last_good = self.size
                    break
                elif op == mcapio.OP_METADATA and collect:
                    self._add_metadata(R.Metadata.read(mcapio.body_stream(body)))
                else:
                    yield from self._inner(op, body, collect, R)
                last_good = off + 9 + len(body)
            else:
                last_good = self.size
            if recovery is not None:
                recovery.reason = recovery.reason or "no data end record"
        except EOFError:
            if recovery is not None:
                recovery.reason = "file is truncated"
        if recovery is not None:
            recovery.complete_chunks = chunks
            recovery.lost_bytes = self.size - last_good
            recovery.messages = self.message_count

    def _inner(self, op: int, body: bytes, collect: bool, R: Any) -> Iterator[tuple]:
        if op == mcapio.OP_MESSAGE:
            cid, _seq, log, pub, data = mcapio.parse_message(body)
            if collect:
                self.message_count += 1
                self.start_ns = log if self.start_ns is None else min(self.start_ns, log)
                self.end_ns = log if self.end_ns is None else max(self.end_ns, log)
                if cid in self._by_channel:
                    self._by_channel[cid].message_count += 1
            yield cid, log, pub, data
        elif op == mcapio.OP_SCHEMA and collect:
            self._add_schema(R.Schema.read(mcapio.body_stream(body)))
        elif op == mcapio.OP_CHANNEL and collect:
            self._add_channel(R.Channel.read(mcapio.body_stream(body)))

    # ------------------------------------------------------------------ properties
    @property
    def has_summary(self) -> bool:
        """True when the bag was read from its summary section (no scan)."""
        return self.recovery is None

    @property
    def duration_ns(self) -> int:
        """End minus start of the log times (0 for an empty bag)."""
        if self.start_ns is None or self.end_ns is None:
            return 0
        return self.end_ns - self.start_ns

    @property
    def ros_distro(self) -> str:
        """``ros_distro`` from the rosbag2 metadata, "" when unknown."""
        return str((self.metadata or {}).get("ros_distro", "") or "")

    # ------------------------------------------------------------------ messages
    def messages(
        self,
        topics: Iterable[str] | None = None,
        *,
        raw: bool = False,
        start_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order (chunk by chunk), optionally only some topics.

        ``raw=False`` deserializes with the installed rclpy types; messages of types that are
        not installed are skipped, with one warning per type. ``start_ns``: skip earlier ones.
        """
        wanted = None if topics is None else set(topics)
        if wanted is not None:
            unknown = wanted - set(self.topics)
            if unknown:
                raise BagError(f"topic(s) not in bag: {', '.join(sorted(unknown))}")
        classes: dict[int, Any] = {}
        if not raw:
            from rclpy.serialization import deserialize_message

            for cid, info in self._by_channel.items():
                if wanted is not None and info.name not in wanted:
                    continue
                try:
                    classes[cid] = msgdefs.import_type(info.type)
                except TypeNotFoundError:
                    self._warn_type(info.type)
        for cid, log, pub, data in self._ordered():
            info = self._by_channel.get(cid)
            if info is None or (wanted is not None and info.name not in wanted):
                continue
            if start_ns is not None and log < start_ns:
                continue
            if raw:
                yield BagMessage(info.name, info.type, log, pub, data)
            elif cid in classes:
                try:
                    msg = deserialize_message(data, classes[cid])
                except Exception as exc:
                    raise BagFormatError(
                        f"{self.path}: cannot decode a {info.type} message on {info.name}: {exc}"
                    ) from exc
                yield BagMessage(info.name, info.type, log, pub, data, msg)

    def _warn_type(self, type_name: str) -> None:
        if type_name not in self._warned_types:
            self._warned_types.add(type_name)
            warnings.warn(
                f"message type {type_name} is not installed: its messages are skipped",
                stacklevel=3,
            )

    def _ordered(self) -> Iterator[tuple[int, int, int, bytes]]:
        """Messages sorted by log time within each chunk; chunks by start time."""
        if not self.chunk_indexes:
            yield from self._iter_data(recovery=Recovery() if self.recovery else None)
            return
        from mcap import records as R

        for ci in self.chunk_indexes:
            try:
                op, body, _ = self._rec.read_at(ci.chunk_start_offset)
            except EOFError as exc:
                raise BagFormatError(f"{self.path}: chunk index points past the end") from exc
            if op != mcapio.OP_CHUNK:
                raise BagFormatError(f"{self.path}: chunk index points to a non-chunk record")
            inner = mcapio.decompress(mcapio.parse_chunk(body))
            items = []
            for iop, _o, ibody in mcapio.iter_records(inner):
                if iop == mcapio.OP_MESSAGE:
                    items.append(mcapio.parse_message(ibody))
                elif iop == mcapio.OP_SCHEMA:
                    self._add_schema(R.Schema.read(mcapio.body_stream(ibody)))
            items.sort(key=lambda m: m[2])
            for cid, _seq, log, pub, data in items:
                yield cid, log, pub, data

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Close the file."""
        fh = getattr(self, "_fh", None)
        if fh is not None:
            fh.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
