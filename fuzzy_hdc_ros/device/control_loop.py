"""The position control loop: feedback from the bounds, setpoint, PID, output delay.

One :class:`ControlLoop` per controller, the same code in the three places a loop closes:
``hdc_node`` with ``controller: pid`` (inside the device's tick, :mod:`.device`), the offline
closed loop (``fuzzy-hdc simulate --controller``, :mod:`fuzzy_hdc_ros.offline.closed_loop`)
and ``hdc_position_controller`` (:mod:`.position_controller`). Each call of
:meth:`ControlLoop.update` is one control period: it measures the position from the cuts of
the position state (``(K, 2)``: ``[lower, upper]`` per level, INTERFACE.md), takes the
setpoint at the loop's time and returns the U to apply (``delay_ticks`` periods later).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device.commands import finite
from fuzzy_hdc_ros.device.control_spec import DEVICE_PREFIX, FEEDBACKS
from fuzzy_hdc_ros.device.position_control import PidGains, PositionController
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.solver import signals


@dataclass(frozen=True)
class Feedback:
    """What of the position's fuzzy number is fed back: ``core_mid`` (midpoint of the core
    cut), or the ``lower`` / ``upper`` bound of the cut at ``level`` (linear between the K
    equally spaced levels of :func:`~fuzzy_hdc_ros.fuzzy.levels.alpha_levels`)."""

    kind: str = "core_mid"
    level: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in FEEDBACKS:
            raise InvalidInputError(
                f"feedback must be one of {', '.join(FEEDBACKS)}, got {self.kind!r}"
            )
        if not (math.isfinite(self.level) and 0.0 <= self.level <= 1.0):
            raise InvalidInputError(f"feedback_level must be in [0, 1], got {self.level!r}")

    def measure(self, cuts: np.ndarray) -> float:
        """The measured position of one bounds array ``(K, 2)``."""
        if self.kind == "core_mid":
            return 0.5 * (float(cuts[-1, 0]) + float(cuts[-1, 1]))
        col = 0 if self.kind == "lower" else 1
        return float(np.interp(self.level, alpha_levels(cuts.shape[0]), cuts[:, col]))


@dataclass(frozen=True)
class LoopSettings:
    """A checked set of loop parameters."""

    gains: PidGains
    feedback: Feedback
    profile: signals.Signal | None
    delay_ticks: int = 0


def settings(
    values: Mapping[str, Any],
    prefix: str = "",
    u_max: float = 1.0,
    stale_timeout: float = 0.0,
    delay_ticks: int = 0,
) -> LoopSettings:
    """The loop settings of parameter ``values`` (names of
    :func:`~fuzzy_hdc_ros.device.control_spec.pid_specs` with ``prefix``); InvalidInputError
    with the reason for a bad profile or gain."""
    p = prefix
    gains = PidGains(
        float(values[f"{p}kp"]),
        float(values[f"{p}ki"]),
        float(values[f"{p}kd"]),
        float(values[f"{p}derivative_filter"]),
        float(u_max),
        float(stale_timeout),
    )
    feedback = Feedback(str(values[f"{p}feedback"]), float(values[f"{p}feedback_level"]))
    text = str(values[f"{p}setpoint"]).strip()
    try:
        profile = signals.parse(text) if text else None
    except InvalidInputError as exc:
        raise InvalidInputError(f"{p}setpoint: {exc}") from None
    if not (isinstance(delay_ticks, int) and delay_ticks >= 0):
        raise InvalidInputError(f"delay_ticks must be an integer >= 0, got {delay_ticks!r}")
    return LoopSettings(gains, feedback, profile, delay_ticks)


@dataclass
class Setpoint:
    """The setpoint: a received value (from ``position_setpoint``; it wins until
    :meth:`clear`), else the profile at the loop's time, else none; clamped to
    ``[lo, hi]``. Non-finite values are rejected; counters for diagnostics."""

    lo: float = -math.inf
    hi: float = math.inf
    value: float | None = None
    received: int = 0
    rejected: int = 0
    clamped: int = 0
    malformed: int = 0

    def accept(self, value: float | None, now_ns: int = 0) -> bool:
        """Take a received setpoint; False (and counted) when it is not finite (None: a
        malformed message, counted apart). (``now_ns``: the signature of
        :class:`~.commands.CommandInput`; a setpoint never times out.)"""
        v = finite(self, value)
        if v is None:
            return False
        self.value = self._clamp(v)
        return True

    def _clamp(self, v: float) -> float:
        if v < self.lo or v > self.hi:
            self.clamped += 1
            return min(max(v, self.lo), self.hi)
        return v

    def at(self, t: float, profile: signals.Signal | None) -> float | None:
        """The setpoint at loop time ``t`` (None: no setpoint yet)."""
        if self.value is not None:
            return self.value
        if profile is None:
            return None
        v = profile(t)
        return min(max(v, self.lo), self.hi)

    def clear(self) -> None:
        self.value = None


@dataclass
class ErrorWindow:
    """Tracking error statistics since the last :meth:`take` (diagnostics windows)."""

    n: int = 0
    sum_sq: float = 0.0
    max_abs: float = 0.0
    saturated: int = 0

    def add(self, e: float, saturated: bool) -> None:
        self.n += 1
        self.sum_sq += e * e
        self.max_abs = max(self.max_abs, abs(e))
        self.saturated += saturated

    def take(self) -> dict[str, float]:
        """RMS and largest |error|, the saturated fraction; then start a new window."""
        n = max(self.n, 1)
        out = {
            "tracking_error_rms_window": math.sqrt(self.sum_sq / n) if self.n else math.nan,
            "tracking_error_max_window": self.max_abs if self.n else math.nan,
            "saturated_fraction_window": self.saturated / n,
            "updates_window": self.n,
        }
        self.n, self.sum_sq, self.max_abs, self.saturated = 0, 0.0, 0.0, 0
        return out


class ControlLoop:
    """Feedback, setpoint and PID at ``period`` s; setpoints clamped to ``[lo, hi]``."""

    def __init__(
        self, cfg: LoopSettings, period: float, lo: float = -math.inf, hi: float = math.inf
    ) -> None:
        self.cfg = cfg
        self.controller = PositionController(cfg.gains, period)
        self.setpoint = Setpoint(lo, hi)
        self.window = ErrorWindow()
        self.r: float | None = None  # the setpoint of the last update
        self.y = math.nan  # the measured position of the last update
        self.idle = True  # no setpoint: U = 0
        self._fifo: deque[float] = deque([0.0] * cfg.delay_ticks)

    def configure(self, cfg: LoopSettings, period: float | None = None) -> None:
        """New gains, feedback or profile from the next update on (the controller's state
        is kept; a new delay refills the output queue with zeros)."""
        self.controller.gains = cfg.gains
        if period is not None:
            self.controller.period = period
        if cfg.delay_ticks != self.cfg.delay_ticks:
            self._fifo = deque([0.0] * cfg.delay_ticks)
        self.cfg = cfg

    def reset(self) -> None:
        """Controller state, received setpoint and output queue forgotten."""
        self.controller.reset()
        self.setpoint.clear()
        self.r, self.y, self.idle = None, math.nan, True
        self._fifo = deque([0.0] * self.cfg.delay_ticks)

    def update(self, t: float, cuts: np.ndarray | None, age: float = 0.0) -> float:
        """One control period at loop time ``t`` with the position cuts measured ``age`` s
        ago (None: no measurement); the U to apply now."""
        r = self.setpoint.at(t, self.cfg.profile)
        self.r = r
        c = self.controller
        if r is None:  # nothing to track: the valve stays closed, nothing integrates
            if not self.idle:
                c.reset()
            self.idle = True
            u = 0.0
        else:
            self.idle = False
            y = None if cuts is None else self.cfg.feedback.measure(cuts)
            self.y = math.nan if y is None else y
            u = c.update(r, y, age)
            if not c.stale:
                self.window.add(c.error, c.saturated)
        fifo = self._fifo
        if fifo:
            fifo.append(u)
            u = fifo.popleft()
        return u

    def health_values(self) -> dict[str, Any]:
        """The loop's diagnostics key-values (window statistics restart)."""
        c, s = self.controller, self.setpoint
        return {
            "setpoint": math.nan if self.r is None else self.r,
            "measured_position": self.y,
            "feedback": self.cfg.feedback.kind
            + ("" if self.cfg.feedback.kind == "core_mid" else f"@{self.cfg.feedback.level:g}"),
            "tracking_error": math.nan if self.idle or c.stale else c.error,
            **self.window.take(),
            "controller_output": c.u,
            "integral": c.integral,
            "saturated": c.saturated,
            "idle_no_setpoint": self.idle,
            "stale": c.stale and not self.idle,
            "stale_updates": c.stale_updates,
            "setpoints_received": s.received,
            "setpoints_rejected": s.rejected,
            "setpoints_malformed": s.malformed,
            "setpoints_clamped": s.clamped,
            "kp": c.gains.kp,
            "ki": c.gains.ki,
            "kd": c.gains.kd,
        }


def device_loop(cfg: Any) -> ControlLoop | None:
    """The in-tick loop of a device configuration with ``controller: pid`` (None without):
    period = the tick period, output limit = ``max_valve_voltage``, setpoints clamped to
    [0, stroke] for models with a stroke."""
    if cfg.values.get("controller", "none") != "pid":
        return None
    stroke = getattr(cfg.params, "stroke", None)
    lo, hi = (0.0, float(stroke)) if stroke is not None else (-math.inf, math.inf)
    return ControlLoop(device_settings(cfg.values), cfg.period, lo, hi)


def device_settings(values: Mapping[str, Any]) -> LoopSettings:
    """The loop settings of a device's parameter values (``pid.`` names)."""
    u_max = float(values["max_valve_voltage"])
    if u_max <= 0:
        raise InvalidInputError("controller pid needs max_valve_voltage > 0")
    return settings(values, DEVICE_PREFIX, u_max, 0.0, int(values[f"{DEVICE_PREFIX}delay_ticks"]))


def check_device(values: Mapping[str, Any]) -> None:
    """InvalidInputError when ``controller: pid`` is set and its parameters do not build."""
    if values.get("controller", "none") == "pid":
        device_settings(values)
