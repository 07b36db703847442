"""A forward scan of a bag without (usable) summary, on mcap's ``StreamReader``: recovers what
a killed or truncated recording holds, which mcap's and rosbags' readers refuse to open."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Chunk, ChunkIndex, DataEnd, Message

from fuzzy_hdc_ros.bag import mcapio
from fuzzy_hdc_ros.bag.catalog import Catalog
from fuzzy_hdc_ros.bag.errors import BagFormatError
from fuzzy_hdc_ros.bag.integrity import Check
from fuzzy_hdc_ros.bag.summary import LEGAL_WITHOUT_SUMMARY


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
        text = (
            f"bag has no usable summary ({self.reason}); recovered {self.messages} messages "
            f"in {self.complete_chunks} complete chunks, lost the last {self.lost_bytes} bytes"
        )
        if self.damaged_chunks:
            text += f", skipped {self.damaged_chunks} damaged chunks"
        return text


def scan(fh: BinaryIO, size: int, cat: Catalog, reason: str, source: str) -> Recovery:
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
                _book(record, end - mcapio.chunk_record_size(record), cat, rec)
            elif isinstance(record, DataEnd):
                cat.data_end, cat.data_crc = end - mcapio.DATA_END_SIZE, record.data_section_crc
                ended = True
                break
            else:
                cat.loose = cat.loose or isinstance(record, Message)
                cat.add(record)
            last_good = end
    except EndOfFile:
        rec.reason = "file is truncated"
    except (McapError, *mcapio.PARSE_ERRORS) as exc:
        rec.reason = f"damaged record after offset {last_good} ({exc})"
    if ended:
        _data_crc(fh, cat)
    rec.lost_bytes = 0 if ended else size - last_good
    rec.messages = cat.message_count
    cat.integrity.chunks_total = len(cat.chunk_list) + rec.damaged_chunks
    if rec.lost_anything or reason not in LEGAL_WITHOUT_SUMMARY:
        cat.integrity.report(rec.describe())
    else:
        warnings.warn(f"{source}: {rec.describe()}", UserWarning, stacklevel=4)
    return rec


def _data_crc(fh: BinaryIO, cat: Catalog) -> None:
    """Check the data-section CRC the scan's DataEnd record holds (one pass in big reads)."""
    if not cat.data_crc:
        cat.integrity.data_section = Check.ABSENT
        return
    value = mcapio.DataSectionCrc(fh, cat.data_end).finish()
    if value == cat.data_crc:
        cat.integrity.data_section = Check.OK
    else:
        cat.integrity.data_section = Check.MISMATCH
        cat.integrity.report("data-section CRC mismatch; chunks were checked one by one")


def _book(chunk: Chunk, offset: int, cat: Catalog, rec: Recovery) -> None:
    """Check a scanned chunk and book its records."""
    try:
        found, others = mcapio.walk(mcapio.chunk_data(chunk))
    except BagFormatError as exc:
        rec.damaged_chunks += 1
        cat.integrity.chunk_damaged(offset, exc)
        return
    cat.integrity.chunk_ok(offset, bool(chunk.uncompressed_crc))
    rec.complete_chunks += 1
    for r in others:
        cat.add(r)
    for cid, p in found.items():
        cat.count(cid, len(p), int(p.log_times.min()), int(p.log_times.max()))
    cat.chunk_list.append(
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
