"""``ChunkView``: one chunk of a bag, decompressed and CRC-checked by mcap, its records walked
once into arrays (:func:`.mcapio.walk`) and its message indexes checked against them, which
mcap's reader does not do."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import cached_property

import numpy as np
from mcap.records import Channel, ChunkIndex, Schema

from fuzzy_hdc_ros.bag import mcapio

#: one message of a chunk: channel id, log time, publish time, data
Row = tuple[int, int, int, bytes]


class ChunkView:
    """One chunk of a bag: ``data`` are its records, decompressed and checked against its CRC.

    :attr:`positions` (per channel, in chunk order) and :attr:`definitions` (the Schema and
    Channel records) come from one walk over the records, which raises BagFormatError when a
    record does not fit. ``counted`` (messages per channel) is set by that walk; the reader
    checks it against the summary.
    """

    def __init__(
        self,
        index: ChunkIndex,
        data: bytes,
        index_region: bytes,
        report: Callable[[str], None],
    ) -> None:
        self.index = index
        self.data = data
        self._region = index_region
        self._report = report
        self.counted: dict[int, int] | None = None

    @property
    def offset(self) -> int:
        """File offset of the chunk record."""
        return self.index.chunk_start_offset

    @cached_property
    def _walked(self) -> tuple[dict[int, mcapio.MessagePositions], list[Schema | Channel]]:
        walked = mcapio.walk(self.data)
        self.counted = {c: len(p) for c, p in walked[0].items()}
        return walked

    @property
    def positions(self) -> dict[int, mcapio.MessagePositions]:
        """Channel id -> where its messages sit in :attr:`data` (BagFormatError: damaged)."""
        return self._walked[0]

    @property
    def definitions(self) -> list[Schema | Channel]:
        """The Schema and Channel records in the chunk."""
        return self._walked[1]

    def messages(self, channels: Iterable[int]) -> list[Row]:
        """The messages of ``channels``, by log time (ties in chunk order)."""
        found = [(c, p) for c, p in self.positions.items() if c in set(channels)]
        if not found:
            return []
        cid = np.concatenate([np.full(len(p), c, np.int64) for c, p in found])
        log = np.concatenate([p.log_times for _, p in found])
        pub = np.concatenate([p.publish_times for _, p in found])
        start = np.concatenate([p.data_starts for _, p in found])
        end = start + np.concatenate([p.data_lengths for _, p in found])
        order = np.lexsort((start, log))
        columns = (a[order].tolist() for a in (cid, log, pub, start, end))
        data = self.data
        return [(c, t, p, data[a:b]) for c, t, p, a, b in zip(*columns, strict=True)]

    def check_indexes(self) -> bool:
        """True when the chunk's message indexes list exactly its messages (channel, log time,
        record offset); a mismatch is reported. True for a chunk without indexes."""
        offsets = self.index.message_index_offsets
        if not offsets or not self.index.message_index_length:
            return True
        start = self.index.chunk_start_offset + self.index.chunk_length
        entries = mcapio.message_index_entries(self._region, start, offsets)
        with_messages = {c for c, p in self.positions.items() if len(p)}
        ok = entries is not None and set(entries) >= with_messages
        for cid, rows in (entries or {}).items():
            p = self.positions.get(cid)
            if p is None:
                ok = ok and not len(rows)
                continue
            mine = np.column_stack((p.log_times, p.record_starts))
            ok = ok and np.array_equal(rows[np.argsort(rows[:, 1], kind="stable")], mine)
        if not ok:
            self._report(
                f"chunk at offset {self.offset}: its message index does not match its records "
                "(damaged)"
            )
        return ok
