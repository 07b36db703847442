"""The device's health report: the key-values of ``/diagnostics``, and its level and message.

Pure Python; the node turns a :class:`Health` into a DiagnosticArray. Levels are the values
of ``diagnostic_msgs/DiagnosticStatus``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

OK, WARN, ERROR = 0, 1, 2
#: a window with more late ticks than this fraction is a warning
LATE_FRACTION = 0.01
#: a lag of more than this many tick periods is a warning
LAG_PERIODS = 2


@dataclass(frozen=True)
class Health:
    """One report: ``values`` by key (numbers, strings, booleans), ``level`` and ``message``."""

    level: int
    message: str
    values: dict[str, Any]


@dataclass
class Window:
    """Counters at the previous report, to give the numbers of one reporting window."""

    t_ns: int
    ticks: int = 0
    late: int = 0
    rejected: int = 0


def assess(
    fault: str | None,
    paused: bool,
    record_error: str | None,
    late_frac: float,
    lag_s: float,
    period: float,
    new_rejects: int,
    timed_out: bool,
    slow: str | None = None,
) -> tuple[int, str]:
    """(level, message) of a report from this window's numbers; ``slow``: why the
    configuration cannot keep real time on this machine (a warning while it runs)."""
    if fault:
        return ERROR, fault
    warnings = []
    if slow:
        warnings.append(slow)
    if record_error:
        warnings.append(record_error)
    if late_frac > LATE_FRACTION:
        warnings.append(f"{100 * late_frac:.1f} % late ticks")
    if lag_s > LAG_PERIODS * period:
        warnings.append(f"model lags the clock by {lag_s:.3g} s")
    if new_rejects:
        warnings.append(f"{new_rejects} non-finite command(s) rejected")
    if warnings:
        return WARN, "; ".join(warnings)
    if paused:
        return OK, "paused"
    return OK, "running (no command: U = 0)" if timed_out else "running"
