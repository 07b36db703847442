"""The virtual device without ROS: the model, its commands, pacing, faults and parameters.

:class:`Device` is what ``hdc_node`` wraps. It is driven by calls and hands what it
publishes to an ``emit(t_ns, topics, messages)`` callable (serialized messages, topic names
of :mod:`fuzzy_hdc_ros.interface.topics`):

- :meth:`Device.command` takes a received command (rejected when not finite, clamped to
  its limit, timed out on the pacing clock; :mod:`.commands`);
- :meth:`Device.tick` runs the ticks due at a given time (:mod:`.pacing`): each emits the
  inputs it applies, advances the model by one tick period with them held, then emits the
  state; a divergence holds the model at its last finite state with a fault until
  :meth:`Device.reset`;
- :meth:`Device.set_parameters` checks a change against the whole parameter set, tries it
  for one tick on a copy of the state (:func:`.limits.trial`) and applies the live ones at
  once; :meth:`Device.reset` applies the rest (after the same trial from the initial
  state; a reset that cannot run is refused with the reason and changes nothing);
- :meth:`Device.health` gives the diagnostics values, level and message (:mod:`.health`).

Times are integer nanoseconds of the pacing clock: ``clock()`` (the node's: wall or sim
time), or the device's own :class:`~.pacing.ModelClock` with ``publish_clock``. The caller
serializes the calls (one lock); nothing here sleeps or starts a thread.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device import capacity, control_loop
from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.commands import CommandInput
from fuzzy_hdc_ros.device.health import Health, Window, assess
from fuzzy_hdc_ros.device.limits import trial
from fuzzy_hdc_ros.device.outputs import (
    Channel,
    TickMessages,
    input_channels,
    output_channels,
)
from fuzzy_hdc_ros.device.pacing import ModelClock, Pacer
from fuzzy_hdc_ros.device.recording import Recorder, check_record_path, config_json
from fuzzy_hdc_ros.device.settings import Change, Settings
from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.models.state_ranges import range_fault

#: emit(t_ns, topics, messages): messages[i] (serialized: bytes, or with ``start(reuse=True)``
#: a tick's reused bytearrays) goes to topics[i], stamped t_ns
Emit = Callable[[int, Sequence[str], list], None]
#: ticks between two checks of the state against its physical ranges (also at every health
#: report): a few microseconds of Python on the state the tick leaves
RANGE_EVERY = 64
#: the longest wait :meth:`Device.wait_s` returns (s): a paused or faulted device, or one
#: whose clock has not started, is polled at least this often
POLL_S = 0.05


def _discard(t_ns: int, names: Sequence[str], msgs: list[bytes]) -> None:
    pass


class Device:
    """The model as a device. Raises InvalidInputError for an invalid start configuration.

    ``values``: every parameter by name (defaults for the missing ones). ``clock``: the
    pacing clock without ``publish_clock``; ``steady``: a steady clock (the diagnostics
    window, and the own clock with ``publish_clock``). Call :meth:`start` before ticking.
    """

    def __init__(
        self,
        model: ModelSpec,
        values: Mapping[str, Any],
        clock: Callable[[], int] = time.time_ns,
        steady: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self.model = model
        self.settings = Settings(model, values)
        v = self.cfg.values
        check_record_path(str(v.get("record_path", "")))
        publish_clock = bool(v["publish_clock"])
        self.outputs = output_channels(model, publish_clock)
        self.inputs = input_channels(model)
        self.u_cmd = CommandInput(v["max_valve_voltage"], v["command_timeout"])
        self.f_cmd = CommandInput(v["max_disturbance_force"], 0.0)
        self._commands = {topics.VALVE_VOLTAGE: self.u_cmd, topics.DISTURBANCE_FORCE: self.f_cmd}
        #: the position controller run inside the tick (``controller: pid``), else None
        self.loop = control_loop.device_loop(self.cfg)
        if self.loop is not None:
            self._commands[topics.POSITION_SETPOINT] = self.loop.setpoint  # type: ignore[assignment]
            self.inputs += (Channel(topics.POSITION_SETPOINT, topics.FLOAT64),)
        self.paused = False
        self.fault: str | None = None
        #: the first state outside its physical range since the last (re)start (a fault in
        #: the diagnostics; the model runs on), and how many checks found one
        self.range_fault: str | None = None
        self.range_faults = 0
        #: set by the owner when it shuts down: a batch of due ticks ends after the current one
        self.stopping = False
        self.total_ticks = 0
        self._steady = steady
        self.own_clock = ModelClock(steady, v["real_time_factor"]) if publish_clock else None
        self.now: Callable[[], int] = clock if self.own_clock is None else self.own_clock.now
        self._clock_changed = False
        self._emit: Emit = _discard
        self._emit_head: Emit = _discard
        self._window = Window(steady())
        self._n_in = len(model.inputs)
        self._messages = TickMessages(self.cfg, str(v["joint_name"]), publish_clock)
        trial(self.cfg, None, np.zeros(self._n_in), "the start configuration does not run")
        self._new_run()

    @property
    def cfg(self) -> configs.Config:
        """The running configuration."""
        return self.settings.cfg

    # ------------------------------------------------------------------ runs
    def start(self, emit: Emit, emit_head: Emit | None = None, reuse: bool = False) -> None:
        """Hand every later message to ``emit``, starting with the latched ones; a tick's
        head (its applied inputs, before the step) to ``emit_head`` if given (the node's:
        publish now, record with the tick's state, as one group). ``reuse``: a tick's
        messages are the device's own buffers, rewritten by the next tick (no copy per
        tick; the consumer copies what it keeps), else immutable bytes."""
        self._emit = emit
        self._emit_head = emit if emit_head is None else emit_head
        self._messages.reuse = reuse
        self._announce("start", levels=True)

    def _new_run(self) -> None:
        """A stepper at the initial state, tick counter 0, commands forgotten, no fault; for
        the attainable set, the capacity of this machine for it (:mod:`.capacity`)."""
        cfg = self.cfg
        self.capacity = capacity.measure(cfg)
        threads = None if self.capacity is None else self.capacity.threads
        self.stepper = cfg.make_stepper(threads=threads)
        self._last_good = self.stepper.x.copy()
        self._inputs = np.zeros(self._n_in)
        self._substeps = cfg.substeps
        self._publish_every = int(cfg.values["publish_every"])
        self._messages.configure(cfg)
        self.ticks = 0
        self.fault = None
        self.range_fault = None
        self.range_faults = 0
        self._v_peak = (0.0, 0.0)  # the velocity allowance of the ranges (value, time)
        self.u_cmd.clear()
        self.f_cmd.clear()
        if self.loop is not None:
            self.loop.configure(control_loop.device_settings(cfg.values), cfg.period)
            self.loop.reset()
        v = cfg.values
        self.pacer = Pacer(cfg.period * 1e9, int(v["max_catch_up_ticks"]), float(v["max_lag"]))
        self._window.ticks = self._window.late = 0  # the new pacer counts from 0

    def _announce(self, event: str, levels: bool = False) -> None:
        """Emit ``model_config`` for ``event`` (and ``alpha_levels`` before it)."""
        now = self.now()
        if levels:
            self._emit(now, (topics.ALPHA_LEVELS,), [wire.alpha_message(self.stepper.levels)])
        text = json.dumps(self.describe(event))
        self._emit(now, (topics.MODEL_CONFIG,), [wire.string(text)])

    def describe(self, event: str) -> dict[str, Any]:
        """The ``model_config`` description: the re-simulation description of the running
        configuration (:func:`~.recording.config_json`), the ticks so far and what waits
        for a reset."""
        desc = config_json(self.cfg, event, self.ticks)
        desc["total_ticks"] = self.total_ticks
        desc["pending_reset"] = sorted(self.settings.pending())
        return desc

    def reset(self) -> tuple[bool, str]:
        """Back to the initial state with the pending parameters applied; (ok, message).
        The pause state is kept."""
        try:
            pending = self.settings.pending()
            cfg = self.settings.for_reset()
            trial(cfg, None, np.zeros(self._n_in), "the initial state does not run")
        except Exception as exc:  # a reset that cannot run changes nothing
            return False, f"reset refused: {exc}"
        try:
            self.settings.cfg = cfg
            self._new_run()
            self._announce("reset", levels=True)
        except Exception as exc:  # a reset never takes the device down
            return False, f"reset failed: {exc}"
        applied = f"; applied {', '.join(sorted(pending))}" if pending else ""
        return True, "reset to the initial state" + applied

    def pause(self, on: bool) -> str:
        """Freeze (True) or resume (False, without a catch-up burst); the state as text."""
        if on and not self.paused:
            self.paused = True
            return f"paused at model time {self.stepper.t:.6g} s"
        if not on and self.paused:
            self.paused = False
            self.pacer.start_ns = None  # the next tick re-bases the schedule
            return f"resumed at model time {self.stepper.t:.6g} s"
        return "paused" if self.paused else "running"

    def _extension_values(self) -> dict[str, Any]:
        """The attainable set's diagnostics: its design, the capacity measured at start,
        and per state the error estimate (the envelope's growth from the half design to the
        whole one: now, the largest so far, and that relative to the largest support)."""
        st, cap = self.stepper, self.capacity
        assert cap is not None
        out: dict[str, Any] = {
            "extension_samples": st.design.size,
            "extension_threads": cap.threads,
            "extension_sample_steps_needed": cap.needed,
            "extension_sample_steps_measured": cap.measured,
            "extension_real_time": cap.real_time,
        }
        for s, e in st.error_estimate().items():
            out[f"extension_error_{s}"] = e["error"]
            out[f"extension_error_max_{s}"] = e["error_max"]
            out[f"extension_error_share_{s}"] = e["error_share"]
        return out

    # ------------------------------------------------------------------ inputs
    def command(self, topic: str, value: float | None, now_ns: int) -> bool:
        """A command received on ``topic`` (``valve_voltage`` or ``disturbance_force``) at
        ``now_ns``; False (and counted) when it is rejected (None: a malformed message)."""
        return self._commands[topic].accept(value, now_ns)

    def clock_changed(self) -> None:
        """The pacing clock switched (wall <-> sim time): the next tick re-bases the
        schedule and restarts the command timeouts on the new clock. Safe from any thread."""
        self._clock_changed = True

    # ------------------------------------------------------------------ ticks
    def tick(self, now_ns: int, take: Callable[[], object] | None = None) -> int:
        """Run the ticks due at ``now_ns`` (each emits its messages); returns how many ran.
        ``take``: called before every tick of a catch-up batch after the first, to take the
        commands received meanwhile (the caller took them before this call). Never raises:
        an error inside a tick holds the model with a fault."""
        if self.paused or self.fault is not None or now_ns == 0:
            return 0  # 0: sim time before the first /clock; the schedule starts with it
        try:
            return self._run_due(now_ns, take)
        except Exception as exc:
            self.fault = f"internal error in a tick: {exc!r}; model held until ~/reset"
            return 0

    def _run_due(self, now_ns: int, take: Callable[[], object] | None) -> int:
        p = self.pacer
        if self._clock_changed:
            self._clock_changed = False
            p.start_ns = None
            for c in (self.u_cmd, self.f_cmd):
                c.last_ns = None if c.last_ns is None else now_ns
        if self.own_clock is not None and p.start_ns is not None:
            # the device is its own time source: when it falls behind it slows its clock
            # (the achieved real-time factor drops) instead of dropping ticks and jumping
            ahead = min(p.max_catch_up * p.period_ns, p.max_lag * 1e9)
            limit = int(p.start_ns + p.slots * p.period_ns + ahead)
            if now_ns > limit:
                self.own_clock.hold(limit)
                now_ns = limit
        n = p.plan(now_ns)
        first = p.slots - n  # schedule slot before the first tick of this batch
        for i in range(n):
            if i and take is not None:
                take()
            if self.stopping or not self._step(now_ns, first + i + 1):
                return i
        return n

    def _step(self, now_ns: int, slot: int) -> bool:
        """One tick ending at schedule ``slot``; False on divergence.

        The applied inputs (and ``/clock``) go out as the tick takes them, before the step;
        the state after it. Both carry the tick's stamp: its ``/clock`` instant when the
        device is the time source, else the pacing clock as the tick starts."""
        st = self.stepper
        inputs = self._inputs
        if self.loop is not None:  # U from the position the previous tick published
            self.u_cmd.accept(self.loop.update(st.t, st.x[0]), now_ns)
        inputs[0] = self.u_cmd.current(now_ns)
        if self._n_in > 1:
            inputs[1] = self.f_cmd.current(now_ns)
        if self.own_clock is not None:
            p = self.pacer
            t = int(p.start_ns + slot * p.period_ns)
        else:
            t = self.now()
        out = self._messages
        self._emit_head(t, out.head_topics, out.head(t, inputs))
        np.copyto(self._last_good, st.x)
        err = st.advance_held(self._substeps, inputs)
        if err is not None:
            self._hold(err)
            return False
        self.ticks += 1
        self.total_ticks += 1
        if self.ticks % RANGE_EVERY == 0:
            self.check_ranges()
        if self.ticks % self._publish_every == 0:
            self._emit(t, out.state_topics, out.state(t, st.x, inputs))
        return True

    def _hold(self, err: DivergenceError) -> None:
        x = self.stepper.x
        if not np.all(np.isfinite(x)):
            np.copyto(x, self._last_good)
        self.fault = (
            f"model diverged at t = {err.t:.6g} s: {err.state} is not finite; "
            "model held at the last finite state until ~/reset"
        )

    def check_ranges(self) -> str | None:
        """The state against the model's physical ranges (:mod:`~fuzzy_hdc_ros.models.state_ranges`,
        with the inputs the last tick applied); the first violation is kept as
        ``range_fault`` until the next reset, each one counted."""
        st = self.stepper
        inputs = np.abs(self._inputs)
        try:
            why, self._v_peak = range_fault(
                self.model, self.cfg.params, st.x, inputs, st.t, self._v_peak
            )
        except Exception as exc:  # the check never stops the model; it says it failed
            why = f"the range check failed: {exc!r}"
        if why is not None:
            self.range_faults += 1
            if self.range_fault is None:
                self.range_fault = f"state outside its physical range: {why}"
        return why

    def wait_s(self, now_ns: int) -> float:
        """Steady seconds from ``now_ns`` until the next tick is due (at most POLL_S)."""
        p = self.pacer
        if self.paused or self.fault is not None or p.start_ns is None:
            return min(self.cfg.period, POLL_S)
        rem = (p.start_ns + (p.slots + 1) * p.period_ns - now_ns) * 1e-9
        if self.own_clock is not None:
            rem = self.own_clock.wall_s(rem)
        return min(max(rem, 0.0), POLL_S)

    # ------------------------------------------------------------------ parameters
    def set_parameters(self, changes: Mapping[str, Any]) -> Change:
        """Accept ``changes`` when the whole set they give is valid (:mod:`.settings`): the
        live ones apply now (the stepper goes on with the same state, time and branch
        counts), the others at the next reset."""
        if not changes:
            return Change(True)
        change, proposal = self.settings.propose(changes)
        if proposal is None:
            return change
        what = ", ".join(f"{k} = {v!r}" for k, v in changes.items())
        try:
            if proposal.now is not None:
                trial(proposal.now, self.stepper, self._inputs, f"{what} rejected")
            if proposal.at_reset is not None:
                zeros = np.zeros(self._n_in)
                trial(proposal.at_reset, None, zeros, f"{what} rejected for the next reset")
        except InvalidInputError as exc:
            return Change(False, str(exc))
        cfg = self.settings.commit(proposal)
        if cfg is not None:
            self._apply_live(cfg)
        self._announce("parameters")
        return change

    def _apply_live(self, cfg: configs.Config) -> None:
        old = self.cfg
        self.settings.cfg = cfg
        self.stepper = cfg.continue_stepper(self.stepper)
        self._messages.configure(cfg)
        v = cfg.values
        self.u_cmd.limit, self.u_cmd.timeout = v["max_valve_voltage"], v["command_timeout"]
        self.f_cmd.limit = v["max_disturbance_force"]
        self.pacer.max_catch_up, self.pacer.max_lag = v["max_catch_up_ticks"], v["max_lag"]
        if self.loop is not None:
            self.loop.configure(control_loop.device_settings(v))
        rate = v["real_time_factor"]
        if self.own_clock is not None and rate != old.values["real_time_factor"]:
            self.own_clock.set_rate(rate)

    # ------------------------------------------------------------------ health
    def health(self, recorder: Recorder | None = None) -> Health:
        """The diagnostics of the window since the previous call."""
        now = self._steady()
        w, p = self._window, self.pacer
        u, f = self.u_cmd, self.f_cmd
        rejected = u.rejected + f.rejected
        malformed = u.malformed + f.malformed
        d_ticks, d_late = p.ticks - w.ticks, p.late - w.late
        rate = d_ticks / max((now - w.t_ns) * 1e-9, 1e-9)
        new_rejects, new_malformed = rejected - w.rejected, malformed - w.malformed
        self._window = Window(now, p.ticks, p.late, rejected, malformed)
        rec_err = recorder.failure() if recorder is not None else None
        self.check_ranges()
        st, x = self.stepper, self.stepper.x
        timed_out = u.timed_out or u.last_ns is None
        values: dict[str, Any] = {
            "model": self.model.name,
            "model_time_s": st.t,
            "ticks": self.ticks,
            "tick_rate_hz": rate,
            "target_rate_hz": 1.0 / self.cfg.period,
            "substeps_per_tick": self._substeps,
            "late_ticks": p.late,
            "late_ticks_window": d_late,
            "dropped_ticks": p.dropped,
            "lag_s": p.lag_s,
            "paused": self.paused,
            "fault": self.fault or "",
            "range_fault": self.range_fault or "",
            "range_faults": self.range_faults,
            "applied_valve_voltage": float(self._inputs[0]),
            "command_timed_out": timed_out,
            "command_timeouts": u.timeouts,
            "commands_received": u.received + f.received,
            "rejected_commands": rejected,
            "malformed_commands": malformed,
            "clamped_commands": u.clamped + f.clamped,
            "choice": self.cfg.rule.name,
            "alpha_levels": self.cfg.k,
            "pending_reset": ",".join(sorted(self.settings.pending())),
        }
        extension = self.capacity is not None
        values["solution"] = "extension" if extension else "gh"
        for i, s in enumerate(self.model.state_names):
            if not extension:
                c = st.counts[i]
                values[f"branch_i_{s}"] = int(c[0])
                values[f"branch_ii_{s}"] = int(c[1])
                values[f"branch_ii_missing_{s}"] = int(c[2])
            values[f"width_support_{s}"] = float(x[i, 0, 1] - x[i, 0, 0])
            values[f"width_core_{s}"] = float(x[i, -1, 1] - x[i, -1, 0])
        if extension:
            values.update(self._extension_values())
        if self.loop is not None:
            values.update(self.loop.health_values())
        if recorder is not None:
            values.update(
                recording=recorder.path,
                recorded=recorder.written,
                dropped=recorder.dropped,
                recording_error=rec_err or "",
            )
        level, message = assess(
            self.fault or self.range_fault,
            self.paused,
            rec_err,
            d_late / max(d_ticks, 1),
            p.lag_s,
            self.cfg.period,
            new_rejects,
            timed_out,
            None if self.capacity is None or self.capacity.real_time else self.capacity.summary(),
            new_malformed,
        )
        return Health(level, message, values)
