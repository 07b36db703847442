"""Checked reads of MCAP pieces on mcap's record classes and ``StreamReader``; does what mcap's
readers do not: reads bounded by the file size, mcap's exceptions as BagFormatError, a bound
on a chunk's declared size, the summary and data-section CRCs, and a chunk's records walked
into arrays (where each message's data is) for batch decoding.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from typing import Any, BinaryIO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, McapRecord, Schema
from mcap.stream_reader import StreamReader, get_chunk_data_stream

from fuzzy_hdc_ros.bag.errors import BagFormatError

MAGIC = b"\x89MCAP0\r\n"
#: footer record (opcode, length, summary start, summary offset start, summary CRC)
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4
DATA_END_SIZE = 1 + 8 + 4
#: a Message record's fixed part: opcode, length, channel, sequence, log and publish time
MESSAGE_HEAD = 1 + 8 + 2 + 4 + 8 + 8
_RECORD, _MESSAGE = struct.Struct("<BQ"), struct.Struct("<HIqq")
#: what a chunk may declare as uncompressed size, at most (a bound on memory)
MAX_CHUNK = 1 << 31
#: errors that mcap's parsers raise on damaged input
PARSE_ERRORS = (McapError, EOFError, struct.error, ValueError, UnicodeDecodeError, KeyError)


class StrictFile:
    """A file for ``StreamReader`` whose short reads raise ``EndOfFile`` (mcap only raises on
    an empty read, so a record cut by the end of the file would be parsed from what is left)."""

    def __init__(self, fh: BinaryIO, offset: int = 0) -> None:
        self._fh = fh
        fh.seek(offset)
        self.position = offset

    def read(self, n: int = -1) -> bytes:
        data = self._fh.read(n)
        self.position += len(data)
        if n is not None and n >= 0 and len(data) < n:
            raise EndOfFile()
        return data


def stream_records(
    fh: BinaryIO, offset: int, limit: int, **kwargs: Any
) -> tuple[StrictFile, Iterator[McapRecord]]:
    """``(file, records)``: mcap's ``StreamReader`` from ``offset`` (``file.position`` is the
    offset after the last record read); records longer than ``limit`` raise McapError."""
    strict = StrictFile(fh, offset)
    reader = StreamReader(strict, skip_magic=offset != 0, record_size_limit=limit, **kwargs)  # type: ignore[arg-type]
    return strict, reader.records


def read_at(fh: BinaryIO, offset: int, size: int) -> tuple[int, bytes]:
    """``(opcode, whole record bytes)`` of the record at ``offset``; BagFormatError when it
    does not fit in a file of ``size`` bytes."""
    if offset < len(MAGIC) or offset + 9 > size:
        raise BagFormatError(f"record offset {offset} is outside the file")
    fh.seek(offset)
    head = fh.read(9)
    (length,) = struct.unpack_from("<Q", head, 1)
    if offset + 9 + length > size:
        raise BagFormatError(f"record at offset {offset} overruns the file")
    return head[0], head + fh.read(length)


def parse(record: type, body: bytes | memoryview) -> Any:
    """A record parsed by mcap from its body (the bytes after opcode and length)."""
    try:
        return record.read(ReadDataStream(BytesIO(body)))
    except PARSE_ERRORS as exc:
        raise BagFormatError(f"damaged {record.__name__} record") from exc


def chunk_record_size(chunk: Chunk) -> int:
    """Bytes of a chunk record as mcap writes it (opcode and length included)."""
    return 9 + 8 + 8 + 8 + 4 + 4 + len(chunk.compression.encode()) + 8 + len(chunk.data)


def chunk_data(chunk: Chunk) -> bytes:
    """The records of a chunk, decompressed and checked against its CRC (when it has one)."""
    import zstandard
    from mcap.stream_reader import CRCValidationError

    if chunk.uncompressed_size > MAX_CHUNK:
        raise BagFormatError(f"chunk declares {chunk.uncompressed_size} bytes uncompressed")
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        data = stream.read(length)
    except CRCValidationError:
        raise BagFormatError("chunk CRC mismatch") from None
    except (*PARSE_ERRORS, RuntimeError, MemoryError, zstandard.ZstdError) as exc:
        text = f"cannot decompress the chunk ({type(exc).__name__}: {exc})"
        raise BagFormatError(text.splitlines()[0][:200]) from exc
    if len(data) != chunk.uncompressed_size:
        raise BagFormatError("chunk has the wrong uncompressed size")
    return data


@dataclass(frozen=True)
class MessagePositions:
    """One channel's messages in a chunk's records, in chunk order (int64 arrays)."""

    log_times: np.ndarray
    publish_times: np.ndarray
    data_starts: np.ndarray
    data_lengths: np.ndarray
    record_starts: np.ndarray

    def __len__(self) -> int:
        return len(self.log_times)


def walk(data: bytes) -> tuple[dict[int, MessagePositions], list[Schema | Channel]]:
    """The records of a chunk: each channel's messages (where their data are) and the Schema
    and Channel records; BagFormatError when a record does not fit in the chunk."""
    rows: list[tuple[int, ...]] = []
    others = []
    pos, end = 0, len(data)
    kinds = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel}
    try:
        while pos < end:
            op, length = _RECORD.unpack_from(data, pos)
            if op == Opcode.MESSAGE:
                channel, _seq, log, pub = _MESSAGE.unpack_from(data, pos + 9)
                rows.append((channel, log, pub, pos + MESSAGE_HEAD, length - 22, pos))
            elif op in kinds:
                others.append(parse(kinds[op], memoryview(data)[pos + 9 : pos + 9 + length]))
            pos += 9 + length
    except struct.error:  # a record head cut by the end of the chunk
        pos = end + 1
    if pos != end or any(r[4] < 0 for r in rows):
        raise BagFormatError("damaged record inside a chunk")
    table = np.array(rows, np.int64).reshape(-1, 6)
    out = {}
    for cid in np.unique(table[:, 0]).tolist():
        sel = table[table[:, 0] == cid]
        out[cid] = MessagePositions(*(np.ascontiguousarray(sel[:, i]) for i in range(1, 6)))
    return out, others


def message_index_entries(
    region: bytes, region_offset: int, offsets: dict[int, int]
) -> dict[int, np.ndarray] | None:
    """``channel -> (n, 2) int64 (log time, record offset)`` from the MessageIndex records in
    ``region`` (file bytes from ``region_offset``); None when one is missing or malformed."""
    out = {}
    for channel, offset in offsets.items():
        at = offset - region_offset
        if at < 0 or at + 15 > len(region) or region[at] != Opcode.MESSAGE_INDEX:
            return None
        length, cid, n = struct.unpack_from("<QHI", region, at + 1)
        if cid != channel or n % 16 or 6 + n > length or at + 15 + n > len(region):
            return None
        out[channel] = np.frombuffer(region, "<i8", n // 8, at + 15).reshape(-1, 2)
    return out


def footer(fh: BinaryIO, size: int) -> Footer | None:
    """The footer record, None when the file does not end with one and the magic."""
    if size < 2 * len(MAGIC) + FOOTER_SIZE:
        return None
    fh.seek(size - len(MAGIC) - FOOTER_SIZE)
    tail = fh.read(len(MAGIC) + FOOTER_SIZE)
    if tail[-len(MAGIC) :] != MAGIC or tail[0] != Opcode.FOOTER:
        return None
    if struct.unpack_from("<Q", tail, 1)[0] != FOOTER_SIZE - 9:
        return None
    return parse(Footer, tail[9:FOOTER_SIZE])


def summary_crc(tail: bytes) -> int:
    """The CRC the footer of ``tail`` (the file from the summary start) should hold: over
    the summary and the footer up to its CRC field."""
    return zlib.crc32(memoryview(tail)[: len(tail) - len(MAGIC) - 4])


class DataSectionCrc:
    """The data-section CRC over positional reads that go forward through the file: gaps
    between reads are read too; a read behind the last one makes the CRC uncheckable."""

    def __init__(self, fh: BinaryIO, end: int | None) -> None:
        self._fh = fh
        self.end = end
        self.pos = 0
        self.crc = 0
        self.in_order = end is not None

    def read(self, offset: int, length: int) -> bytes:
        """``length`` bytes at ``offset`` (the caller checked the bounds)."""
        if self.in_order and offset >= self.pos and offset + length <= self.end:
            self._skip_to(offset)
            data = self._fh.read(length)
            self.crc = zlib.crc32(data, self.crc)
            self.pos = offset + len(data)
            return data
        self.in_order = False
        self._fh.seek(offset)
        return self._fh.read(length)

    def _skip_to(self, offset: int) -> None:
        self._fh.seek(self.pos)
        while self.pos < offset:
            block = self._fh.read(min(offset - self.pos, 1 << 20))
            if not block:
                raise BagFormatError(f"file ends at offset {self.pos}, inside its data section")
            self.crc = zlib.crc32(block, self.crc)
            self.pos += len(block)

    def finish(self) -> int | None:
        """The CRC of the whole data section, None when the reads made it uncheckable."""
        if not self.in_order or self.end is None:
            return None
        self._skip_to(self.end)
        return self.crc
