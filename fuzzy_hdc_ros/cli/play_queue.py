"""The read-ahead queue of ``fuzzy-hdc play`` (hand-written: rosbag2's player does the same in
C++): a thread reads the bag's messages into a bounded queue ahead of the playback, and the
playback clock starts once that queue is filled (rosbag2: ``read_ahead_queue_size``, and
its player waits for a filled queue before it starts its clock), so that opening, reading and
decompressing the bag never delay a message's publication."""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

#: messages read ahead (rosbag2's default ``read_ahead_queue_size``)
READ_AHEAD = 1000
#: the longest the playback waits for a filled queue before it starts with what is there (s)
FILL_LIMIT = 10.0
#: the longest a blocking step waits before it looks at the stop events again (s)
POLL = 0.02


class EndOfPass:
    """The marker after the last message of one pass over the bag."""


END_OF_PASS = EndOfPass()


class _Failed:
    """An exception of the reading thread, raised where the playback takes it."""

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class ReadAhead:
    """``messages()`` read on a thread into a queue of ``size``, once or (``loop``) over and
    over; :meth:`get` takes them in order, with :data:`END_OF_PASS` after each pass.
    :meth:`close` stops the thread (also when the playback stops early)."""

    def __init__(
        self,
        messages: Callable[[], Iterator[Any]],
        loop: bool = False,
        size: int = READ_AHEAD,
    ) -> None:
        self._messages, self._loop = messages, loop
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=max(1, size))
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self._ends_put = self._ends_got = 0
        self._failed = False
        self._thread = threading.Thread(
            target=self._fill, name="fuzzy_hdc_player_read", daemon=True
        )
        self._thread.start()

    def _put(self, item: Any) -> bool:
        while not self._closed.is_set():
            try:
                self._queue.put(item, timeout=POLL)
                return True
            except queue.Full:
                continue
        return False

    def _fill(self) -> None:
        try:
            while not self._closed.is_set():
                got = self._messages()
                try:
                    for m in got:
                        if not self._put(m):
                            return
                finally:
                    close = getattr(got, "close", None)
                    if close is not None:
                        close()
                with self._lock:  # counted first: the pass is read, its marker follows
                    self._ends_put += 1
                if not self._put(END_OF_PASS):
                    return
                if not self._loop:
                    return
        except BaseException as exc:  # raised in the playback thread by get()
            with self._lock:
                self._failed = True
            self._put(_Failed(exc))

    def filled(self) -> bool:
        """The queue is full, or holds the rest of the current pass, or the reading failed."""
        with self._lock:
            done = self._ends_put > self._ends_got or self._failed
        return done or self._queue.full() or not self._thread.is_alive()

    def wait_filled(self, stop: threading.Event, limit: float = FILL_LIMIT) -> None:
        """Until :meth:`filled` (or ``stop``); after ``limit`` s, until one message is there."""
        end = time.monotonic() + limit
        while not stop.is_set() and not self.filled():
            if time.monotonic() > end and not self._queue.empty():
                return
            time.sleep(POLL / 4)

    def get(self, stop: threading.Event) -> Any:
        """The next message or :data:`END_OF_PASS`; None once ``stop`` is set (or nothing
        more will come). An error of the reading thread is raised here."""
        while not stop.is_set():
            try:
                item = self._queue.get(timeout=POLL)
            except queue.Empty:
                if not self._thread.is_alive() and self._queue.empty():
                    return None
                continue
            if isinstance(item, _Failed):
                raise item.exc
            if item is END_OF_PASS:
                with self._lock:
                    self._ends_got += 1
            return item
        return None

    def close(self, timeout: float = 5.0) -> None:
        """Stop reading and wait for the thread (at most ``timeout`` s)."""
        self._closed.set()
        self._thread.join(timeout)
