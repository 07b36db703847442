"""Message records appended to an mcap ``Writer``'s open chunk in bulk, in compiled code.

mcap's ``Writer.add_message`` costs about forty Python operations per message, and its
``MessageIndex.write`` two ``struct.pack`` calls per indexed message when a chunk closes;
at 1 kHz with eight topics that was most of the recorder's CPU. :class:`ChunkFramer` takes
a run of messages as arrays and writes their Message records with one numba call
(:func:`frame_records`, which releases the GIL), then updates the same statistics, chunk
times and message indexes with a few numpy calls per channel; :class:`PackedMessageIndex`
keeps a channel's index as arrays and writes it in one piece. The result is byte-identical to
mcap's own per-message path (``test_bag_format.py``). Both rely on private attributes of
mcap's ``Writer`` (the version pinned in requirements.txt): :func:`framer_for` returns None
when they are not there, and the writer then falls back to ``Writer.add_message``.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import MessageIndex

#: a Message record's fixed part: opcode (1), record length (8), channel id (2), sequence
#: (4), log time (8), publish time (8); little endian
HEAD_SIZE = 31
_MESSAGE = int(Opcode.MESSAGE)


@nb.njit(cache=True, nogil=True)
def _put(out: np.ndarray, pos: int, value: int, nbytes: int) -> None:
    for b in range(nbytes):
        out[pos + b] = (value >> (8 * b)) & 0xFF


@nb.njit(cache=True, nogil=True)
def frame_records(
    payload: np.ndarray,
    lengths: np.ndarray,
    channels: np.ndarray,
    log_times: np.ndarray,
    publish_times: np.ndarray,
    base: int,
    out: np.ndarray,
    starts: np.ndarray,
) -> None:
    """Write Message records (sequence 0) for the concatenated ``payload`` into ``out``;
    ``starts[i]`` = ``base`` + the offset of record i (what the message index holds)."""
    pos = 0
    src = 0
    for i in range(lengths.size):
        n = lengths[i]
        starts[i] = base + pos
        out[pos] = _MESSAGE
        _put(out, pos + 1, n + HEAD_SIZE - 9, 8)
        _put(out, pos + 9, channels[i], 2)
        _put(out, pos + 11, 0, 4)
        _put(out, pos + 15, log_times[i], 8)
        _put(out, pos + 23, publish_times[i], 8)
        out[pos + HEAD_SIZE : pos + HEAD_SIZE + n] = payload[src : src + n]
        pos += HEAD_SIZE + n
        src += n


class PackedMessageIndex(MessageIndex):
    """A ``MessageIndex`` whose ``(log_time, offset)`` entries come as ``(n, 2)`` arrays
    (``parts``, after any tuples in ``records``) and are written in one piece."""

    def __init__(self, channel_id: int) -> None:
        super().__init__(channel_id=channel_id, records=[])
        self.parts: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.records) + sum(len(p) for p in self.parts)

    def write(self, stream: RecordBuilder) -> None:
        rows = np.concatenate([np.array(self.records, np.int64).reshape(-1, 2), *self.parts])
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(rows.size * 8)
        stream.write(rows.astype("<u8").tobytes())
        stream.finish_record()


class ChunkFramer:
    """Appends Message records to the open chunk of one mcap ``Writer``."""

    def __init__(self, writer: Any) -> None:
        self._stats = writer._Writer__statistics
        self._chunk = writer._Writer__chunk_builder
        self._maybe_finalize = writer._Writer__maybe_finalize_chunk
        self.chunk_size = int(writer._Writer__chunk_size)
        _ = (self._chunk.record_writer._buffer, self._chunk.message_indices)
        _ = (self._stats.message_count, self._stats.channel_message_counts)

    def size_limit(self, lengths: np.ndarray) -> int:
        """How many messages with these payload lengths go in before the open chunk is
        closed for its size: mcap closes it after the first message that takes it past
        ``chunk_size`` (that message included)."""
        fill = self._chunk.record_writer._buffer.tell()
        window = lengths[: max(0, self.chunk_size - fill) // HEAD_SIZE + 1]  # enough to pass it
        ends = fill + np.cumsum(window + HEAD_SIZE)
        return min(int(np.searchsorted(ends, self.chunk_size, side="right")) + 1, len(lengths))

    def add(
        self,
        payload: bytes,
        lengths: np.ndarray,
        channels: np.ndarray,
        log_times: np.ndarray,
        publish_times: np.ndarray,
    ) -> None:
        """Frame the messages (``payload``: their data concatenated) into the open chunk, in
        order, all of them (the caller splits a run where a chunk has to close, see
        :meth:`size_limit`); then let mcap close the chunk if it is full."""
        n = len(lengths)
        if n == 0:
            return
        stats, chunk = self._stats, self._chunk
        buf = chunk.record_writer._buffer
        out = np.empty(len(payload) + HEAD_SIZE * n, np.uint8)
        starts = np.empty(n, np.int64)
        data = np.frombuffer(payload, np.uint8)
        frame_records(data, lengths, channels, log_times, publish_times, buf.tell(), out, starts)
        buf.write(out)
        lo, hi = int(log_times.min()), int(log_times.max())
        if stats.message_count == 0 or lo < stats.message_start_time:
            stats.message_start_time = lo
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.message_count += n
        if chunk.num_messages == 0 or lo < chunk.message_start_time:
            chunk.message_start_time = lo
        chunk.message_end_time = max(hi, chunk.message_end_time)
        chunk.num_messages += n
        indices, counts = chunk.message_indices, stats.channel_message_counts
        order = np.argsort(channels, kind="stable")
        ids, first, sizes = np.unique(channels[order], return_index=True, return_counts=True)
        rows = np.column_stack((log_times, starts))[order]
        where = zip(first.tolist(), sizes.tolist(), strict=True)
        spans = dict(zip(ids.tolist(), where, strict=True))
        for channel in dict.fromkeys(channels.tolist()):  # mcap's order: first appearance
            i, m = spans[channel]
            index = indices.get(channel)
            if not isinstance(index, PackedMessageIndex):
                packed = indices[channel] = PackedMessageIndex(channel)
                packed.records = index.records if index is not None else []
                index = packed
            index.parts.append(rows[i : i + m])
            counts[channel] += m
        if buf.tell() > self.chunk_size:
            self._maybe_finalize()


def framer_for(writer: Any) -> ChunkFramer | None:
    """A :class:`ChunkFramer` for a chunked mcap ``Writer``; None when its internals are not
    the expected ones (then use ``Writer.add_message``)."""
    try:
        framer = ChunkFramer(writer)
    except AttributeError:
        return None
    if framer._chunk is None:
        return None
    _load()
    return framer


def _load() -> None:
    """Compile (or load from numba's cache) :func:`frame_records` now, not in a first write."""
    none = np.empty(0, np.int64)
    frame_records(np.empty(0, np.uint8), none, np.empty(0, np.uint16), none, none, 0,
                  np.empty(0, np.uint8), none)  # fmt: skip
