"""The ROS-free device: commands, pacing, faults, parameters and health against fake clocks
(no rclpy, no ROS graph, no sleeps). Emitted messages are decoded with rosbags' CDR reader."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.device import POLL_S, Device
from fuzzy_hdc_ros.device.health import ERROR, OK, WARN
from fuzzy_hdc_ros.device.outputs import input_channels, output_channels
from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.solver.factory import make_stepper

DF = registry.get("dry_friction")
TS = get_typestore(Stores.ROS2_JAZZY)
#: 100 Hz ticks of 100 steps of 1e-4 s, K = 5
LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 5}
P = 10_000_000  # tick period, ns
T0 = 1_000 * 1_000_000_000
TYPES = {
    **{s: topics.MULTIARRAY for s in DF.state_names},
    topics.ALPHA_LEVELS: topics.MULTIARRAY,
    topics.MODEL_CONFIG: topics.STRING,
    topics.APPLIED_VALVE_VOLTAGE: topics.FLOAT64,
    topics.JOINT_STATES: topics.JOINT_STATE,
    topics.CLOCK: topics.CLOCK_TYPE,
}


class Clock:
    """A settable clock in integer nanoseconds."""

    def __init__(self, t: int = T0) -> None:
        self.t = t

    def __call__(self) -> int:
        return self.t


class Sink:
    """Collects what the device emits: (t, topic, decoded message) in order."""

    def __init__(self) -> None:
        self.got: list[tuple[int, str, object]] = []
        self.calls = 0

    def __call__(self, t_ns: int, names, msgs) -> None:
        self.calls += 1
        assert len(names) == len(msgs)
        for name, data in zip(names, msgs, strict=True):
            self.got.append((t_ns, name, TS.deserialize_cdr(data, TYPES[name])))

    def on(self, topic: str) -> list:
        return [m for _t, n, m in self.got if n == topic]

    def stamps(self, topic: str) -> list[int]:
        return [t for t, n, _m in self.got if n == topic]


def _device(clock: Clock | None = None, steady: Clock | None = None, **over) -> tuple:
    clock = clock or Clock()
    steady = steady or Clock(0)
    dev = Device(DF, {**LIGHT, **over}, clock=clock, steady=steady)
    sink = Sink()
    dev.start(sink)
    return dev, sink, clock, steady


def _run(dev: Device, clock: Clock, n: int) -> int:
    """Advance the clock one period at a time for n periods, ticking after each."""
    done = 0
    for _ in range(n):
        clock.t += P
        done += dev.tick(clock.t)
    return done


def test_start_emits_the_latched_levels_and_the_configuration():
    dev, sink, _clock, _steady = _device()
    assert [n for _t, n, _m in sink.got] == [topics.ALPHA_LEVELS, topics.MODEL_CONFIG]
    (alpha,) = sink.on(topics.ALPHA_LEVELS)
    np.testing.assert_allclose(alpha.data, np.linspace(0, 1, 5))
    desc = json.loads(sink.on(topics.MODEL_CONFIG)[0].data)
    assert desc["event"] == "start" and desc["tick"] == 0 and desc["pending_reset"] == []
    # the description rebuilds the same configuration
    again = configs.build(DF, all_specs(DF), desc["parameters"])
    np.testing.assert_array_equal(again.x0, dev.cfg.x0)
    assert desc["substeps_per_tick"] == 100 and desc["alpha_levels"] == 5


def test_ticks_follow_the_clock_and_advance_like_a_plain_stepper():
    dev, sink, clock, _steady = _device()
    assert dev.tick(clock.t) == 0  # the schedule starts at the first call
    assert _run(dev, clock, 3) == 3
    clock.t += 4 * P
    assert dev.tick(clock.t) == 4 and dev.pacer.late == 3  # catch-up: three of four late
    assert dev.ticks == dev.total_ticks == 7
    ref = make_stepper(DF, 5, "friction", 1e-4)
    for _ in range(7):
        ref.advance_held(100, [0.0])
    np.testing.assert_array_equal(dev.stepper.x, ref.x)
    assert dev.stepper.t == pytest.approx(7 * P * 1e-9)
    # every tick: the applied input, then the bounds and joint_states, stamped as it starts
    pos = sink.on("position")
    assert len(pos) == len(sink.on(topics.APPLIED_VALVE_VOLTAGE)) == 7
    np.testing.assert_array_equal(np.asarray(pos[-1].data), dev.stepper.x[0].ravel())
    # the clock as each tick starts: one per period, then the catch-up burst at one instant
    assert sink.stamps("position") == [T0 + P, T0 + 2 * P, T0 + 3 * P] + [T0 + 7 * P] * 4
    js = sink.on(topics.JOINT_STATES)[-1]
    core = dev.stepper.x[:2, -1]
    assert js.position[0] == pytest.approx(core[0].mean()) and js.name == ["piston"]
    assert js.velocity[0] == pytest.approx(core[1].mean())


def test_a_tick_publishes_its_input_before_its_step_and_a_batch_takes_new_commands():
    """The applied input goes out before the step (the state after it, same stamp); in a
    catch-up batch ``take`` runs before each tick after the first, so each applies the
    latest command, and the model advanced with exactly those inputs."""
    dev, sink, clock, _steady = _device()
    order = []
    inner = dev.stepper.advance_held

    def advance(n, values):
        order.append(("step", float(values[0])))
        return inner(n, values)

    dev.stepper.advance_held = advance
    emit = dev._emit  # the sink gets the heads too (no emit_head given)
    dev._emit = dev._emit_head = lambda t, names, msgs: (
        order.append(tuple(names)),
        emit(t, names, msgs),
    )
    dev.tick(clock.t)
    dev.command(topics.VALVE_VOLTAGE, 0.1, clock.t)
    news = iter([0.2, 0.3, 0.4])
    clock.t += 4 * P
    taken = []

    def take():
        taken.append(clock.t)
        dev.command(topics.VALVE_VOLTAGE, next(news), clock.t)

    assert dev.tick(clock.t, take) == 4 and len(taken) == 3
    assert [m.data for m in sink.on(topics.APPLIED_VALVE_VOLTAGE)] == [0.1, 0.2, 0.3, 0.4]
    head, state = (topics.APPLIED_VALVE_VOLTAGE,), (*DF.state_names, topics.JOINT_STATES)
    assert order[:3] == [head, ("step", 0.1), state] and order[-3:] == [head, ("step", 0.4), state]
    assert set(sink.stamps(topics.APPLIED_VALVE_VOLTAGE)) == set(sink.stamps("position"))
    ref = make_stepper(DF, 5, "friction", 1e-4)
    for u in (0.1, 0.2, 0.3, 0.4):
        ref.advance_held(100, [u])
    np.testing.assert_array_equal(inner.__self__.x, ref.x)


def test_stopping_ends_a_catch_up_batch_after_the_current_tick():
    """A shutdown does not wait for a whole catch-up batch (with the attainable set one tick
    can take a large part of a second): the owner sets ``stopping`` from another thread and
    the batch ends after the tick that is running."""
    dev, sink, clock, _steady = _device()
    dev.tick(clock.t)
    inner = dev._step
    calls = []

    def step_then_stop(now_ns, slot):  # the owner's thread sets the flag during tick 2
        calls.append(slot)
        if len(calls) == 2:
            dev.stopping = True
        return inner(now_ns, slot)

    dev._step = step_then_stop
    clock.t += 10 * P
    assert dev.tick(clock.t) == 2 and dev.total_ticks == 2
    assert len(sink.on("position")) == 2


def test_publish_every_thins_the_state_messages_not_the_inputs():
    dev, sink, clock, _steady = _device(publish_every=3)
    dev.tick(clock.t)
    _run(dev, clock, 7)
    assert len(sink.on(topics.APPLIED_VALVE_VOLTAGE)) == 7
    assert len(sink.on("position")) == len(sink.on(topics.JOINT_STATES)) == 2  # ticks 3, 6


def test_commands_are_held_clamped_rejected_and_time_out():
    dev, sink, clock, _steady = _device(command_timeout=0.3, max_valve_voltage=0.8)
    dev.tick(clock.t)
    assert dev.command(topics.VALVE_VOLTAGE, 0.5, clock.t)
    _run(dev, clock, 2)
    assert not dev.command(topics.VALVE_VOLTAGE, math.nan, clock.t)
    assert not dev.command(topics.VALVE_VOLTAGE, "x", clock.t)
    _run(dev, clock, 2)
    assert [m.data for m in sink.on(topics.APPLIED_VALVE_VOLTAGE)] == [0.5] * 4  # NaN ignored
    assert dev.command(topics.VALVE_VOLTAGE, -5.0, clock.t)
    _run(dev, clock, 1)
    assert sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == -0.8
    assert (dev.u_cmd.received, dev.u_cmd.rejected, dev.u_cmd.clamped) == (4, 2, 1)
    _run(dev, clock, 28)  # 0.29 s after the last command: still held
    assert sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == -0.8 and dev.u_cmd.timeouts == 0
    _run(dev, clock, 2)  # 0.31 s
    assert sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == 0.0 and dev.u_cmd.timeouts == 1
    assert dev.health().values["command_timed_out"] is True


def test_the_default_timeout_holds_a_command_repeated_at_1_hz():
    # ros2 topic pub without -r republishes once a second: no tick may fall back to U = 0
    dev, sink, clock, _steady = _device()
    assert dev.cfg.values["command_timeout"] == 1.5
    dev.tick(clock.t)
    for _ in range(3):
        assert dev.command(topics.VALVE_VOLTAGE, 0.5, clock.t)
        _run(dev, clock, 100)  # 1 s at 100 Hz
    applied = [m.data for m in sink.on(topics.APPLIED_VALVE_VOLTAGE)]
    assert applied == [0.5] * 300 and dev.u_cmd.timeouts == 0
    # the commander stops: U holds until 1.5 s after the last command, then falls to 0
    _run(dev, clock, 49)  # 1.49 s after it
    assert sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == 0.5 and dev.u_cmd.timeouts == 0
    _run(dev, clock, 2)  # 1.51 s
    assert sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == 0.0 and dev.u_cmd.timeouts == 1


def test_live_change_keeps_the_run_reset_change_waits():
    dev, sink, clock, _steady = _device()
    dev.tick(clock.t)
    _run(dev, clock, 5)
    x, t, counts = dev.stepper.x.copy(), dev.stepper.t, dev.stepper.counts.copy()
    ch = dev.set_parameters({"eps": 2e-4, "alpha_levels": 7})
    assert ch.ok and ch.live == ("eps",) and ch.later == ("alpha_levels",)
    assert dev.cfg.params.eps == 2e-4 and dev.cfg.k == 5  # eps now, K at the reset
    np.testing.assert_array_equal(dev.stepper.x, x)
    assert dev.stepper.t == t and (dev.stepper.counts == counts).all()
    desc = json.loads(sink.on(topics.MODEL_CONFIG)[-1].data)
    assert desc["event"] == "parameters" and desc["pending_reset"] == ["alpha_levels"]
    assert desc["tick"] == 5 and desc["parameters"]["eps"] == 2e-4
    assert dev.health().values["pending_reset"] == "alpha_levels"
    ok, msg = dev.reset()
    assert ok and msg == "reset to the initial state; applied alpha_levels"
    assert dev.cfg.k == 7 and dev.stepper.x.shape == (2, 7, 2) and dev.ticks == 0
    assert dev.stepper.t == 0.0 and dev.total_ticks == 5
    assert len(sink.on(topics.ALPHA_LEVELS)[-1].data) == 7
    assert json.loads(sink.on(topics.MODEL_CONFIG)[-1].data)["event"] == "reset"


def test_a_change_is_checked_against_the_whole_set():
    dev, sink, _clock, _steady = _device()
    n = sink.calls
    for changes, word in (
        ({"rate_hz": 300.0}, "integer"),  # 1/(300 * 1e-4) substeps per tick
        ({"delta": 1.5}, "delta"),
        ({"eps": math.nan}, "eps"),
        ({"initial_velocity": [1.0, 0.0, 2.0, 3.0]}, "trapezoid"),
        ({"nope": 1.0}, "unknown"),
        ({"record_path": "/tmp/x.mcap"}, "read-only"),
        ({"alpha_levels": 1.5}, "alpha_levels"),
    ):
        ch = dev.set_parameters(changes)
        assert not ch.ok and word in ch.reason, (changes, ch.reason)
        assert "\n" not in ch.reason
    assert sink.calls == n  # nothing announced
    # valid alone, invalid with what already waits for the reset
    assert dev.set_parameters({"dt": 2.5e-4}).ok  # 40 substeps at 100 Hz
    ch = dev.set_parameters({"rate_hz": 5000.0})  # 2 at dt 1e-4, but 0.8 at 2.5e-4
    assert not ch.ok and "integer" in ch.reason
    assert dev.settings.values["rate_hz"] == 100.0 and dev.settings.pending() == {"dt"}


def test_divergence_holds_the_last_finite_state_until_reset():
    # explicit Euler of v' = -a v with a dt = 100: the velocity grows 99-fold per step. The
    # trial tick refuses such a configuration, so the run is given a stepper built from it
    dev, sink, clock, _steady = _device(choice="hukuhara")
    bad = configs.build(DF, all_specs(DF), {**dev.cfg.values, "a": 1e6})
    dev.stepper = bad.make_stepper()
    dev.tick(clock.t)
    assert _run(dev, clock, 3) == 1
    assert dev.fault is not None and "velocity is not finite" in dev.fault
    assert np.all(np.isfinite(dev.stepper.x))
    x, n = dev.stepper.x.copy(), sink.calls
    assert _run(dev, clock, 5) == 0 and sink.calls == n  # nothing runs, nothing published
    np.testing.assert_array_equal(dev.stepper.x, x)
    h = dev.health()
    assert h.level == ERROR and h.message == dev.fault and h.values["fault"] == dev.fault
    assert dev.reset()[0] and dev.fault is None
    assert dev.tick(clock.t) == 0 and _run(dev, clock, 1) == 1


def test_a_non_finite_state_is_replaced_by_the_state_before_the_tick(monkeypatch):
    dev, _sink, clock, _steady = _device()
    dev.tick(clock.t)
    _run(dev, clock, 2)
    before = dev.stepper.x.copy()
    st = dev.stepper

    def diverge(n, values):
        st.x[1, 0, 0] = math.nan
        return DivergenceError(st.t, "velocity")

    monkeypatch.setattr(st, "advance_held", diverge)
    assert _run(dev, clock, 1) == 0 and "velocity" in dev.fault
    np.testing.assert_array_equal(dev.stepper.x, before)


def test_an_error_inside_a_tick_is_a_fault_not_an_exception(monkeypatch):
    dev, _sink, clock, _steady = _device()
    dev.tick(clock.t)

    def broken(n, values):
        raise RuntimeError("boom")

    monkeypatch.setattr(dev.stepper, "advance_held", broken)
    assert _run(dev, clock, 1) == 0
    assert dev.fault.startswith("internal error in a tick: RuntimeError('boom')")


def test_pacing_drops_a_long_backlog_and_pause_resumes_without_a_burst():
    dev, sink, clock, _steady = _device(max_catch_up_ticks=5, max_lag=0.1)
    dev.tick(clock.t)
    clock.t += 30 * P  # 0.3 s behind: more than max_lag
    assert dev.tick(clock.t) == 1 and dev.pacer.dropped == 29
    clock.t += 8 * P  # 0.08 s: within max_lag, five now (late), three later
    assert dev.tick(clock.t) == 5 and dev.pacer.lag_s == pytest.approx(0.03)
    assert dev.tick(clock.t) == 3 and dev.pacer.late == 4 + 2
    assert dev.stepper.t == pytest.approx(9 * P * 1e-9)  # dropped ticks do not advance it
    assert dev.wait_s(clock.t) == pytest.approx(P * 1e-9)
    clock.t += P // 2
    assert dev.wait_s(clock.t) == pytest.approx(P * 0.5e-9)
    assert dev.pause(True).startswith("paused at model time")
    assert dev.wait_s(clock.t) == min(P * 1e-9, POLL_S)
    n = sink.calls
    clock.t += 100 * P
    assert dev.tick(clock.t) == 0 and sink.calls == n
    dev.health()  # the window of the late ticks above
    assert dev.pause(True) == "paused" and dev.health().message == "paused"
    assert dev.pause(False).startswith("resumed")
    assert dev.tick(clock.t) == 0 and _run(dev, clock, 1) == 1  # re-based: no burst
    assert dev.pacer.dropped == 29


def test_sim_time_waits_for_the_clock_and_a_clock_switch_rebases():
    clock = Clock(0)
    dev, sink, _c, _s = _device(clock=clock)
    assert dev.tick(0) == 0 and dev.pacer.start_ns is None  # no /clock yet
    clock.t = T0
    dev.tick(clock.t)
    dev.command(topics.VALVE_VOLTAGE, 0.4, clock.t)
    assert _run(dev, clock, 2) == 2
    dev.clock_changed()  # e.g. use_sim_time switched: the new clock is far ahead
    clock.t = 5 * T0
    assert dev.tick(clock.t) == 0 and dev.pacer.dropped == 0
    assert dev.u_cmd.last_ns == clock.t  # the command timeout restarts on the new clock
    assert _run(dev, clock, 1) == 1 and sink.on(topics.APPLIED_VALVE_VOLTAGE)[-1].data == 0.4


def test_own_clock_stamps_every_tick_with_its_clock_and_slows_when_behind():
    steady = Clock(0)
    dev, sink, _c, _s = _device(steady=steady, publish_clock=True, real_time_factor=5.0)
    assert dev.now() == 0
    steady.t = 2 * P  # 2 periods of steady time: 10 of model time
    dev.tick(dev.now())
    steady.t += 2 * P
    assert dev.tick(dev.now()) == 10
    stamps = [m.clock.sec * 10**9 + m.clock.nanosec for m in sink.on(topics.CLOCK)]
    assert stamps == [10 * P + j * P for j in range(1, 11)]
    assert sink.stamps("position") == stamps  # stamped with their tick's /clock
    assert sink.got[2][1] == topics.CLOCK  # /clock first in a tick
    assert dev.wait_s(dev.now()) == pytest.approx(P * 1e-9 / 5)
    steady.t += 10**10  # 10 s steady: 50 s of model time due
    assert dev.tick(dev.now()) == 20  # max_catch_up_ticks, nothing dropped
    assert dev.pacer.dropped == 0 and dev.now() == 10 * P + 30 * P  # the clock was held
    assert dev.set_parameters({"real_time_factor": 2.0}).ok
    t = dev.now()
    steady.t += P
    assert dev.now() == t + 2 * P and dev.own_clock.rate == 2.0


def test_health_reports_the_window():
    steady = Clock(0)
    dev, _sink, clock, _s = _device(steady=steady, command_timeout=0.0)
    dev.tick(clock.t)
    _run(dev, clock, 4)
    clock.t += 3 * P
    dev.tick(clock.t)  # two late
    dev.command(topics.VALVE_VOLTAGE, math.inf, clock.t)
    steady.t = 2 * 10**9
    h = dev.health()
    v = h.values
    assert v["tick_rate_hz"] == pytest.approx(7 / 2.0) and v["target_rate_hz"] == 100.0
    assert v["late_ticks"] == v["late_ticks_window"] == 2 and v["rejected_commands"] == 1
    assert h.level == WARN and "28.6 % late ticks" in h.message
    assert "1 non-finite command(s) rejected" in h.message
    for i, s in enumerate(DF.state_names):
        assert v[f"branch_i_{s}"] + v[f"branch_ii_{s}"] == dev.stepper.step_index
        assert v[f"branch_i_{s}"] == dev.stepper.counts[i, 0]
        x = dev.stepper.x[i]
        assert v[f"width_support_{s}"] == x[0, 1] - x[0, 0]
        assert v[f"width_core_{s}"] == x[-1, 1] - x[-1, 0]
    assert v["model_time_s"] == dev.stepper.t and "recording" not in v
    _run(dev, clock, 10)
    steady.t += 10**9
    h = dev.health()  # a quiet window
    assert h.level == OK and h.message == "running (no command: U = 0)"
    assert h.values["late_ticks_window"] == 0 and h.values["tick_rate_hz"] == pytest.approx(10)
    dev.command(topics.VALVE_VOLTAGE, 0.2, clock.t)
    assert dev.health().message == "running"
    dev.reset()
    _run(dev, clock, 2)
    steady.t += 10**9
    # one tick (the first call re-bases the new schedule), counted from the reset
    assert dev.health().values["tick_rate_hz"] == pytest.approx(1.0)


def test_invalid_start_configuration_is_rejected_with_the_reason():
    with pytest.raises(InvalidInputError, match="integer"):
        Device(DF, {**LIGHT, "rate_hz": 300.0})


def test_channels_name_the_topics_of_each_model():
    hdc = registry.get("hdc")
    assert [c.topic for c in input_channels(DF)] == [topics.VALVE_VOLTAGE]
    assert [c.topic for c in input_channels(hdc)] == [
        topics.VALVE_VOLTAGE,
        topics.DISTURBANCE_FORCE,
    ]
    df = {c.topic: c for c in output_channels(DF, publish_clock=False)}
    assert set(df) == {
        "position",
        "velocity",
        topics.ALPHA_LEVELS,
        topics.MODEL_CONFIG,
        topics.APPLIED_VALVE_VOLTAGE,
        topics.JOINT_STATES,
        topics.DIAGNOSTICS,
    }
    assert df[topics.ALPHA_LEVELS].latched and not df["position"].latched
    names = {c.topic for c in output_channels(hdc, publish_clock=True)}
    assert {"pressure_a", "pressure_b", topics.APPLIED_DISTURBANCE_FORCE, topics.CLOCK} <= names
