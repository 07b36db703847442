"""The recording's writer process: a :class:`~fuzzy_hdc_ros.bag.writer.BagWriter` fed through
a pipe by :class:`~.recording.Recorder` (``python -m fuzzy_hdc_ros.device.recorder_process
PATH``; the argument only labels the process, the bag's path comes in the OPEN frame).

The node's process only queues each tick's serialized messages and hands them over in one
frame per drain. Framing them as MCAP records, closing chunks and writing the file run here,
under this process's own interpreter lock, so they never hold up a tick (docs/NODE.md, Soak).

Frames on stdin: a head of 5 bytes (kind, payload length as little-endian uint32), then the
payload:

- ``OPEN``, first and once: pickled ``(path, compression, custom_data, overwrite)``;
- ``TOPIC``: pickled ``(name, type_name, qos, latched)``; topic numbers count from 0 in the
  order of the names' first appearance;
- ``CUSTOM``, at most once before the end: pickled ``custom_data`` entries known only at
  the end of the recording (the attainable set's error estimate), merged into the metadata;
- ``BATCH``: ``n`` (uint32), n topic numbers (uint16), n log times (int64 ns), n data lengths
  (int64), then the data one after the other.

The end of stdin closes the bag with its summary: the node closed the pipe, or its process
ended, also by SIGKILL. SIGINT is ignored (a terminal's Ctrl-C reaches the node's whole
process group; the node then closes the pipe). Status goes to stdout as JSON lines (keys in
:func:`_Session.status`) after the open, at most every STATUS_S while writing, and at the
end (``final``).
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import struct
import sys
import time
import warnings
from typing import IO, Any

import numpy as np

OPEN, TOPIC, BATCH, CUSTOM = b"O", b"T", b"B", b"C"
HEAD = struct.Struct("<cI")
#: the largest frame either side accepts (bytes)
MAX_FRAME = 1 << 28
#: the shortest time between two status lines while writing (s)
STATUS_S = 0.1
#: the shortest time between two progress records in the bag (s): after a kill the last
#: one says how far the writer had got (what the open chunk held is lost)
PROGRESS_S = 0.5


def batch_payload(ids: bytes, times: np.ndarray, data: list[bytes]) -> bytes:
    """A BATCH payload: ``ids`` (the messages' topic numbers as uint16 bytes), their log
    times (int64 ns) and their data."""
    n = len(data)
    lengths = np.fromiter(map(len, data), np.int64, n)
    return b"".join([struct.pack("<I", n), ids, times.tobytes(), lengths.tobytes(), *data])


def read_batch(payload: bytes, names: list[str]) -> tuple[list[str], list[memoryview], np.ndarray]:
    """``(topics, data, log_times)`` of a BATCH payload (ValueError, IndexError: malformed)."""
    (n,) = struct.unpack_from("<I", payload)
    ids = np.frombuffer(payload, "<u2", n, 4)
    times = np.frombuffer(payload, "<i8", n, 4 + 2 * n)
    lengths = np.frombuffer(payload, "<i8", n, 4 + 10 * n)
    blob = memoryview(payload)[4 + 18 * n :]
    ends = np.cumsum(lengths)
    if n and (lengths.min() < 0 or ends[-1] != len(blob)):
        raise ValueError("batch data lengths do not add up")
    bounds = zip((ends - lengths).tolist(), ends.tolist(), strict=True)
    return [names[i] for i in ids.tolist()], [blob[a:b] for a, b in bounds], times.astype(np.int64)


class _Session:
    """One bag: the writer, the topic numbers and the counters the status reports."""

    def __init__(self, out: IO[str]) -> None:
        self.out = out
        self.path = ""
        self.writer: Any = None
        self.error: str | None = None
        self.names: list[str] = []
        self.dropped = 0  # messages refused here (no bag, a malformed or failed batch)
        self._last = 0.0
        self._progressed = 0.0

    def handle(self, kind: bytes, payload: bytes) -> None:
        if kind == OPEN:
            self._open(*pickle.loads(payload))
        elif kind == TOPIC:
            self._topic(*pickle.loads(payload))
        elif kind == CUSTOM:
            if self.writer is not None:
                self.writer.update_custom_data(pickle.loads(payload))
        elif kind == BATCH:
            self._batch(payload)
            if time.monotonic() - self._last >= STATUS_S:
                self.status()
            if self.writer is not None and time.monotonic() - self._progressed >= PROGRESS_S:
                self._progressed = time.monotonic()
                self.writer.write_progress()

    def _open(self, path: str, compression: str, data: dict, overwrite: bool) -> None:
        from fuzzy_hdc_ros.bag.errors import BagExistsError
        from fuzzy_hdc_ros.bag.writer import open_bag

        self.path = path
        try:  # NAME.mcap: one file; another NAME: rosbag2's bag directory (as record -o)
            self.writer = open_bag(
                path,
                compression=compression,
                on_error="drop",
                custom_data=data,
                overwrite=overwrite,
            )
        except BagExistsError as exc:  # the node's parameter that replaces a regular file
            hint = (
                "record_overwrite: true replaces it"
                if os.path.isfile(path)
                else ("not a regular file: give a path for a new .mcap file")
            )
            self.error = f"cannot record to {path}: {exc} ({hint})"
        except Exception as exc:  # BagWriteError, OSError, a bad path
            self.error = f"cannot record to {path}: {exc}"
        self.status()

    def _topic(self, name: str, type_name: str, qos: Any, latched: bool) -> None:
        if name not in self.names:
            self.names.append(name)
        if self.writer is None:
            return
        try:
            self.writer.add_topic(name, type_name, qos, latched=latched)
        except Exception as exc:
            self.error = self.error or f"recording {name} failed: {exc}"

    def _batch(self, payload: bytes) -> None:
        (n,) = struct.unpack_from("<I", payload) if len(payload) >= 4 else (0,)
        if self.writer is None:
            self.dropped += n
            return
        try:
            topics, data, times = read_batch(payload, self.names)
            self.writer.write_batch(topics, data, times)
        except Exception as exc:  # a malformed batch, or the writer refused it
            self.dropped += n
            self.error = self.error or f"recording failed: {exc}"

    def finish(self) -> None:
        """Close the bag (summary and footer) and send the final status."""
        if self.writer is not None:
            try:
                self.writer.close()
            except Exception as exc:
                self.error = self.error or f"closing {self.path} failed: {exc}"
        self.status(final=True)

    def status(self, final: bool = False) -> None:
        """One status line: ``ok`` (the bag is open and writable), ``error`` (the first one),
        ``accepted``, ``flushed`` (in closed chunks in the file), ``dropped`` (refused),
        ``lost`` (accepted but not in the file after an error), ``final``."""
        w = self.writer
        failed = w is None or w.failed
        if w is not None and w.failed and self.error is None:
            self.error = f"recording to {self.path} failed: {w.error}"
        line = {
            "ok": not failed,
            "error": self.error,
            "accepted": w.written if w is not None else 0,
            "flushed": w.flushed if w is not None else 0,
            "dropped": self.dropped + (w.dropped if w is not None else 0),
            "lost": w.lost if w is not None else 0,
            "final": final,
        }
        self._last = time.monotonic()
        try:
            self.out.write(json.dumps(line) + "\n")
            self.out.flush()
        except (OSError, ValueError):  # the node is gone: the bag is closed all the same
            pass


def _frames(src: IO[bytes]) -> Any:
    """``(kind, payload)`` of each whole frame until the end of ``src`` (a frame cut short,
    when the node died while writing it, ends the input)."""
    while True:
        head = src.read(HEAD.size)
        if len(head) < HEAD.size:
            return
        kind, size = HEAD.unpack(head)
        if size > MAX_FRAME:
            raise ValueError(f"a frame of {size} bytes")
        payload = src.read(size)
        if len(payload) < size:
            return
        yield kind, payload


def _normal_scheduling() -> None:
    """Leave a real-time policy the node's thread may have passed on (not expected: the
    node's tick thread asks for SCHED_RESET_ON_FORK)."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warnings.simplefilter("ignore")  # errors go to the node in the status
    _normal_scheduling()
    session = _Session(sys.stdout)
    try:
        for kind, payload in _frames(sys.stdin.buffer):
            session.handle(kind, payload)
    except Exception as exc:  # a broken frame: keep what was written
        session.error = session.error or f"recording failed: {exc}"
    session.finish()
    return 0


if __name__ == "__main__":
    sys.exit(main())
