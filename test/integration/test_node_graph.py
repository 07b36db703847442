"""The node and a probe node in one process (fresh context and random domain per test)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from node_helpers import Graph, bounds, hdc_or_skip

from fuzzy_hdc_ros.testing.graph import spin_until_quiet

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, String  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: light settings for tests: 100 Hz ticks of 100 steps
LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 5}


@pytest.fixture
def graph(request):
    over = dict(LIGHT)
    over.update(getattr(request, "param", {}))
    g = Graph(over)
    yield g
    g.close()


def _core(msg) -> float:
    b = bounds(msg)
    return 0.5 * (b[-1, 0] + b[-1, 1])


def _nested(b: np.ndarray) -> bool:
    return bool(
        np.all(np.diff(b[:, 0]) >= 0)
        and np.all(np.diff(b[:, 1]) <= 0)
        and np.all(b[:, 0] <= b[:, 1])
    )


def test_start_up_layout_and_nesting(graph):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    pos = graph.listen("position", Float64MultiArray)
    vel = graph.listen("velocity", Float64MultiArray)
    joints = graph.listen("joint_states", JointState)
    alpha = graph.listen("alpha_levels", Float64MultiArray, LATCHED)
    diags = graph.listen("/diagnostics", DiagnosticArray)
    assert graph.spin_until(lambda: len(pos) >= 5 and len(vel) >= 5 and len(joints) >= 5)
    assert graph.spin_until(lambda: alpha and diags, 10.0)
    assert list(alpha[-1].data) == pytest.approx(np.linspace(0, 1, 5))
    for m in pos + vel:
        d = m.layout.dim
        assert (d[0].label, d[0].size, d[0].stride) == ("alpha", 5, 10)
        assert (d[1].label, d[1].size, d[1].stride) == ("bound", 2, 2)
        assert m.layout.data_offset == 0 and len(m.data) == 10
        assert _nested(bounds(m))
    js = joints[-1]
    assert js.name == ["piston"] and all(map(math.isfinite, [*js.position, *js.velocity]))
    keys = {kv.key for kv in diags[-1].status[0].values}
    for k in (
        "tick_rate_hz",
        "late_ticks",
        "rejected_commands",
        "branch_i_velocity",
        "width_support_position",
        "lag_s",
    ):
        assert k in keys
    # the cuts widen from the fuzzy signum once v (crisp start, v(0) = 1) has slowed to near
    # 0 at about t = 1 s (when that is, against the first diagnostics, is up to the machine)
    assert graph.spin_until(lambda: bounds(vel[-1])[0, 1] > bounds(vel[-1])[0, 0], 20.0)


@pytest.mark.parametrize("graph", [{"initial_velocity": 0.0}], indirect=True)
def test_response_direction_and_reset(graph):
    from std_srvs.srv import Trigger

    pos = graph.listen("position", Float64MultiArray)
    pub = graph.publisher(Float64, "valve_voltage")
    pub.publish(Float64(data=1.0))
    assert graph.spin_until(lambda: pos and _core(pos[-1]) > 1e-3)  # u > mu: moves forward
    res = graph.call(Trigger, "fuzzy_hdc/reset", Trigger.Request())
    assert res.success, res.message
    assert graph.node.device.ticks < 50 and abs(graph.node.device.stepper.x[0, -1, 0]) < 1e-3
    pub.publish(Float64(data=-1.0))
    assert graph.spin_until(lambda: pos and _core(pos[-1]) < -1e-3)  # and backward


def test_pause_freezes_and_resumes(graph):
    from std_srvs.srv import SetBool

    pos = graph.listen("position", Float64MultiArray)
    assert graph.spin_until(lambda: len(pos) >= 3)
    res = graph.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=True))
    assert res.success and graph.node.device.paused
    t = graph.node.device.stepper.t
    assert spin_until_quiet(graph.executor, pos, quiet=0.3)  # what was in flight arrived
    n = len(pos)
    graph.spin_for(0.3)
    assert graph.node.device.stepper.t == t and len(pos) == n
    graph.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=False))
    assert graph.spin_until(lambda: len(pos) >= n + 3)
    assert graph.node.device.stepper.t > t


def test_parameters_rejected_live_and_at_reset(graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    def set_(name, value):
        if isinstance(value, int):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
        return graph.call(SetParameters, "fuzzy_hdc/set_parameters", req).results[0]

    r = set_("rate_hz", 300.0)  # 1/(300 * 1e-4) substeps: not an integer
    assert not r.successful and "integer" in r.reason
    r = set_("delta", 2.0)  # outside the declared range [0, 1]
    assert not r.successful and r.reason
    assert set_("eps", 2e-4).successful  # live
    assert graph.node.device.cfg.params.eps == 2e-4
    assert set_("alpha_levels", 7).successful  # at reset
    assert graph.node.device.cfg.k == 5
    configs = graph.listen("model_config", String, LATCHED)
    assert graph.spin_until(
        lambda: configs and "alpha_levels" in json.loads(configs[-1].data)["pending_reset"]
    )
    pos = graph.listen("position", Float64MultiArray)
    assert graph.call(Trigger, "fuzzy_hdc/reset", Trigger.Request()).success
    assert graph.spin_until(lambda: pos and len(pos[-1].data) == 14)
    assert graph.node.get_parameter("alpha_levels").value == 7


@pytest.mark.parametrize("graph", [{"command_timeout": 0.3}], indirect=True)
def test_nan_command_rejected_clamping_and_timeout(graph):
    applied = graph.listen("applied_valve_voltage", Float64, 1000)
    pub = graph.publisher(Float64, "valve_voltage")
    pub.publish(Float64(data=0.5))
    assert graph.spin_until(lambda: applied and applied[-1].data == 0.5)
    pub.publish(Float64(data=math.nan))
    assert graph.spin_until(lambda: graph.node.device.u_cmd.rejected == 1)
    n = len(applied)
    graph.spin_for(0.1)
    assert all(m.data == 0.5 for m in applied[n:])  # NaN ignored, U held
    pub.publish(Float64(data=5.0))
    assert (
        graph.spin_until(lambda: applied[-1].data == 1.0) and graph.node.device.u_cmd.clamped == 1
    )
    assert graph.spin_until(lambda: applied[-1].data == 0.0)  # timeout: U falls back to 0
    assert graph.node.device.u_cmd.timeouts == 1
    assert np.all(np.isfinite(graph.node.device.stepper.x))


def test_divergence_faults_until_reset(graph, monkeypatch):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from std_srvs.srv import Trigger

    from fuzzy_hdc_ros.errors import DivergenceError

    pos = graph.listen("position", Float64MultiArray)
    diags = graph.listen("/diagnostics", DiagnosticArray)
    assert graph.spin_until(lambda: len(pos) >= 2)
    st = graph.node.device.stepper

    def diverge(n, values):
        st.x[1, 0, 0] = math.nan
        return DivergenceError(st.t, "velocity")

    monkeypatch.setattr(st, "advance_held", diverge)
    assert graph.spin_until(lambda: graph.node.device.fault is not None)
    assert "velocity" in graph.node.device.fault
    assert np.all(np.isfinite(graph.node.device.stepper.x))  # held at the last finite state
    assert graph.spin_until(
        lambda: diags and diags[-1].status[0].level == DiagnosticStatus.ERROR, 10.0
    )
    assert spin_until_quiet(graph.executor, pos, quiet=0.3)  # what was in flight arrived
    n = len(pos)
    graph.spin_for(0.3)
    assert len(pos) == n and all(np.all(np.isfinite(m.data)) for m in pos)
    assert graph.call(Trigger, "fuzzy_hdc/reset", Trigger.Request()).success
    assert graph.node.device.fault is None
    assert graph.spin_until(lambda: len(pos) >= n + 3)


def test_recording_replays_to_round_off(tmp_path: Path):
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.device import config
    from fuzzy_hdc_ros.device.recording import KEYS
    from fuzzy_hdc_ros.device.spec import all_specs
    from fuzzy_hdc_ros.models import registry

    bag = tmp_path / "node.mcap"
    g = Graph({**LIGHT, "record_path": str(bag)})
    try:
        pos = g.listen("position", Float64MultiArray)
        pub = g.publisher(Float64, "valve_voltage")
        for u in (0.3, -0.7, 1.0, 0.1):
            pub.publish(Float64(data=u))
            n = len(pos)
            g.spin_until(lambda n=n: len(pos) >= n + 5)
    finally:
        g.close()
    with BagReader(bag) as r:
        names = set(r.topics)
        for t in (
            "/t/position",
            "/t/velocity",
            "/t/applied_valve_voltage",
            "/t/joint_states",
            "/t/alpha_levels",
            "/t/valve_voltage",
            "/t/model_config",
            "/diagnostics",
        ):
            assert t in names
        custom = r.metadata["custom_data"]
        assert set(KEYS) <= set(custom)
        desc = json.loads(custom["fuzzy_hdc.config"])
        u = [m.msg.data for m in r.messages(["/t/applied_valve_voltage"])]
        xs = [np.asarray(m.msg.data) for m in r.messages(["/t/position"])]
        vs = [np.asarray(m.msg.data) for m in r.messages(["/t/velocity"])]
        assert r.topics["/t/valve_voltage"].message_count == 4
    assert len(u) == len(xs) >= 20 and desc["publish_every"] == 1
    model = registry.get(desc["model"])
    cfg = config.build(model, all_specs(model), desc["parameters"])
    st = cfg.make_stepper()
    for i, ui in enumerate(u):
        assert st.advance_held(desc["substeps_per_tick"], [ui]) is None
        np.testing.assert_array_equal(st.x[0].ravel(), xs[i])
        np.testing.assert_array_equal(st.x[1].ravel(), vs[i])


def test_unwritable_record_path_keeps_running(tmp_path: Path):
    g = Graph({**LIGHT, "record_path": str(tmp_path / "missing" / "dir" / "x.mcap")})
    try:
        pos = g.listen("position", Float64MultiArray)
        assert g.spin_until(lambda: len(pos) >= 3)
        assert g.node.out.recorder is not None and g.node.out.recorder.error
    finally:
        g.close()


def test_an_existing_record_path_is_kept_unless_record_overwrite(tmp_path: Path):
    from fuzzy_hdc_ros.bag.reader import BagReader

    bag = tmp_path / "old.mcap"
    bag.write_bytes(b"an earlier run")
    g = Graph({**LIGHT, "record_path": str(bag)})
    try:
        pos = g.listen("position", Float64MultiArray)
        assert g.spin_until(lambda: len(pos) >= 3)
        rec = g.node.out.recorder
        assert "exists already" in rec.error and rec.reported and not rec.ok
        assert "record_overwrite: true replaces it" in rec.error
    finally:
        g.close()
    assert bag.read_bytes() == b"an earlier run"
    g = Graph({**LIGHT, "record_path": str(bag), "record_overwrite": True})
    try:
        pos = g.listen("position", Float64MultiArray)
        assert g.spin_until(lambda: len(pos) >= 3)
        assert g.node.out.recorder.error is None
    finally:
        g.close()
    with BagReader(bag) as r:
        assert r.topics["/t/position"].message_count >= 3


def test_hdc_extends_for_positive_and_retracts_for_negative_voltage():
    hdc_or_skip()
    g = Graph({"model": "hdc", "rate_hz": 100.0, "alpha_levels": 5})
    try:
        pos = g.listen("position", Float64MultiArray)
        pa = g.listen("pressure_a", Float64MultiArray)
        pb = g.listen("pressure_b", Float64MultiArray)
        assert g.spin_until(lambda: pos and pa and pb, 30.0)
        for m in (pos[-1], pa[-1], pb[-1]):
            assert _nested(bounds(m))
        y0 = _core(pos[-1])
        pub = g.publisher(Float64, "valve_voltage")
        pub.publish(Float64(data=0.5))
        assert g.spin_until(lambda: _core(pos[-1]) > y0 + 1e-3, 30.0)
        y1 = _core(pos[-1])
        pub.publish(Float64(data=-0.5))
        assert g.spin_until(lambda: _core(pos[-1]) < y1 - 1e-3, 30.0)
    finally:
        g.close()


def test_hdc_initial_position_outside_the_stroke_rejected_at_run_time():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import SetBool, Trigger

    hdc_or_skip()
    g = Graph({"model": "hdc", "rate_hz": 100.0, "alpha_levels": 5})
    try:
        pos = g.listen("position", Float64MultiArray)
        assert g.spin_until(lambda: len(pos) >= 2, 30.0)

        def set_(name, value):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            req = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
            return g.call(SetParameters, "fuzzy_hdc/set_parameters", req).results[0]

        r = set_("initial_position", 0.5)
        assert not r.successful and "outside the stroke" in r.reason
        r = set_("stroke", 0.05)  # would put the (default) initial position outside
        assert not r.successful and "outside the stroke" in r.reason
        assert g.node.get_parameter("initial_position").value == pytest.approx(0.1)
        n = len(pos)
        assert g.spin_until(lambda: len(pos) >= n + 5)  # still running
        assert set_("initial_position", 0.15).successful
        # paused (a reset keeps that), so no tick moves the state between the reset and the
        # read below
        assert g.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=True)).success
        assert g.call(Trigger, "fuzzy_hdc/reset", Trigger.Request()).success
        assert g.node.device.stepper.x[0, -1].tolist() == [0.15, 0.15]
    finally:
        g.close()


def test_overrides_integers_for_doubles_accepted_bad_ones_rejected_in_one_line():
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.errors import InvalidInputError
    from fuzzy_hdc_ros.node.node import HdcNode
    from fuzzy_hdc_ros.testing.graph import fresh_context

    ctx = fresh_context()
    try:
        over = [Parameter(k, value=v) for k, v in {**LIGHT, "rate_hz": 100}.items()]
        node = HdcNode(context=ctx, parameter_overrides=over)
        try:
            p = node.get_parameter("rate_hz")
            assert p.type_ == Parameter.Type.DOUBLE and p.value == 100.0
            assert node.device.cfg.substeps == 100
            assert node.describe_parameter("rate_hz").floating_point_range[0].to_value == 1e4
        finally:
            node.close()
            node.destroy_node()
        for name, value, word in (
            ("rate_hz", 20000, "rate_hz"),  # outside the declared range
            ("dt", "abc", "dt"),
            ("alpha_levels", 2.5, "alpha_levels"),
        ):
            over = [Parameter("model", value="dry_friction"), Parameter(name, value=value)]
            with pytest.raises(InvalidInputError, match=word) as info:
                HdcNode(context=ctx, parameter_overrides=over)
            assert "\n" not in str(info.value)
    finally:
        ctx.try_shutdown()
