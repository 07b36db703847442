"""The test kit in this process (the ``hdc_device`` fixture of the ``fuzzy_hdc`` plugin and
its classes): the lock step against an offline closed loop, the history against what a
subscriber receives, commands, recording, two devices at two rates in one test, and the
kit's refusals."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "hdc_p_controller"
KP, SETPOINT = 20.0, 0.13


def p_controller(namespace: str, kp: float = KP, setpoint: float = SETPOINT):
    """The example package's controller node (examples/hdc_p_controller)."""
    from rclpy.parameter import Parameter

    if str(EXAMPLE) not in sys.path:
        sys.path.insert(0, str(EXAMPLE))
    from hdc_p_controller.controller import PController

    params = [Parameter("kp", value=kp), Parameter("setpoint", value=setpoint)]
    return PController(namespace=namespace, parameter_overrides=params)


def offline_closed_loop(stepper, ticks: int, substeps: int, every: int = 1) -> np.ndarray:
    """The position cuts (ticks, K, 2) of the P loop: before tick j (1, 2, ...) with j a
    multiple of ``every`` U is computed from tick j - 1's state and held; tick 1 has U = 0."""
    out, u, y = [], 0.0, None
    for j in range(1, ticks + 1):
        if j % every == 0 and y is not None:
            u = max(-1.0, min(1.0, KP * (SETPOINT - y)))
        assert stepper.advance_held(substeps, [u, 0.0]) is None
        b = stepper.x[0].copy()
        out.append(b)
        y = 0.5 * (b[-1, 0] + b[-1, 1])
    return np.array(out)


def test_a_controller_run_equals_the_offline_closed_loop_bit_for_bit(hdc_device):
    """Lock step: the command computed from tick j's state acts on tick j + 1, at every
    tick; the history is what a subscriber gets (cuts and joint_states stamps)."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    dev = hdc_device(params_file="config/hdc.yaml", alpha_levels=3, rate_hz=1000.0)
    assert dev.namespace.startswith("/test_a_controller_run_equals_the_offline")
    dev.add_node(p_controller(dev.namespace))
    probe = dev.add_node(rclpy.create_node("probe", namespace=dev.namespace))
    cuts, stamps = [], []
    probe.create_subscription(Float64MultiArray, "position", lambda m: cuts.append(m.data), 10)
    probe.create_subscription(
        JointState, "joint_states",
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), 10,
    )  # fmt: skip
    assert dev.advance(0.3) == 300 and dev.time == pytest.approx(0.3)
    h = dev.history("position")
    cfg = dev.device.cfg
    reference = offline_closed_loop(cfg.make_stepper(), 300, cfg.substeps)
    np.testing.assert_array_equal(h.bounds, reference)
    assert dev.device.u_cmd.received == 299  # one command per state, the last one not yet taken
    np.testing.assert_array_equal(np.array(cuts).reshape(-1, 3, 2), h.bounds)
    assert stamps == h.stamp_ns.tolist()
    assert np.all(np.diff(h.stamp_ns) == 1_000_000)
    np.testing.assert_allclose(h.t, np.arange(1, 301) * 1e-3, rtol=0, atol=1e-12)
    last = dev.state("position")
    assert last.t == h.t[-1] and last.cut(0.0) == tuple(h.bounds[-1, 0])
    assert last.core() == pytest.approx(h.core()[-1], abs=0) and list(last.levels) == [0, 0.5, 1]


class TimerController:
    """A P controller on a sim-time timer of 2 ms (two ticks at 1 kHz): when it fires it
    sends U from the latest position it holds (none before the first: no command)."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from std_msgs.msg import Float64, Float64MultiArray

        self.node = rclpy.create_node("timer_controller", namespace=namespace)
        self.y: float | None = None
        self.pub = self.node.create_publisher(Float64, "valve_voltage", 10)
        self.node.create_subscription(Float64MultiArray, "position", self._on_position, 10)
        self.node.create_timer(2e-3, self._on_timer)
        self._msg = Float64

    def _on_position(self, m) -> None:
        self.y = 0.5 * (m.data[-2] + m.data[-1])

    def _on_timer(self) -> None:
        if self.y is not None:
            self.pub.publish(self._msg(data=max(-1.0, min(1.0, KP * (SETPOINT - self.y)))))


def test_a_sim_time_timer_that_comes_due_at_a_tick_runs_before_it(hdc_device):
    """A timer due at tick j's instant (every second tick) runs before tick j: it sees tick
    j - 1's state and its U acts on ticks j and j + 1 (the offline loop, bit for bit)."""
    dev = hdc_device(params_file="config/hdc.yaml", alpha_levels=3, rate_hz=1000.0)
    ctl = TimerController(dev.namespace)
    dev.add_node(ctl.node)
    assert dev.advance(0.2) == 200
    cfg = dev.device.cfg
    reference = offline_closed_loop(cfg.make_stepper(), 200, cfg.substeps, every=2)
    np.testing.assert_array_equal(dev.history("position").bounds, reference)


def test_a_node_added_has_what_is_latched_for_it_when_add_node_returns(hdc_device):
    """Each of 20 nodes added one after the other has taken the device's latched
    ``model_config`` (the device's description of its start) by the time ``add_node``
    returns, with no wait or advance of its own: the new clocks showing the time does not
    mean the latched message has been delivered."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    dev = hdc_device(model="hdc", alpha_levels=3, rate_hz=200.0)
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    expected = dev.device.describe("start")
    for i in range(20):
        node = rclpy.create_node(f"late_joiner_{i}", namespace=dev.namespace)
        got: list[str] = []
        node.create_subscription(
            String, "model_config", lambda m, got=got: got.append(m.data), latched
        )
        dev.add_node(node)
        assert len(got) == 1, f"add {i}: {len(got)} model_config messages"
        assert json.loads(got[0]) == expected


def test_two_devices_at_two_rates_share_the_clock_in_their_own_namespaces(hdc_device):
    import rclpy
    from std_msgs.msg import Float64MultiArray

    fast = hdc_device(model="hdc", alpha_levels=3, rate_hz=1000.0)
    slow = hdc_device(model="hdc", alpha_levels=3, rate_hz=500.0)
    assert fast.namespace != slow.namespace and slow.namespace == fast.namespace + "_2"
    probe = fast.add_node(rclpy.create_node("probe"))
    got = {fast.namespace: [], slow.namespace: []}
    for ns, box in got.items():
        probe.create_subscription(Float64MultiArray, f"{ns}/position", box.append, 10)
    fast.command(0.4)
    slow.command(-0.4)
    assert fast.advance(0.1) == 100  # ... and the other device ticked along
    assert slow.device.total_ticks == 50
    assert fast.time == pytest.approx(0.1) and slow.time == pytest.approx(0.1)
    assert len(got[fast.namespace]) == 100 and len(got[slow.namespace]) == 50
    up, down = fast.history("position").core(), slow.history("position").core()
    assert np.all(np.diff(up[10:]) > 0) and np.all(np.diff(down[5:]) < 0)
    assert up[-1] > 0.1 > down[-1]


def test_commands_act_from_the_next_tick_and_the_run_is_recorded(tmp_path: Path):
    """``command`` before a tick acts on it; ``record`` writes the device's bag (read back
    with mcap-ros2-support), finalized when the graph closes."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from fuzzy_hdc_ros.testing.hdc_device import HdcDevice
    from fuzzy_hdc_ros.testing.lockstep import World

    world = World("record")
    try:
        dev = HdcDevice(world, None, {"model": "hdc", "alpha_levels": 3, "rate_hz": 200.0})
        bag = dev.record(tmp_path / "run.mcap")
        dev.command(0.25)
        dev.advance(0.02)
        dev.command(-0.5)
        dev.advance(0.02)
        h = dev.history("position")
        with pytest.raises(RuntimeError, match="before the first advance"):
            dev.record(tmp_path / "late.mcap")
    finally:
        world.close()
    msgs: dict[str, list] = {}
    with open(bag, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            msgs.setdefault(channel.topic, []).append(ros_msg)
    ns = dev.namespace
    assert [m.data for m in msgs[f"{ns}/applied_valve_voltage"]] == [0.25] * 4 + [-0.5] * 4
    assert [m.data for m in msgs[f"{ns}/valve_voltage"]] == [0.25, -0.5]
    recorded = np.array([m.data for m in msgs[f"{ns}/position"]]).reshape(-1, 3, 2)
    np.testing.assert_array_equal(recorded, h.bounds)
    assert len(msgs[f"{ns}/alpha_levels"]) == 1 and len(msgs[f"{ns}/model_config"]) == 1


def test_what_the_kit_sets_itself_is_refused(hdc_device, tmp_path: Path):
    with pytest.raises(ValueError, match="publish_clock cannot be set"):
        hdc_device(model="hdc", publish_clock=True)
    with pytest.raises(ValueError, match="use_sim_time cannot be set"):
        hdc_device(model="hdc", use_sim_time=False)
    with pytest.raises(FileNotFoundError, match=r"params file nowhere\.yaml not found"):
        hdc_device(params_file="nowhere.yaml")
    other = tmp_path / "other.yaml"
    other.write_text("/cyl/fuzzy_hdc:\n  ros__parameters:\n    model: hdc\n")
    with pytest.raises(ValueError, match="has no entry for"):
        hdc_device(params_file=other)
    dev = hdc_device(model="hdc", alpha_levels=3)
    with pytest.raises(KeyError, match="'pressure' is not a state"):
        dev.history("pressure")
    with pytest.raises(LookupError, match="no state yet"):
        dev.state("position")
    with pytest.raises(ValueError, match="on another rclpy context"):
        from fuzzy_hdc_ros.testing.graph import fresh_context

        ctx = fresh_context()
        import rclpy

        node = rclpy.create_node("elsewhere", context=ctx)
        try:
            dev.add_node(node)
        finally:
            node.destroy_node()
            ctx.try_shutdown()
