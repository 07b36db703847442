"""The node's ``/diagnostics`` status: one DiagnosticStatus with the health key-values."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def status(
    name: str, hardware_id: str, level: bytes, message: str, values: Mapping[str, Any]
) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=_fmt(v)) for k, v in values.items()],
    )


def array(stamp: Any, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = stamp
    return msg


def assess(
    fault: str | None,
    paused: bool,
    record_error: str | None,
    late_frac: float,
    lag_s: float,
    period: float,
    new_rejects: int,
    timed_out: bool,
) -> tuple[bytes, str]:
    """(level, message) of the status from this window's numbers."""
    if fault:
        return ERROR, fault
    warnings = []
    if record_error:
        warnings.append(record_error)
    if late_frac > 0.01:
        warnings.append(f"{100 * late_frac:.1f} % late ticks")
    if lag_s > 2 * period:
        warnings.append(f"model lags the clock by {lag_s:.3g} s")
    if new_rejects:
        warnings.append(f"{new_rejects} non-finite command(s) rejected")
    if warnings:
        return WARN, "; ".join(warnings)
    if paused:
        return OK, "paused"
    return OK, "running (no command: U = 0)" if timed_out else "running"
