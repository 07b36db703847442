"""``ChunkView``: one chunk of a bag, decompressed and CRC-checked by mcap, its records walked
once into arrays (:func:`.mcapio.walk`) and its message indexes checked against them, which
mcap's reader does not do."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
from mcap.records import ChunkIndex

from fuzzy_hdc_ros.bag import mcapio

#: one message of a chunk: channel id, log time, publish time, data
Row = tuple[int, int, int, bytes]


class ChunkView:
    """One chunk of a bag: ``data`` are its records, decompressed and checked against its CRC;
    :attr:`positions` (channel id -> where its messages sit in ``data``, in chunk order) come
    from one walk over them, which raises BagFormatError when a record does not fit."""

    def __init__(
        self, index: ChunkIndex, data: bytes, index_region: bytes, report: Callable[[str], None]
    ) -> None:
        self.index, self.data, self._region, self._report = index, data, index_region, report
        self.offset = index.chunk_start_offset
        self.positions = mcapio.walk(data)[0]

    def messages(self, channels: Iterable[int]) -> list[Row]:
        """The messages of ``channels``, by log time (ties in chunk order)."""
        found = [(c, p) for c, p in self.positions.items() if c in set(channels)]
        if not found:
            return []
        cid = np.concatenate([np.full(len(p), c, np.int64) for c, p in found])
        log, pub, start, length = (
            np.concatenate([getattr(p, f) for _, p in found])
            for f in ("log_times", "publish_times", "data_starts", "data_lengths")
        )
        order = np.lexsort((start, log))
        columns = (a[order].tolist() for a in (cid, log, pub, start, start + length))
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
        ok = entries is not None and set(entries) >= {
            c for c, p in self.positions.items() if len(p)
        }
        for cid, rows in (entries or {}).items():
            p = self.positions.get(cid)
            mine = (
                np.empty((0, 2), np.int64)
                if p is None
                else np.column_stack((p.log_times, p.record_starts))
            )
            ok = ok and np.array_equal(rows[np.argsort(rows[:, 1], kind="stable")], mine)
        if not ok:
            self._report(
                f"chunk at offset {self.offset}: its message index does not match its "
                "records (damaged)"
            )
        return ok
