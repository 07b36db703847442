"""Command checks: non-finite commands are rejected (malformed messages counted apart),
out-of-range ones clamped, and U falls back to 0 after ``command_timeout`` seconds without a
command. Counters for diagnostics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


def finite(counters: Any, value: float | None) -> float | None:
    """``value`` as a finite float, counted in ``counters.received``; None when it is refused:
    ``None`` (a malformed message) counted in ``counters.malformed``, a value that is not a
    finite number in ``counters.rejected``."""
    counters.received += 1
    if value is None:
        counters.malformed += 1
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        counters.rejected += 1
        return None
    return v


@dataclass
class CommandInput:
    """One input channel (valve voltage or disturbance force)."""

    limit: float
    timeout: float = 0.0  # 0: never
    value: float = 0.0
    received: int = 0
    rejected: int = 0
    #: messages that were no command at all (not a Float64: ``None`` from the wire)
    malformed: int = 0
    clamped: int = 0
    timeouts: int = 0
    last_ns: int | None = None
    timed_out: bool = False

    def accept(self, value: float | None, now_ns: int) -> bool:
        """Take a command; False (and counted) when it is not a finite number (``None``: a
        malformed message, counted as such)."""
        v = finite(self, value)
        if v is None:
            return False
        if v > self.limit or v < -self.limit:
            self.clamped += 1
            v = math.copysign(self.limit, v)
        self.value = v
        self.last_ns = now_ns
        self.timed_out = False
        return True

    def current(self, now_ns: int) -> float:
        """The value to apply now (0 after the timeout, and before the first command)."""
        if self.last_ns is None:
            return 0.0
        if now_ns < self.last_ns:  # the clock jumped back (a restarted simulation)
            self.last_ns = now_ns
        if self.timeout > 0 and (now_ns - self.last_ns) * 1e-9 > self.timeout:
            if not self.timed_out:
                self.timed_out = True
                self.timeouts += 1
            self.value = 0.0
            return 0.0
        return self.value

    def clear(self) -> None:
        """Forget the last command (reset)."""
        self.value, self.last_ns, self.timed_out = 0.0, None, False
