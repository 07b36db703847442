"""The position control loop without ROS: feedback, setpoint, delay, the offline closed loop
against the device's in-tick controller, and the closed loop against the first-order
prediction of docs/CONTROL.md (valve velocity gain from the cylinder's equations)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_reference import predicted_settling as _predicted_settling
from control_reference import steady_speeds as _kv

from fuzzy_hdc_ros.device import control_loop as cl
from fuzzy_hdc_ros.device.commands import CommandInput
from fuzzy_hdc_ros.device.control_loop import Setpoint
from fuzzy_hdc_ros.device.control_spec import DEVICE_PREFIX, device_specs
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams
from fuzzy_hdc_ros.offline import closed_loop
from fuzzy_hdc_ros.solver.factory import make_stepper

HDC = registry.get("hdc")
P = DEVICE_PREFIX


def _values(**over):
    vals = {s.name: s.default for s in device_specs()}
    vals["max_valve_voltage"] = 1.0
    vals.update({(k if k.startswith(P) else P + k): v for k, v in over.items()})
    return vals


def _loop(period=1e-3, lo=-math.inf, hi=math.inf, **over) -> cl.ControlLoop:
    return cl.ControlLoop(cl.device_settings(_values(**over)), period, lo, hi)


def test_feedback_core_midpoint_and_bounds_of_a_cut():
    cuts = np.array([[0.0, 4.0], [1.0, 3.0], [1.5, 2.5]])  # K = 3: levels 0, 0.5, 1
    assert cl.Feedback().measure(cuts) == 2.0
    assert cl.Feedback("lower", 0.5).measure(cuts) == 1.0
    assert cl.Feedback("upper", 0.0).measure(cuts) == 4.0
    assert cl.Feedback("lower", 0.25).measure(cuts) == pytest.approx(0.5)  # half-way 0 .. 1
    assert cl.Feedback("upper", 0.75).measure(cuts) == pytest.approx(2.75)
    for bad in (("middle", 1.0), ("lower", 1.5), ("upper", math.nan)):
        with pytest.raises(InvalidInputError):
            cl.Feedback(*bad)


def test_setpoint_profile_topic_clamp_and_reset():
    loop = _loop(lo=0.0, hi=0.2, setpoint="step:0.5,0.15,0.1")
    cuts = np.full((2, 2), 0.1)
    assert loop.update(0.0, cuts) == 0.0 and loop.r == 0.1  # before the step: e = 0
    loop.update(0.6, cuts)
    assert loop.r == 0.15
    assert loop.setpoint.accept(0.5) and loop.setpoint.clamped == 1
    loop.update(0.7, cuts)
    assert loop.r == 0.2  # the received value wins, clamped to the stroke
    assert not loop.setpoint.accept(math.nan) and loop.setpoint.rejected == 1
    loop.reset()
    loop.update(0.0, cuts)
    assert loop.r == 0.1  # the profile again


def test_no_setpoint_means_the_valve_stays_closed():
    loop = _loop(ki=100.0)
    cuts = np.full((2, 2), 0.1)
    for t in range(10):
        assert loop.update(t * 1e-3, cuts) == 0.0
    assert loop.idle and loop.controller.integral == 0.0
    loop.setpoint.accept(0.12)
    assert loop.update(0.01, cuts) == pytest.approx(40.0 * 0.02 + 100.0 * 1e-3 * 0.02)


def test_output_delay_shifts_the_sequence_by_whole_ticks():
    plain, late = _loop(setpoint="sine:0.02,5,0.1"), _loop(setpoint="sine:0.02,5,0.1")
    late.configure(cl.LoopSettings(**{**late.cfg.__dict__, "delay_ticks": 3}))
    ys = 0.1 + 0.01 * np.sin(np.arange(50) * 0.3)
    a = [plain.update(i * 1e-3, np.full((2, 2), y)) for i, y in enumerate(ys)]
    b = [late.update(i * 1e-3, np.full((2, 2), y)) for i, y in enumerate(ys)]
    assert b[:3] == [0.0, 0.0, 0.0] and b[3:] == a[:-3]


def test_bad_loop_parameters_are_rejected_with_the_reason():
    with pytest.raises(InvalidInputError, match="setpoint"):
        cl.device_settings(_values(setpoint="ramp:1"))
    with pytest.raises(InvalidInputError, match="max_valve_voltage"):
        cl.device_settings({**_values(), "max_valve_voltage": 0.0})


# ---------------------------------------------------------------------- the closed loop
def _device_positions(values: dict, ticks: int) -> tuple[np.ndarray, list[float]]:
    """Run a Device with ``values`` on a fake clock; the position cuts it emitted per tick
    (decoded) and the applied U."""
    from fuzzy_hdc_ros.interface.wire import decode_bounds

    clock = [10**12]
    got, us = [], []

    def emit(t, names, msgs):
        for n, m in zip(names, msgs, strict=True):
            if n == topics.POSITION:
                got.append(decode_bounds(m).copy())
            elif n == topics.APPLIED_VALVE_VOLTAGE:
                us.append(float(np.frombuffer(m[4:12])[0]))

    dev = Device(HDC, values, clock=lambda: clock[0])
    dev.start(emit)
    dev.tick(clock[0])
    period = round(1e9 / values["rate_hz"])
    for _ in range(ticks):
        clock[0] += period
        dev.tick(clock[0])
    assert dev.ticks == ticks and dev.fault is None
    return np.array(got), us


def test_offline_closed_loop_equals_the_devices_in_tick_controller():
    """The same ticks through Device (what hdc_node runs with controller:=pid) and through
    offline.closed_loop.run on a stepper built by the factory: equal bit for bit."""
    vals = {
        "model": "hdc",
        "rate_hz": 500.0,
        "alpha_levels": 3,
        "controller": "pid",
        "max_valve_voltage": 0.8,
        "initial_position": [0.095, 0.1, 0.1, 0.105],
        **{
            P + "kp": 30.0,
            P + "ki": 20.0,
            P + "kd": 0.05,
            P + "feedback": "lower",
            P + "feedback_level": 0.3,
            P + "setpoint": "sine:0.05,4,0.1",
            P + "delay_ticks": 1,
        },
    }
    pos, us = _device_positions(vals, 200)
    st = make_stepper(HDC, 3, None, 1e-5, "semi-implicit", initial={"position": vals[
        "initial_position"]})  # fmt: skip
    loop = cl.ControlLoop(cl.device_settings({**_values(), **vals}), 2e-3, 0.0, 0.2)
    run = closed_loop.run(st, loop, 200, 0.4, u_limit=0.8)
    assert run.solution.x.shape[0] == 201
    np.testing.assert_array_equal(run.solution.x[1:, 0], pos)
    np.testing.assert_array_equal(run.u[1:], us)
    assert np.max(np.abs(us)) == 0.8  # the amplitude needs the full valve: saturated


def _settling_time(t: np.ndarray, y: np.ndarray, r: float, band: float) -> float:
    outside = np.nonzero(np.abs(y - r) > band)[0]
    return float(t[outside[-1] + 1]) if outside.size else float(t[0])


@pytest.mark.parametrize("target", [0.15, 0.05, 0.11])
def test_setpoint_step_settles_within_two_percent_of_the_stroke_as_predicted(target):
    """Default gains, 1 kHz, K = 3: the step from mid-stroke enters and stays in the 2 %
    band (4 mm) at the time of the first-order prediction (within 10 %)."""
    from fuzzy_hdc_ros.device.control_spec import KP

    p = HdcParams()
    band = 0.02 * p.stroke
    st = make_stepper(HDC, 3, None, 1e-5, "semi-implicit")
    loop = cl.ControlLoop(cl.device_settings(_values(setpoint=f"step:0.05,{target},0.1")), 1e-3)
    run = closed_loop.run(st, loop, 100, 0.5)
    sol = run.solution
    t_settle = _settling_time(sol.t, sol.core_mid("position"), target, band) - 0.05
    kv_ext, kv_ret = _kv(p)
    step = target - 0.1
    pred = _predicted_settling(step, KP, kv_ext if step > 0 else kv_ret, band)
    assert t_settle == pytest.approx(pred, rel=0.1)
    assert abs(sol.core_mid("position")[-1] - target) < 1e-3


def _approach(control, ticks=1000):
    """The cylinder from 0.02 m under ``control(y) -> U`` at 1 kHz: core midpoints and U."""
    st = make_stepper(HDC, 3, None, 1e-5, "semi-implicit", initial={"position": 0.02})
    ys, us = [], []
    for _ in range(ticks):
        u = control(st.x[0])
        assert st.advance_held(100, [u, 0.0]) is None
        ys.append(0.5 * (st.x[0, -1, 0] + st.x[0, -1, 1]))
        us.append(u)
    return np.array(ys), np.array(us)


def test_saturation_and_anti_windup_in_the_closed_loop():
    """A 160 mm step with a strong integral (kp 40, ki 400): U sits exactly at +1 for the
    approach, nothing integrates while it does, and the overshoot is that of the linear PI.
    A naive PI (u = sat(kp e + ki sum e T), written here from its equation) winds up over the
    same approach and overshoots several times as far."""
    kp, ki, target = 40.0, 400.0, 0.18
    loop = cl.ControlLoop(cl.device_settings(_values(kp=kp, ki=ki)), 1e-3, 0.0, 0.2)
    loop.setpoint.accept(target)
    integrals = []

    def ours(cuts):
        u = loop.update(0.0, cuts)
        integrals.append(loop.controller.integral)
        return u

    ys, us = _approach(ours)
    sat = np.nonzero(us == 1.0)[0]
    assert sat.size > 150 and sat[-1] == sat.size - 1  # one saturated run from the start
    assert np.all(np.abs(us) <= 1.0)
    assert np.all(np.array(integrals)[: sat.size - 1] == 0.0)
    state = {"i": 0.0}

    def naive(cuts):
        e = target - 0.5 * (cuts[-1, 0] + cuts[-1, 1])
        state["i"] += ki * 1e-3 * e
        return float(np.clip(kp * e + state["i"], -1.0, 1.0))

    ys_n, _ = _approach(naive)
    over, over_n = ys.max() - target, ys_n.max() - target
    assert 0 < over < 0.006 and over_n > 3 * over
    assert abs(ys[-1] - target) < 5e-4


def test_stale_position_opens_the_loop():
    loop = _loop(ki=50.0, setpoint="const:0.12")
    loop.controller.gains = cl.PidGains(40.0, 50.0, 0.0, 0.002, 1.0, 0.05)
    cuts = np.full((2, 2), 0.1)
    loop.update(0.0, cuts)
    held = loop.controller.integral
    assert loop.update(0.001, cuts, age=0.06) == 0.0 and loop.controller.stale
    assert loop.update(0.002, None) == 0.0 and loop.controller.integral == held


def test_simulate_cli_closed_loop_writes_the_loop(tmp_path):
    from fuzzy_hdc_ros.cli.main import main
    from fuzzy_hdc_ros.offline.output import read_csv

    out = tmp_path / "cl.csv"
    args = ["simulate", "--model", "hdc", "-K", "2", "--t-end", "0.3", "--controller",
            "pid:40", "--setpoint", "step:0.05,0.15", "--rate-hz", "1000", "-q", "-o",
            str(out)]  # fmt: skip
    assert main(args) == 0
    header, data = read_csv(out)
    y = 0.5 * (
        data[:, header.index("position_lower_1")] + data[:, header.index("position_upper_1")]
    )
    assert abs(y[-1] - 0.15) < 1e-3 and data[-1, 0] == pytest.approx(0.3)
    assert main([*args[:-2], "-o", str(out), "--feedback", "middle"]) == 2
    assert main([a for a in args if a not in ("--setpoint", "step:0.05,0.15")]) == 2


def test_device_controller_parameters_are_live_and_checked():
    """pid.* changes reach the running loop at once; a bad profile or a zero output limit is
    rejected with the reason and the loop keeps its settings; controller is restart-only."""
    dev = Device(HDC, {"model": "hdc", "alpha_levels": 2, "controller": "pid"})
    assert dev.loop is not None and dev.loop.setpoint.hi == pytest.approx(0.2)
    assert dev.set_parameters({P + "kp": 10.0, P + "setpoint": "const:0.12"}).ok
    assert dev.loop.controller.gains.kp == 10.0 and dev.loop.cfg.profile.text == "const:0.12"
    bad = dev.set_parameters({P + "setpoint": "ramp:1"})
    assert not bad.ok and "setpoint" in bad.reason
    assert not dev.set_parameters({"max_valve_voltage": 0.0}).ok
    assert not dev.set_parameters({"controller": "none"}).ok
    assert dev.loop.controller.gains.kp == 10.0 and dev.loop.controller.gains.u_max == 1.0
    assert dev.command(topics.POSITION_SETPOINT, 0.5, 0) and dev.loop.setpoint.value == 0.2
    assert not dev.command(topics.POSITION_SETPOINT, math.nan, 0)
    h = dev.health().values
    assert h["setpoints_clamped"] == 1 and h["setpoints_rejected"] == 1 and h["kp"] == 10.0
    assert Device(HDC, {"model": "hdc", "alpha_levels": 2}).loop is None


@pytest.mark.parametrize("make", [lambda: CommandInput(limit=1.0), Setpoint])
def test_commands_and_setpoints_count_what_they_refuse_alike(make):
    box = make()
    taken = [box.accept(v, 0) for v in (None, math.nan, -math.inf, "x", 0.25)]
    assert taken == [False, False, False, False, True]
    assert (box.received, box.malformed, box.rejected) == (5, 1, 3)
    assert box.value == 0.25
