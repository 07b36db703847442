"""A bag's summary section through mcap's ``SeekingReader.get_summary``, after checking the
summary CRC (which mcap does not check), into a :class:`~.catalog.Catalog`."""

from __future__ import annotations

import struct
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Metadata

from fuzzy_hdc_ros.bag import mcapio
from fuzzy_hdc_ros.bag.catalog import Catalog
from fuzzy_hdc_ros.bag.errors import BagFormatError
from fuzzy_hdc_ros.bag.integrity import Check

#: why a complete, undamaged file may have no usable summary (writers may leave these out)
LEGAL_WITHOUT_SUMMARY = ("no summary section", "summary without statistics")


def read_summary(fh: BinaryIO, size: int, cat: Catalog) -> str:
    """Fill ``cat`` from the summary section; returns why the data section has to be scanned
    instead ("" when it need not be). A damaged summary is reported and left unused."""
    integrity = cat.integrity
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
        cat.add(record)
    cat.chunk_list = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    integrity.chunks_total = len(cat.chunk_list)
    cat.message_count = stats.message_count
    if stats.message_count:
        cat.start_ns, cat.end_ns = stats.message_start_time, stats.message_end_time
    cat.stat_counts = dict(stats.channel_message_counts)
    for cid, count in cat.stat_counts.items():
        if cid in cat.channels:
            cat.channels[cid].message_count = count
    cat.loose = stats.message_count > 0 and not cat.chunk_list
    _data_end(fh, footer.summary_start, cat)
    for index in summary.metadata_indexes:
        if index.name == "rosbag2":
            try:
                op, raw = mcapio.read_at(fh, index.offset, size)
                if op != Opcode.METADATA:
                    raise BagFormatError("not a metadata record")
                cat.add(mcapio.parse(Metadata, raw[9:]))
            except BagFormatError as exc:
                integrity.report(f"the rosbag2 metadata record is damaged ({exc}); ignored")
    return ""


def _data_end(fh: BinaryIO, summary_start: int, cat: Catalog) -> None:
    """The DataEnd record just before the summary: where the data section ends and the CRC
    it should have."""
    at = summary_start - mcapio.DATA_END_SIZE
    if at < len(mcapio.MAGIC):
        return
    fh.seek(at)
    op, length, crc = struct.unpack("<BQI", fh.read(mcapio.DATA_END_SIZE))
    if op != Opcode.DATA_END or length != 4:
        cat.integrity.report(
            "no data end record before the summary; the data-section CRC is not checked"
        )
        return
    cat.data_end, cat.data_crc = at, crc
    if crc == 0:
        cat.integrity.data_section = Check.ABSENT
