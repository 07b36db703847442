"""``hdc_position_controller`` on a ROS graph with ``hdc_node`` (one executor, no launch):
a setpoint step settles as docs/CONTROL.md predicts, a stale position gives U = 0, pause,
reset, diagnostics and parameter checks.

The step runs in lock step: the device is paced by a ``/clock`` that this test advances by
one tick only after the controller's U for the last position has reached the device, so
each U acts in the next tick whatever the machine's load (the in-tick controller's timing,
docs/CONTROL.md), and the run can be compared with the offline closed loop exactly."""

from __future__ import annotations

import math
import random
import time
from typing import Any

import numpy as np
import pytest
from control_reference import predicted_settling as _predicted_settling
from control_reference import steady_speeds as _kv
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from fuzzy_hdc_ros.testing.graph import fresh_context, spin_for, spin_until

RATE = 200.0
#: lock step: the clock is published again after this long without progress (s)
CLOCK_AGAIN_S = 1.0
#: ... and a step fails after this long without progress (s)
STALL_S = 60.0
#: the bound of a whole lock-stepped run: this plus so much per tick (s)
LOCK_STEP_S, LOCK_STEP_PER_TICK_S = 60.0, 1.0


class Loop:
    """HdcNode and PositionControllerNode in namespace /t, a probe, one executor."""

    def __init__(self, device: dict[str, Any], controller: dict[str, Any]) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
        from fuzzy_hdc_ros.node.node import HdcNode

        self.ctx = fresh_context()

        def params(d):
            return [Parameter(k, value=v) for k, v in d.items()]

        self.device = HdcNode(context=self.ctx, namespace="/t", parameter_overrides=params(device))
        self.ctl = PositionControllerNode(
            context=self.ctx, namespace="/t", parameter_overrides=params(controller)
        )
        self.probe = rclpy.create_node(f"probe_{random.randrange(1 << 16)}", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        for n in (self.device, self.ctl, self.probe):
            self.ex.add_node(n)
        self.y: list[float] = []
        self.applied: list[float] = []
        self.commands: list[float] = []
        self.diags: list[Any] = []
        sub = self.probe.create_subscription
        sub(Float64MultiArray, "/t/position", self._on_position, 200)
        sub(Float64, "/t/applied_valve_voltage", lambda m: self.applied.append(m.data), 200)
        sub(Float64, "/t/valve_voltage", lambda m: self.commands.append(m.data), 200)
        sub(DiagnosticArray, "/diagnostics", self.diags.append, 50)
        self.setpoint = self.probe.create_publisher(Float64, "/t/position_setpoint", 10)

    def _on_position(self, m: Any) -> None:
        d = np.asarray(m.data).reshape(-1, 2)
        self.y.append(0.5 * (d[-1, 0] + d[-1, 1]))

    def spin_until(self, cond, limit: float = 30.0) -> bool:
        return spin_until(self.ex, cond, limit)

    def call(self, srv: type, name: str, request: Any) -> Any:
        client = self.probe.create_client(srv, name)
        assert self.spin_until(client.service_is_ready)
        fut = client.call_async(request)
        assert self.spin_until(fut.done)
        return fut.result()

    def lock_step(self, ticks: int) -> None:
        """Advance the device's /clock tick by tick; before each step wait until the tick
        ran, the controller took its position and the device received the U."""
        from rosgraph_msgs.msg import Clock

        pub = getattr(self, "_clock", None)
        dev = self.device.device
        if pub is None:
            pub = self._clock = self.probe.create_publisher(Clock, "/clock", 10)
            assert self.spin_until(
                lambda: (
                    pub.get_subscription_count() >= 1
                    and self.device.count_subscribers("/t/position") >= 2
                )  # controller, probe
            )
            self._t = 1_000 * 1_000_000_000
            self._publish_clock(self._t)  # the schedule starts here: no tick
            assert self.spin_until(lambda: self.device.get_clock().now().nanoseconds > 0)
            # ... once the tick thread has seen this instant: a pass that first reads the
            # clock after the next /clock starts the schedule there, a period later
            assert self.spin_until(lambda: dev.pacer.start_ns == self._t)
        period = round(dev.cfg.period * 1e9)
        end = time.monotonic() + LOCK_STEP_S + ticks * LOCK_STEP_PER_TICK_S
        for _ in range(ticks):
            k = dev.total_ticks + 1
            self._t += period
            self._publish_clock(self._t + 1000)  # a little past the slot: the tick is due
            self._wait_for_tick(k, end)

    def _wait_for_tick(self, k: int, end: float) -> None:
        """Spin until tick ``k`` ran, the controller took its position and the device got
        its U. rclpy's time source takes ``/clock`` best effort, so the clock is published
        again whenever nothing moved for CLOCK_AGAIN_S (the same instant: no second tick);
        the wait fails after STALL_S without progress, or at ``end``."""
        dev, ctl = self.device.device, self.ctl.controller

        def state() -> tuple[int, int, int]:
            return dev.total_ticks, ctl.positions, dev.u_cmd.received

        last, moved = state(), time.monotonic()
        again = moved
        while not (last[0] == k and last[1] == k and last[2] >= k):
            now = time.monotonic()
            assert now - moved < STALL_S and now < end, (*last, k)
            if now - again > CLOCK_AGAIN_S:
                self._publish_clock(self._t + 1000)
                again = now
            self.ex.spin_once(timeout_sec=0.02)
            got = state()
            if got != last:
                last, moved, again = got, time.monotonic(), time.monotonic()

    def _publish_clock(self, ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
        self._clock.publish(m)

    def ready(self) -> None:
        """Controller subscribed, period known, setpoint publisher matched."""
        assert self.spin_until(
            lambda: (
                self.ctl.controller.period is not None
                and self.ctl.controller.positions > 0
                and self.setpoint.get_subscription_count() >= 1
            )
        )

    def close(self) -> None:
        self.ex.shutdown(timeout_sec=1.0)
        self.device.close()
        for n in (self.device, self.ctl, self.probe):
            n.destroy_node()
        self.ctx.try_shutdown()


DEVICE = {"model": "hdc", "rate_hz": RATE, "alpha_levels": 3, "command_timeout": 0.5}


@pytest.fixture
def loop():
    g = Loop(DEVICE, {"stale_timeout": 0.1})
    yield g
    g.close()


def test_setpoint_step_settles_within_two_percent_of_the_stroke_as_predicted():
    """The device starts at rest at 0.1 m with a setpoint of 0.15 m: the position enters and
    stays in the 2 % band (4 mm) at the first-order prediction (within 10 %), and the run
    equals the offline closed loop (the same code at the same timing) exactly."""
    from fuzzy_hdc_ros.device import control_loop as cl
    from fuzzy_hdc_ros.device.control_spec import KP, device_specs
    from fuzzy_hdc_ros.models.hdc import HdcParams
    from fuzzy_hdc_ros.offline import closed_loop
    from fuzzy_hdc_ros.solver.factory import make_stepper

    loop = Loop({**DEVICE, "use_sim_time": True}, {"stale_timeout": 60.0})
    try:
        assert loop.spin_until(lambda: loop.ctl.controller.period is not None)
        loop.setpoint.publish(Float64(data=0.15))
        assert loop.spin_until(lambda: loop.ctl.controller.loop.setpoint.value == 0.15)
        t_pred = _predicted_settling(0.05, KP, _kv(HdcParams())[0], 0.004)
        n = int(2 * t_pred * RATE)
        loop.lock_step(n)
        assert loop.spin_until(lambda: len(loop.y) >= n)
        y = np.array(loop.y[:n])  # y[i]: at the end of tick i + 1
        health = loop.ctl.controller.health(time.monotonic_ns())
    finally:
        loop.close()
    outside = np.nonzero(np.abs(y - 0.15) > 0.004)[0]
    t_settle = (outside[-1] + 2) / RATE
    assert t_settle == pytest.approx(t_pred, rel=0.1)
    assert health.level == 0 and abs(health.values["tracking_error"]) < 2e-3
    # offline: the first tick has U = 0 (the controller has seen no position yet), then the
    # loop with every U acting in the next tick
    st = make_stepper("hdc", 3, None, 1e-5, "semi-implicit")
    assert st.advance_held(500, [0.0, 0.0]) is None
    vals = {**{s.name: s.default for s in device_specs()}, "max_valve_voltage": 1.0}
    offline = cl.ControlLoop(cl.device_settings(vals), st.dt * 500, 0.0, 0.2)
    offline.setpoint.accept(0.15)
    run = closed_loop.run(st, offline, 500, n / RATE)
    assert y[0] == 0.1
    np.testing.assert_array_equal(run.solution.core_mid("position")[1:], y[1:])


def test_stale_position_gives_u_zero_and_recovers(loop):
    loop.ready()
    loop.setpoint.publish(Float64(data=0.18))
    assert loop.spin_until(lambda: len(loop.commands) > 5 and loop.commands[-1] > 0.0)
    assert loop.call(SetBool, "/t/fuzzy_hdc/pause", SetBool.Request(data=True)).success
    assert loop.spin_until(lambda: loop.ctl.controller.stale_outputs >= 3)
    assert loop.commands[-1] == 0.0
    h = loop.ctl.controller.health(time.monotonic_ns())
    assert h.values["stale"] and h.level == 1 and "stale" in h.message
    loop.call(SetBool, "/t/fuzzy_hdc/pause", SetBool.Request(data=False))
    n = len(loop.commands)
    assert loop.spin_until(lambda: len(loop.commands) > n + 5 and loop.commands[-1] != 0.0)


def test_pause_reset_and_diagnostics_of_the_controller(loop):
    loop.ready()
    loop.setpoint.publish(Float64(data=0.12))
    assert loop.spin_until(lambda: len(loop.commands) > 3)
    r = loop.call(SetBool, "/t/hdc_position_controller/pause", SetBool.Request(data=True))
    assert r.success and loop.ctl.controller.paused
    assert loop.spin_until(lambda: loop.commands and loop.commands[-1] == 0.0)
    n = len(loop.commands)
    spin_for(loop.ex, 0.3)
    assert len(loop.commands) == n  # paused: no U per position
    loop.call(SetBool, "/t/hdc_position_controller/pause", SetBool.Request(data=False))
    r = loop.call(Trigger, "/t/hdc_position_controller/reset", Trigger.Request())
    assert r.success and loop.ctl.controller.loop.setpoint.value is None

    def names():
        return {st.name: st for m in loop.diags for st in m.status}

    want = "/t/hdc_position_controller: position controller"
    assert loop.spin_until(lambda: want in names() and "/t/fuzzy_hdc: fuzzy hdc" in names())
    st = names()[want]
    keys = {kv.key: kv.value for kv in st.values}
    assert st.hardware_id == "/t/hdc_position_controller"
    assert {"tracking_error", "tracking_error_rms_window", "setpoint", "kp"} <= set(keys)
    assert names()["/t/fuzzy_hdc: fuzzy hdc"].hardware_id == "fuzzy_hdc_ros/hdc/t/fuzzy_hdc"


def test_parameters_are_declared_with_ranges_and_checked(loop):
    from rclpy.parameter import Parameter

    ctl = loop.ctl
    d = ctl.describe_parameter("kp")
    assert d.floating_point_range[0].from_value == 0.0 and "gain" in d.description
    (bad,) = ctl.set_parameters([Parameter("kp", value=-1.0)])
    assert not bad.successful
    (bad,) = ctl.set_parameters([Parameter("setpoint", value="ramp:1")])
    assert not bad.successful and "setpoint" in bad.reason
    (ok,) = ctl.set_parameters([Parameter("kp", value=20.0)])
    assert ok.successful and ctl.controller.loop.controller.gains.kp == 20.0
    (ro,) = ctl.set_parameters([Parameter("diagnostics_period", value=2.0)])
    assert not ro.successful


def test_bad_start_configuration_exits_2_with_one_line(capfd):
    from fuzzy_hdc_ros.node.controller_main import run

    code = run(["hdc_position_controller", "--ros-args", "-p", "setpoint:=ramp:1"])
    err = capfd.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("hdc_position_controller: error:")
    assert math.isfinite(code)
