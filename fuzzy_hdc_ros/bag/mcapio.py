"""Low-level MCAP framing with strict bounds checks (used by the reader and the plotter).

The ``mcap`` package parses record bodies; this module finds records, checks their lengths
against the file, and decompresses chunks, so that truncated or damaged files give a
:class:`BagFormatError` (or a recovery report) instead of a traceback.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from typing import BinaryIO

from mcap.data_stream import ReadDataStream

from fuzzy_hdc_ros.bag.errors import BagFormatError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 7, 8, 9, 10
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 11, 12, 13, 14, 15
FOOTER_SIZE = 1 + 8 + 20 + len(MAGIC)
_U64 = struct.Struct("<Q")
_MSG = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


def body_stream(body: bytes) -> ReadDataStream:
    """A ``mcap`` ReadDataStream over one record body (for ``mcap.records.X.read``)."""
    return ReadDataStream(BytesIO(body))


@dataclass(frozen=True)
class ChunkData:
    """A parsed chunk record (records still compressed)."""

    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str
    records: bytes


def parse_chunk(body: bytes) -> ChunkData:
    """Parse a chunk body; BagFormatError when its fields overrun the record."""
    try:
        start, end, usize, crc = _CHUNK_HEAD.unpack_from(body, 0)
        (clen,) = struct.unpack_from("<I", body, 28)
        compression = body[32 : 32 + clen].decode()
        (rlen,) = _U64.unpack_from(body, 32 + clen)
    except (struct.error, UnicodeDecodeError) as exc:
        raise BagFormatError("damaged chunk header") from exc
    pos = 40 + clen
    if pos + rlen > len(body):
        raise BagFormatError("chunk records overrun the chunk record")
    return ChunkData(start, end, usize, crc, compression, body[pos : pos + rlen])


def decompress(chunk: ChunkData, check_crc: bool = True) -> bytes:
    """The uncompressed records of a chunk; BagFormatError on bad data or CRC mismatch."""
    try:
        if chunk.compression == "":
            data = chunk.records
        elif chunk.compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(
                chunk.records, max_output_size=chunk.uncompressed_size
            )
        elif chunk.compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(chunk.records)
        else:
            raise BagFormatError(f"unsupported chunk compression {chunk.compression!r}")
    except BagFormatError:
        raise
    except Exception as exc:  # zstd/lz4 raise their own error classes
        raise BagFormatError(f"cannot decompress {chunk.compression} chunk: {exc}") from exc
    if len(data) != chunk.uncompressed_size:
        raise BagFormatError("chunk has the wrong uncompressed size")
    if check_crc and chunk.crc and zlib.crc32(data) != chunk.crc:
        raise BagFormatError("chunk CRC mismatch")
    return data


def iter_records(buf: bytes | memoryview, start: int = 0) -> Iterator[tuple[int, int, bytes]]:
    """``(opcode, offset, body)`` of the records packed in a buffer (a chunk's contents).

    Raises BagFormatError when a record overruns the buffer.
    """
    pos, n = start, len(buf)
    while pos < n:
        if pos + 9 > n:
            raise BagFormatError("truncated record inside a chunk")
        op = buf[pos]
        (length,) = _U64.unpack_from(buf, pos + 1)
        end = pos + 9 + length
        if end > n:
            raise BagFormatError("record overruns its chunk")
        yield op, pos, bytes(buf[pos + 9 : end])
        pos = end


def parse_message(body: bytes) -> tuple[int, int, int, int, bytes]:
    """``(channel_id, sequence, log_time, publish_time, data)`` of a message body."""
    if len(body) < _MSG.size:
        raise BagFormatError("message record too short")
    channel_id, seq, log_time, pub_time = _MSG.unpack_from(body, 0)
    return channel_id, seq, log_time, pub_time, body[_MSG.size :]


class FileRecords:
    """Top-level records of an MCAP file, read with bounds checks against its size."""

    def __init__(self, fh: BinaryIO, size: int) -> None:
        self.fh = fh
        self.size = size

    def read_at(self, offset: int) -> tuple[int, bytes, int]:
        """``(opcode, body, next offset)`` of the record at ``offset``.

        Raises EOFError when the record is cut off by the end of the file.
        """
        if offset + 9 > self.size:
            raise EOFError(offset)
        self.fh.seek(offset)
        head = self.fh.read(9)
        if len(head) < 9:
            raise EOFError(offset)
        op = head[0]
        (length,) = _U64.unpack_from(head, 1)
        end = offset + 9 + length
        if end > self.size:
            raise EOFError(offset)
        body = self.fh.read(length)
        if len(body) != length:
            raise EOFError(offset)
        return op, body, end

    def header(self) -> tuple[str, str, int]:
        """``(profile, library, offset after the header)``; BagFormatError if not MCAP."""
        if self.size == 0:
            raise BagFormatError("empty file (0 bytes), not an MCAP bag")
        self.fh.seek(0)
        if self.fh.read(len(MAGIC)) != MAGIC:
            raise BagFormatError("not an MCAP file (bad magic bytes)")
        try:
            op, body, nxt = self.read_at(len(MAGIC))
        except EOFError as exc:
            raise BagFormatError("MCAP file truncated inside its header") from exc
        if op != OP_HEADER:
            raise BagFormatError("MCAP file does not start with a header record")
        from mcap.records import Header

        try:
            h = Header.read(body_stream(body))
        except Exception as exc:
            raise BagFormatError("damaged MCAP header record") from exc
        return h.profile, h.library, nxt

    def footer(self) -> tuple[int, int] | None:
        """``(summary_start, summary_offset_start)`` or None when the file has no footer."""
        if self.size < len(MAGIC) * 2 + FOOTER_SIZE:
            return None
        self.fh.seek(self.size - FOOTER_SIZE)
        tail = self.fh.read(FOOTER_SIZE)
        if tail[-len(MAGIC) :] != MAGIC or tail[0] != OP_FOOTER:
            return None
        (length,) = _U64.unpack_from(tail, 1)
        if length != 20:
            return None
        summary_start, summary_offset_start = struct.unpack_from("<QQ", tail, 9)
        if summary_start > self.size - FOOTER_SIZE:
            return None
        return summary_start, summary_offset_start

    def iter_from(self, offset: int, stop: int | None = None) -> Iterator[tuple[int, int, bytes]]:
        """``(opcode, offset, body)`` from ``offset`` up to ``stop``; EOFError at a cut record."""
        end = self.size if stop is None else stop
        while offset < end:
            op, body, nxt = self.read_at(offset)
            yield op, offset, body
            offset = nxt
