"""``BagReader``: MCAP bags (ours, rosbag2's, the Go writer's) read with CRC checks and a report
of what was checked, which no library does (mcap's reader stops at the first bad chunk and
checks no summary CRC; rosbags' checks none); the records are parsed by mcap.

What the bag holds comes from its summary or, without a usable one, from a scan
(:mod:`.catalog`, :attr:`BagReader.recovery`). Every chunk is CRC-checked before its messages
are used, a pass over the whole data section in file order also checks the data-section CRC
and the summary's counts, :meth:`BagReader.verify` the message indexes too; the findings are
in :attr:`BagReader.integrity`, each problem warned about once (``BagDamageWarning``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Chunk, DataEnd, Header, Message

from fuzzy_hdc_ros.bag import layout, mcapio
from fuzzy_hdc_ros.bag.catalog import Catalog, Recovery, TopicInfo
from fuzzy_hdc_ros.bag.chunks import ChunkView, Row
from fuzzy_hdc_ros.bag.errors import BagError, BagFormatError, TypeNotFoundError
from fuzzy_hdc_ros.bag.integrity import Check, Integrity


@dataclass(frozen=True)
class BagMessage:
    """One message: ``data`` is CDR bytes, ``msg`` the decoded object (None when raw)."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    msg: Any = None


class BagReader(Catalog):
    """Open an MCAP bag: a ``.mcap`` file or rosbag2's bag directory (read through its
    ``metadata.yaml``, :mod:`.layout`); BagFormatError when it is not a readable MCAP bag.

    ``path`` is the MCAP file; ``directory`` the bag directory (None for a file) and
    ``directory_metadata`` its parsed ``metadata.yaml`` (None when there is none). What the
    bag holds is in the attributes of :class:`~.catalog.Catalog` (``topics``, ``channels``,
    ``message_count``, ``start_ns``, ``end_ns``, ``metadata``).
    """

    def __init__(self, path: str | Path) -> None:
        src = layout.source(path)
        self.path, self.directory, self.directory_metadata = src.mcap, src.directory, src.metadata
        try:
            self._fh = open(self.path, "rb")  # noqa: SIM115 - closed in close()
            self.size = os.fstat(self._fh.fileno()).st_size
        except IsADirectoryError as exc:
            raise BagError(f"{self.path} is a directory, not an MCAP file") from exc
        except OSError as exc:
            raise BagError(f"cannot open {self.path}: {exc.strerror or exc}") from exc
        super().__init__(Integrity(source=str(self.path)))
        self.recovery: Recovery | None = None
        self._warned_types: set[str] = set()
        try:
            self.profile, self.library = self._header()
            why = self.read_summary(self._fh, self.size)
            if why:
                self.recovery = self.scan(self._fh, self.size, why, str(self.path))
        except BagError:
            self.close()
            raise
        except (OSError, *mcapio.PARSE_ERRORS) as exc:
            self.close()
            raise BagFormatError(f"{self.path}: damaged MCAP file ({exc})") from exc

    def _header(self) -> tuple[str, str]:
        what = f"{self.path}: MCAP file"
        if self.size == 0:
            raise BagFormatError(f"{self.path}: empty file (0 bytes), not an MCAP bag")
        self._fh.seek(0)
        if self._fh.read(len(mcapio.MAGIC)) != mcapio.MAGIC:
            raise BagFormatError(f"{self.path}: not an MCAP file (bad magic bytes)")
        try:
            op, raw = mcapio.read_at(self._fh, len(mcapio.MAGIC), self.size)
        except BagFormatError:
            raise BagFormatError(f"{what} truncated inside its header") from None
        if op != Opcode.HEADER:
            raise BagFormatError(f"{what} does not start with a header record")
        try:
            header = mcapio.parse(Header, raw[9:])
        except BagFormatError:
            raise BagFormatError(f"{what} has a damaged header record") from None
        return header.profile, header.library

    # ------------------------------------------------------------------ properties
    @property
    def has_summary(self) -> bool:
        """True when the bag was read from its summary section (no scan)."""
        return self.recovery is None

    @property
    def bag_size(self) -> int:
        """Bytes of the bag: the file, or every file of the bag directory (as rosbag2)."""
        return self.size if self.directory is None else layout.directory_size(self.directory)

    @property
    def duration_ns(self) -> int:
        """End minus start of the log times (0 for an empty bag)."""
        return 0 if self.start_ns is None or self.end_ns is None else self.end_ns - self.start_ns

    @property
    def ros_distro(self) -> str:
        """``ros_distro`` from the rosbag2 metadata, "" when unknown."""
        return str((self.metadata or {}).get("ros_distro", "") or "")

    # ------------------------------------------------------------------ chunks
    def chunks(
        self,
        *,
        order: Literal["file", "time"] = "file",
        channels: Iterable[int] | None = None,
        start_ns: int | None = None,
    ) -> Iterator[ChunkView]:
        """The chunks, decompressed, CRC-checked and walked, in file order or by start time.

        ``channels``: skip chunks whose message indexes list none of them. A damaged chunk is
        reported and skipped. Run to the end in file order, the iteration also checks the
        data-section CRC and, for the channels asked for, the summary's message counts.
        """
        wanted = None if channels is None else set(channels)
        infos = list(self.chunk_indexes)
        if order == "time":
            infos.sort(key=lambda c: (c.message_start_time, c.chunk_start_offset))
        checkable = self.data_end is not None and self.data_crc != 0 and start_ns is None
        crc = mcapio.DataSectionCrc(self._fh, self.data_end if checkable else None)
        limit = self.size if self.data_end is None else self.data_end
        counted: dict[int, int] = {}
        complete = start_ns is None
        for ci in infos:
            if start_ns is not None and ci.message_end_time < start_ns:
                continue
            offsets = ci.message_index_offsets
            end = ci.chunk_start_offset + ci.chunk_length
            try:
                if end > limit:
                    raise BagFormatError("the chunk overruns the data section")
                raw = crc.read(ci.chunk_start_offset, ci.chunk_length)
                region = b""
                if ci.message_index_length and end + ci.message_index_length <= limit:
                    region = crc.read(end, ci.message_index_length)
                if wanted is not None and offsets and wanted.isdisjoint(offsets):
                    continue
                if raw[0] != Opcode.CHUNK:
                    raise BagFormatError("no chunk record there")
                chunk = mcapio.parse(Chunk, memoryview(raw)[9:])
                if mcapio.chunk_record_size(chunk) != ci.chunk_length:
                    raise BagFormatError("the chunk record does not have its indexed length")
                view = ChunkView(ci, mcapio.chunk_data(chunk), region, self.integrity.report)
                for c, p in view.positions.items():  # walks the records: damaged ones raise
                    counted[c] = counted.get(c, 0) + len(p)
            except BagFormatError as exc:
                complete = False
                span = (ci.message_start_time, ci.message_end_time)
                self.integrity.chunk_damaged(ci.chunk_start_offset, exc, span)
                continue
            self.integrity.chunk_ok(ci.chunk_start_offset, bool(chunk.uncompressed_crc))
            yield view
        if order == "file" or crc.in_order:
            self._check_data_crc(crc)
        if complete and self.stat_counts is not None and not self.has_loose_messages:
            self._check_counts(counted, wanted)

    def _check_data_crc(self, crc: mcapio.DataSectionCrc) -> None:
        if self.integrity.data_section is not Check.NOT_READ:
            return
        try:
            value = crc.finish()
        except BagFormatError as exc:
            self.integrity.report(str(exc))
            return
        if value is None:
            return
        if value == self.data_crc:
            self.integrity.data_section = Check.OK
            return
        self.integrity.data_section = Check.MISMATCH
        where = "" if self.integrity.chunks_damaged else ": bytes outside the chunks are damaged"
        self.integrity.report(f"data-section CRC mismatch{where}")

    def _check_counts(self, counted: dict[int, int], wanted: set[int] | None) -> None:
        expected = self.stat_counts or {}
        for cid in sorted(set(expected) | set(counted)):
            want, got = expected.get(cid, 0), counted.get(cid, 0)
            if (wanted is None or cid in wanted) and want != got:
                info = self.channels.get(cid)
                name = info.name if info else f"channel {cid}"
                self.integrity.report(
                    f"the summary counts {want} messages on {name}, the chunks hold {got}"
                )

    def verify(self) -> Integrity:
        """Read every chunk and check its CRC, its message indexes, the data-section CRC and
        the summary's counts; returns :attr:`integrity`."""
        if self.has_loose_messages:
            for _ in self._loose_messages(None):
                pass
        for chunk in self.chunks():
            chunk.check_indexes()
        return self.integrity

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
        Damaged chunks are skipped with a warning (:attr:`integrity` lists them).
        """
        wanted = None if topics is None else set(topics)
        if wanted is not None and wanted - set(self.topics):
            raise BagError(f"topic(s) not in bag: {', '.join(sorted(wanted - set(self.topics)))}")
        cids = {c for c, info in self.channels.items() if wanted is None or info.name in wanted}
        decoders: dict[int, Any] = {}
        if not raw:
            from fuzzy_hdc_ros.bag.rclpy_serialization import deserializer

            for cid in cids:
                try:
                    decoders[cid] = deserializer(self.channels[cid].type)
                except TypeNotFoundError:
                    self._warn_type(self.channels[cid].type)
        if self.has_loose_messages:
            rows: Iterable[Row] = self._loose_messages(cids)
        else:
            rows = (
                row
                for chunk in self.chunks(order="time", channels=cids, start_ns=start_ns)
                for row in chunk.messages(cids)
            )
        for cid, log, pub, data in rows:
            info = self.channels.get(cid)
            if info is None or cid not in cids or (start_ns is not None and log < start_ns):
                continue
            if raw:
                yield BagMessage(info.name, info.type, log, pub, data)
            elif cid in decoders:
                yield BagMessage(
                    info.name, info.type, log, pub, data, self.decoded(decoders[cid], info, data)
                )

    def decoded(self, decode: Callable[[bytes], Any], info: TopicInfo, data: bytes) -> Any:
        """``decode(data)``: a message of ``info``'s topic; BagFormatError, one line naming the
        bag, the type and the topic, when the bytes are not such a message."""
        try:
            return decode(data)
        except Exception as exc:  # rclpy raises several kinds on bad CDR
            why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise BagFormatError(
                f"{self.path}: cannot decode a {info.type} message on {info.name}: {why}"
            ) from None

    def _loose_messages(self, cids: set[int] | None) -> Iterator[Row]:
        """Every message in file order, with mcap's StreamReader (chunk and data CRCs checked)."""
        _strict, records = mcapio.stream_records(self._fh, 0, self.size, validate_crcs=True)
        try:
            for r in records:
                if isinstance(r, Message) and (cids is None or r.channel_id in cids):
                    yield r.channel_id, r.log_time, r.publish_time, r.data
                elif isinstance(r, DataEnd):
                    crc = r.data_section_crc
                    self.integrity.data_section = Check.OK if crc else Check.ABSENT
                    return
        except (McapError, *mcapio.PARSE_ERRORS) as exc:
            self.integrity.report(f"stopped reading at a damaged or missing record ({exc})")

    def _warn_type(self, type_name: str) -> None:
        if type_name not in self._warned_types:
            self._warned_types.add(type_name)
            warnings.warn(
                f"message type {type_name} is not installed: its messages are skipped",
                stacklevel=3,
            )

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
