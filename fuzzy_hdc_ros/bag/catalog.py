"""What a bag holds, with its rosbag2 meaning (types, QoS, type hashes, counts, the ``rosbag2``
metadata, the writer's progress records), which mcap's ``Summary`` does not carry: from the
summary section, read by mcap's ``SeekingReader.get_summary`` after checking the summary CRC
(which mcap does not check), or, without a usable summary, from a forward scan on mcap's
``StreamReader`` that recovers every complete chunk of a killed or truncated recording (which
mcap's and rosbags' readers refuse to open)."""

from __future__ import annotations

import struct
import warnings
from dataclasses import dataclass, field
from typing import Any, BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Message, Metadata, Schema

from fuzzy_hdc_ros.bag import mcapio
from fuzzy_hdc_ros.bag import metadata as md
from fuzzy_hdc_ros.bag.errors import BagFormatError
from fuzzy_hdc_ros.bag.integrity import Check, Integrity
from fuzzy_hdc_ros.bag.qos import QosProfile, parse_profiles

#: the name of the writer's progress records (:meth:`~.writer.BagWriter.write_progress`)
PROGRESS = "fuzzy_hdc.progress"
#: why a complete, undamaged file may have no usable summary (writers may leave these out)
LEGAL_WITHOUT_SUMMARY = ("no summary section", "summary without statistics")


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


@dataclass
class Recovery:
    """What a forward scan of a bag without (usable) summary recovered."""

    complete_chunks: int = 0
    messages: int = 0
    lost_bytes: int = 0
    reason: str = ""
    damaged_chunks: int = 0

    @property
    def lost_anything(self) -> bool:
        return bool(self.lost_bytes or self.damaged_chunks)

    def describe(self) -> str:
        """One line for users."""
        tail = (
            f"lost the last {self.lost_bytes} bytes"
            if self.lost_bytes
            else "no partial record after them (what the writer had not written yet is not "
            "in the file: reindex says what its progress records know of it)"
        )
        text = (
            f"bag has no usable summary ({self.reason}); recovered {self.messages} messages "
            f"in {self.complete_chunks} complete chunks, {tail}"
        )
        if self.damaged_chunks:
            text += f", skipped {self.damaged_chunks} damaged chunks"
        return text


class Catalog:
    """The contents of one bag (the base of :class:`~.reader.BagReader`).

    ``topics``: name -> its first channel; ``channels``: id -> topic; ``message_count``,
    ``start_ns``, ``end_ns`` (log times, None for an empty bag); ``metadata``: the parsed
    rosbag2 ``serialized_metadata`` (None when absent); ``chunk_indexes``: mcap's
    ``ChunkIndex`` records in file order (a scan's have no message index offsets).
    ``stat_counts``: the summary's messages per channel (None without summary); ``data_end``
    and ``data_crc``: where the data section ends and the CRC its DataEnd record holds (None /
    0 when unknown); ``has_loose_messages``: messages sit outside chunks (unchunked files).
    """

    def __init__(self, integrity: Integrity) -> None:
        self.integrity = integrity
        self.topics: dict[str, TopicInfo] = {}
        self.channels: dict[int, TopicInfo] = {}
        self._schemas: dict[int, tuple[str, str, str]] = {}
        self.chunk_indexes: list[ChunkIndex] = []
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.metadata: dict[str, Any] | None = None
        self.stat_counts: dict[int, int] | None = None
        self.data_end: int | None = None
        self.data_crc = 0
        self.has_loose_messages = False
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

    def read_summary(self, fh: BinaryIO, size: int) -> str:
        """Fill this from the summary section; returns why the data section has to be scanned
        instead ("" when it need not be). A damaged summary is reported and left unused."""
        integrity = self.integrity
        try:
            footer = mcapio.footer(fh, size)
        except BagFormatError:
            footer = None
        if footer is None:
            return "file is truncated"
        if footer.summary_start == 0:
            return "no summary section"
        if (
            not len(mcapio.MAGIC)
            < footer.summary_start
            <= size - len(mcapio.MAGIC) - mcapio.FOOTER_SIZE
        ):
            integrity.report("the footer points outside the file; scanning the data section")
            return "damaged footer"
        fh.seek(footer.summary_start)
        if footer.summary_crc == 0:
            integrity.summary = Check.ABSENT
        elif mcapio.summary_crc(fh.read(size - footer.summary_start)) != footer.summary_crc:
            integrity.summary = Check.MISMATCH
            integrity.report("summary CRC mismatch (damaged summary); scanning the data section")
            return "summary CRC mismatch"
        else:
            integrity.summary = Check.OK
        try:
            fh.seek(0)
            summary = SeekingReader(fh, record_size_limit=size).get_summary()
            for c in summary.chunk_indexes:
                end = c.chunk_start_offset + c.chunk_length
                if c.chunk_start_offset < len(mcapio.MAGIC) or end > footer.summary_start:
                    raise BagFormatError("a chunk index points outside the data section")
        except (BagFormatError, *mcapio.PARSE_ERRORS) as exc:
            integrity.report(f"damaged summary section ({exc}); scanning the data section")
            return "damaged summary"
        stats = summary.statistics
        if stats is None:
            return "summary without statistics"
        for record in (*summary.schemas.values(), *summary.channels.values()):
            self.add(record)
        self.chunk_indexes = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        integrity.chunks_total = len(self.chunk_indexes)
        self.message_count = stats.message_count
        if stats.message_count:
            self.start_ns, self.end_ns = stats.message_start_time, stats.message_end_time
        self.stat_counts = dict(stats.channel_message_counts)
        for cid, count in self.stat_counts.items():
            if cid in self.channels:
                self.channels[cid].message_count = count
        self.has_loose_messages = stats.message_count > 0 and not self.chunk_indexes
        self._data_end(fh, footer.summary_start)
        for index in summary.metadata_indexes:
            if index.name == "rosbag2":
                try:
                    op, raw = mcapio.read_at(fh, index.offset, size)
                    if op != Opcode.METADATA:
                        raise BagFormatError("not a metadata record")
                    self.add(mcapio.parse(Metadata, raw[9:]))
                except BagFormatError as exc:
                    integrity.report(f"the rosbag2 metadata record is damaged ({exc}); ignored")
        return ""

    def _data_end(self, fh: BinaryIO, summary_start: int) -> None:
        """The DataEnd record just before the summary: where the data section ends and the CRC
        it should have."""
        at = summary_start - mcapio.DATA_END_SIZE
        if at < len(mcapio.MAGIC):
            return
        fh.seek(at)
        op, length, crc = struct.unpack("<BQI", fh.read(mcapio.DATA_END_SIZE))
        if op != Opcode.DATA_END or length != 4:
            self.integrity.report(
                "no data end record before the summary; the data-section CRC is not checked"
            )
            return
        self.data_end, self.data_crc = at, crc
        if crc == 0:
            self.integrity.data_section = Check.ABSENT

    def scan(self, fh: BinaryIO, size: int, reason: str, source: str) -> Recovery:
        """Recover topics, counts, times and chunk places from the data section (every chunk
        decompressed and CRC-checked, the data-section CRC checked when the scan reaches it)."""
        rec = Recovery(reason=reason)
        strict, records = mcapio.stream_records(fh, 0, size, emit_chunks=True)
        last_good = 0
        ended = False
        try:
            for record in records:
                end = strict.position
                if isinstance(record, Chunk):
                    self._book(record, end - mcapio.chunk_record_size(record), rec)
                elif isinstance(record, DataEnd):
                    self.data_end, self.data_crc = (
                        end - mcapio.DATA_END_SIZE,
                        record.data_section_crc,
                    )
                    ended = True
                    break
                else:
                    self.has_loose_messages = self.has_loose_messages or isinstance(record, Message)
                    self.add(record)
                last_good = end
        except EndOfFile:
            rec.reason = "file is truncated"
        except (McapError, *mcapio.PARSE_ERRORS) as exc:
            rec.reason = f"damaged record after offset {last_good} ({exc})"
        if ended:
            self._data_crc(fh)
        rec.lost_bytes = 0 if ended else size - last_good
        rec.messages = self.message_count
        self.integrity.chunks_total = len(self.chunk_indexes) + rec.damaged_chunks
        if rec.lost_anything or reason not in LEGAL_WITHOUT_SUMMARY:
            self.integrity.report(rec.describe())
        else:
            warnings.warn(f"{source}: {rec.describe()}", UserWarning, stacklevel=4)
        return rec

    def _data_crc(self, fh: BinaryIO) -> None:
        """Check the data-section CRC the scan's DataEnd record holds (one pass in big reads)."""
        if not self.data_crc:
            self.integrity.data_section = Check.ABSENT
            return
        value = mcapio.DataSectionCrc(fh, self.data_end).finish()
        if value == self.data_crc:
            self.integrity.data_section = Check.OK
        else:
            self.integrity.data_section = Check.MISMATCH
            self.integrity.report("data-section CRC mismatch; chunks were checked one by one")

    def _book(self, chunk: Chunk, offset: int, rec: Recovery) -> None:
        """Check a scanned chunk and book its records."""
        try:
            found, others = mcapio.walk(mcapio.chunk_data(chunk))
        except BagFormatError as exc:
            rec.damaged_chunks += 1
            span = (chunk.message_start_time, chunk.message_end_time)  # the chunk's own header
            self.integrity.chunk_damaged(offset, exc, span)
            return
        self.integrity.chunk_ok(offset, bool(chunk.uncompressed_crc))
        rec.complete_chunks += 1
        for r in others:
            self.add(r)
        for cid, p in found.items():
            self.count(cid, len(p), int(p.log_times.min()), int(p.log_times.max()))
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=offset,
                chunk_length=mcapio.chunk_record_size(chunk),
                message_index_offsets={},
                message_index_length=0,
                compression=chunk.compression,
                compressed_size=len(chunk.data),
                uncompressed_size=chunk.uncompressed_size,
            )
        )
