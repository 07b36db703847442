"""The bag time of ``fuzzy-hdc play``: a clock that runs at ``rate`` from a start time and
stands still while paused (rosbag2's ``TimeControllerClock``), with ``play_next``."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

#: the longest a wait sleeps before it looks at the stop event again (s)
POLL = 0.05


class PlaybackClock:
    """Bag time (ns) = the time it was set to + the steady time played since, times ``rate``.

    Thread-safe: the playback loop waits in :meth:`wait_until` while services call
    :meth:`pause`, :meth:`resume`, :meth:`toggle` and :meth:`play_next` from another thread.
    """

    def __init__(
        self,
        start_ns: int,
        rate: float,
        *,
        paused: bool = False,
        steady_ns: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        if not rate > 0:
            raise ValueError("rate must be positive")
        self.rate = float(rate)
        self._steady = steady_ns
        self._cond = threading.Condition()
        self._bag = int(start_ns)
        self._wall = steady_ns()
        self._paused = paused
        self._issued = 0  # play_next requests made
        self._released = 0  # of them, given to the playback loop
        self._done = 0  # of them, published
        self._finished = False

    def _now(self) -> int:
        if self._paused:
            return self._bag
        return self._bag + int((self._steady() - self._wall) * self.rate)

    def now_ns(self) -> int:
        """The bag time now."""
        with self._cond:
            return self._now()

    @property
    def paused(self) -> bool:
        with self._cond:
            return self._paused

    def pause(self) -> None:
        """Stop the bag time (no message is published while paused)."""
        with self._cond:
            if not self._paused:
                self._bag, self._paused = self._now(), True
                self._cond.notify_all()

    def resume(self) -> None:
        """Let the bag time run again from where it stood."""
        with self._cond:
            if self._paused:
                self._wall, self._paused = self._steady(), False
                self._cond.notify_all()

    def toggle(self) -> None:
        """Pause when running, resume when paused."""
        with self._cond:
            running = not self._paused
        self.pause() if running else self.resume()

    def jump(self, bag_ns: int) -> None:
        """Set the bag time (a loop starting again); paused or not stays as it is."""
        with self._cond:
            self._bag, self._wall = int(bag_ns), self._steady()
            self._cond.notify_all()

    def wait_until(self, bag_ns: int, stop: threading.Event) -> bool:
        """Block until the bag time reaches ``bag_ns`` or, while paused, a :meth:`play_next`
        request releases the message (the clock then jumps to ``bag_ns``): True; False when
        ``stop`` is set."""
        with self._cond:
            while not stop.is_set():
                if self._paused:
                    if self._released < self._issued:
                        self._released += 1
                        self._bag = max(self._bag, int(bag_ns))
                        return True
                    self._cond.wait(POLL)
                    continue
                remaining = (bag_ns - self._now()) / self.rate / 1e9
                if remaining <= 0:
                    return True
                self._cond.wait(min(remaining, POLL))
            return False

    def published(self) -> None:
        """The playback loop published the message :meth:`wait_until` let through."""
        with self._cond:
            if self._done < self._released:
                self._done += 1
                self._cond.notify_all()

    def finish(self) -> None:
        """No more messages: pending and later :meth:`play_next` calls return False."""
        with self._cond:
            self._finished = True
            self._cond.notify_all()

    def play_next(self, timeout: float = 5.0) -> bool:
        """While paused, publish the next message at once (rosbag2's ``~/play_next``); True
        when it was published within ``timeout`` s, False when not paused or at the end."""
        with self._cond:
            if not self._paused or self._finished:
                return False
            self._issued += 1
            ticket = self._issued
            self._cond.notify_all()
            self._cond.wait_for(lambda: self._done >= ticket or self._finished, timeout)
            if self._done >= ticket:
                return True
            if self._released < ticket:  # not taken: withdraw the request
                self._issued -= 1
            return False
