"""``hdc_position_controller`` without ROS: the position controller as a device of its own.

:class:`ControllerDevice` is what the node wraps (as ``HdcNode`` wraps
:class:`~fuzzy_hdc_ros.device.device.Device`). It is driven by calls and hands what it
publishes to ``emit(t_ns, topics, messages)`` (serialized ``std_msgs/Float64``):

- :meth:`~ControllerDevice.position`: a received ``position`` bounds message; one control
  period of the :class:`~.control_loop.ControlLoop` (U and the tracking error are emitted);
- :meth:`~ControllerDevice.setpoint`: a received ``position_setpoint``;
- :meth:`~ControllerDevice.watchdog`: called periodically; when no position arrived for
  ``stale_timeout`` s it emits U = 0 (the integral is held, nothing acts on old data);
- :meth:`~ControllerDevice.model_config`: the device's latched description, which gives the
  control period (tick period x publish_every) when ``position_rate_hz`` is 0;
- pause, reset, parameter changes (checked as a whole) and the health report.

Times are integer nanoseconds of a steady clock; the loop's own time (for a setpoint
profile) is the number of updates times the period. The caller serializes the calls.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fuzzy_hdc_ros.device.control_loop import ControlLoop, LoopSettings, settings
from fuzzy_hdc_ros.device.control_spec import controller_specs
from fuzzy_hdc_ros.device.health import OK, WARN, Health
from fuzzy_hdc_ros.device.settings import Change
from fuzzy_hdc_ros.device.spec import RESTART
from fuzzy_hdc_ros.errors import InvalidInputError, unknown_names
from fuzzy_hdc_ros.interface import topics, wire

Emit = Callable[[int, Sequence[str], list[bytes]], None]
OUTPUTS = (topics.VALVE_VOLTAGE, topics.CONTROL_ERROR)


def _discard(t_ns: int, names: Sequence[str], msgs: list[bytes]) -> None:
    pass


def build(values: Mapping[str, Any]) -> tuple[dict[str, Any], LoopSettings]:
    """Every parameter checked against its declaration (defaults for the missing ones),
    and the loop settings; InvalidInputError with the reason."""
    specs = controller_specs()
    known = {s.name for s in specs}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InvalidInputError(f"unknown parameter(s) {unknown_names(unknown, known)}")
    vals = {s.name: s.check(values.get(s.name, s.default)) for s in specs}
    if vals["min_setpoint"] > vals["max_setpoint"]:
        raise InvalidInputError(
            f"min_setpoint {vals['min_setpoint']:g} must be <= max_setpoint "
            f"{vals['max_setpoint']:g}"
        )
    cfg = settings(vals, "", vals["max_valve_voltage"], vals["stale_timeout"])
    return vals, cfg


class ControllerDevice:
    """The controller. Raises InvalidInputError for an invalid start configuration."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self.values, cfg = build(values)
        self._restart = {s.name for s in controller_specs() if s.apply == RESTART}
        self.device_period: float | None = None  # from model_config
        self.loop = ControlLoop(cfg, self.period or 1.0, *self._limits())
        self.paused = False
        self.t = 0.0  # loop time since reset: updates x period
        self.last_position_ns: int | None = None
        self.positions = self.malformed = self.waiting = self.stale_outputs = 0
        self._emit: Emit = _discard

    @property
    def period(self) -> float | None:
        """The control period: 1/position_rate_hz, or the device's (None until model_config)."""
        rate = float(self.values["position_rate_hz"])
        return 1.0 / rate if rate > 0 else self.device_period

    def _limits(self) -> tuple[float, float]:
        return float(self.values["min_setpoint"]), float(self.values["max_setpoint"])

    def start(self, emit: Emit) -> None:
        self._emit = emit

    # ------------------------------------------------------------------ inputs
    def position(self, data: bytes, now_ns: int) -> float | None:
        """A received position message: one control period; the U emitted (None when
        paused, malformed, or the period is not known yet)."""
        try:
            cuts = wire.decode_bounds(data)
        except ValueError:
            self.malformed += 1
            return None
        self.positions += 1
        self.last_position_ns = now_ns
        period = self.period
        if self.paused:
            return None
        if period is None:  # no model_config yet and position_rate_hz = 0
            self.waiting += 1
            return None
        u = self.loop.update(self.t, cuts)
        self.t += period
        c = self.loop.controller
        e = math.nan if self.loop.idle else c.error
        self._emit(now_ns, OUTPUTS, [wire.float64(u), wire.float64(e)])
        return u

    def setpoint(self, value: float, now_ns: int) -> bool:
        """A received setpoint; False (and counted) when it is not finite."""
        return self.loop.setpoint.accept(value, now_ns)

    def model_config(self, text: str) -> None:
        """The device's ``model_config``: its tick period x publish_every (ignored when
        malformed)."""
        try:
            desc = json.loads(text)
            p = float(desc["tick_period"]) * int(desc["publish_every"])
        except (ValueError, KeyError, TypeError):
            return
        if math.isfinite(p) and p > 0:
            self.device_period = p
            if self.period is not None:
                self.loop.controller.period = self.period

    def watchdog(self, now_ns: int) -> bool:
        """When the last position is older than ``stale_timeout``: U = 0 is emitted (at every
        call while it stays stale) and the loop is opened; True then. Before the first
        position nothing is emitted (there is nothing to stop)."""
        timeout = float(self.values["stale_timeout"])
        last = self.last_position_ns
        if self.paused or timeout <= 0 or last is None:
            return False
        age = (now_ns - last) * 1e-9
        if age <= timeout:
            return False
        self.loop.update(self.t, None, age)  # U = 0, integral held, derivative restarts
        self.stale_outputs += 1
        self._emit(now_ns, OUTPUTS[:1], [wire.float64(0.0)])
        return True

    # ------------------------------------------------------------------ services
    def pause(self, on: bool, now_ns: int) -> str:
        """Paused: U = 0 is emitted once and positions are ignored; resumed: control goes on
        (integral kept, derivative restarted)."""
        if on and not self.paused:
            self.paused = True
            self.loop.update(self.t, None)
            self._emit(now_ns, OUTPUTS[:1], [wire.float64(0.0)])
            return "paused: U = 0"
        if not on and self.paused:
            self.paused = False
            return "resumed"
        return "paused" if self.paused else "running"

    def reset(self) -> tuple[bool, str]:
        """Integral, filter, received setpoint and loop time forgotten."""
        self.loop.reset()
        self.t = 0.0
        return True, "controller reset (integral 0, setpoint from the profile or none)"

    def set_parameters(self, changes: Mapping[str, Any]) -> Change:
        """Check ``changes`` against the whole set; apply them at once when valid."""
        if not changes:
            return Change(True)
        fixed = sorted(n for n in changes if n in self._restart)
        if fixed:
            return Change(False, f"read-only parameter(s) {fixed}: restart to change")
        try:
            vals, cfg = build({**self.values, **changes})
        except InvalidInputError as exc:
            return Change(False, str(exc))
        self.values = vals
        self.loop.configure(cfg, self.period)
        self.loop.setpoint.lo, self.loop.setpoint.hi = self._limits()
        return Change(True, live=tuple(sorted(changes)))

    # ------------------------------------------------------------------ health
    def health(self, now_ns: int) -> Health:
        """The diagnostics values (with the tracking error of this window), level, message."""
        loop = self.loop
        last = self.last_position_ns
        values: dict[str, Any] = {
            **loop.health_values(),
            "control_period_s": math.nan if self.period is None else self.period,
            "positions_received": self.positions,
            "malformed_positions": self.malformed,
            "position_age_s": math.nan if last is None else (now_ns - last) * 1e-9,
            "stale_outputs": self.stale_outputs,
            "paused": self.paused,
        }
        if self.paused:
            return Health(OK, "paused: U = 0", values)
        if self.period is None:
            text = "control period unknown: set position_rate_hz or wait for model_config"
            return Health(WARN, text, values)
        if last is None:
            return Health(WARN, "no position received: U = 0", values)
        if values["stale"]:
            return Health(WARN, "position stale: U = 0", values)
        if loop.idle:
            return Health(OK, "no setpoint: U = 0", values)
        return Health(OK, f"tracking, error {values['tracking_error']:.3g} m", values)
