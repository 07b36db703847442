"""The node's ROS habits (issue 13) and its defences against bad input on the graph (issue
12): publishers of either reliability, qos_overrides, service bursts, instances told apart,
unknown and absurd parameters, the managed lifecycle. In-process, fresh context per test."""

from __future__ import annotations

import numpy as np
import pytest
from node_helpers import Graph

from fuzzy_hdc_ros.testing.graph import fresh_context, spin_until

rclpy = pytest.importorskip("rclpy")

from rclpy.qos import (  # noqa: E402
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 5}


@pytest.fixture
def graph(request):
    g = Graph({**LIGHT, **getattr(request, "param", {})})
    yield g
    g.close()


def _set(graph, name, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return graph.call(SetParameters, "fuzzy_hdc/set_parameters", req).results[0]


def _diag_values(msg) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


@pytest.mark.parametrize(
    "profile",
    [QoSProfile(depth=10), qos_profile_sensor_data],
    ids=["reliable", "best_effort"],
)
def test_commands_from_reliable_and_best_effort_publishers(profile):
    g = Graph({**LIGHT, "command_timeout": 0.0})
    try:
        applied = g.listen("applied_valve_voltage", Float64, 1000)
        pub = g.probe.create_publisher(Float64, "valve_voltage", profile)
        assert g.spin_until(lambda: pub.get_subscription_count() >= 1)
        for i in range(1, 6):  # 20 Hz: every message reaches a tick of its own
            pub.publish(Float64(data=0.1 * i))
            assert g.spin_until(lambda i=i: applied and applied[-1].data == 0.1 * i)
        # a reliable publisher reaches both command subscriptions: each message counts once
        assert g.node.device.u_cmd.received == 5
        copies = g.node.runtime.intake.counts()["ignored_command_copies"]
        reliable = profile.reliability == ReliabilityPolicy.RELIABLE
        assert (copies >= 1) if reliable else (copies == 0)
        info = g.probe.get_subscriptions_info_by_topic("/t/valve_voltage")
        assert sorted(str(i.qos_profile.reliability) for i in info) == sorted(
            [str(ReliabilityPolicy.RELIABLE), str(ReliabilityPolicy.BEST_EFFORT)]
        )
    finally:
        g.close()


def test_the_executor_never_sees_the_command_subscriptions(graph):
    names = [s.topic_name for s in graph.node.subscriptions]
    assert "/t/valve_voltage" not in names
    assert len(graph.node.runtime.intake.subscriptions) == 2  # dry_friction: U only
    # the graph sees them (ros2 node info / topic info)
    assert graph.node.count_subscribers("/t/valve_voltage") == 2


def test_the_latest_command_wins_after_a_burst(graph):
    applied = graph.listen("applied_valve_voltage", Float64, 1000)
    pub = graph.publisher(Float64, "valve_voltage")
    for i in range(2000):  # far faster than the 100 Hz ticks
        pub.publish(Float64(data=i / 4000))
    assert graph.spin_until(lambda: applied and applied[-1].data == 1999 / 4000)
    assert graph.node.device.u_cmd.received < 2000  # the excess never reached Python


def test_commands_are_taken_while_paused_and_apply_after_the_resume(graph):
    from std_srvs.srv import SetBool

    applied = graph.listen("applied_valve_voltage", Float64, 1000)
    assert graph.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=True)).success
    pub = graph.publisher(Float64, "valve_voltage")
    pub.publish(Float64(data=0.25))
    assert graph.spin_until(lambda: graph.node.device.u_cmd.received == 1)
    assert graph.node.device.u_cmd.value == 0.25 and not any(m.data == 0.25 for m in applied)
    assert graph.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=False)).success
    assert graph.spin_until(lambda: applied and applied[-1].data == 0.25)


def test_qos_overrides_apply_and_are_read_only():
    over = {
        **LIGHT,
        "qos_overrides./t/position.publisher.depth": 3,
        "qos_overrides./t/valve_voltage.subscription_best_effort.depth": 7,
    }
    g = Graph(over)
    try:
        (pub,) = [p for p in g.node.publishers if p.topic_name == "/t/position"]
        assert pub.qos_profile.depth == 3  # (depth is not seen over the graph)
        subs = g.node.runtime.intake.subscriptions
        assert [s.qos_profile.depth for s in subs] == [1, 7]
        r = _set(g, "qos_overrides./t/position.publisher.depth", 5)
        assert not r.successful
        assert g.node.get_parameter("qos_overrides./t/velocity.publisher.depth").value == 10
    finally:
        g.close()


def test_a_thousand_service_calls_at_once_are_all_answered(graph):
    from std_srvs.srv import SetBool

    from fuzzy_hdc_ros.node.qos import SERVICE_DEPTH

    client = graph.probe.create_client(
        SetBool, "fuzzy_hdc/pause", qos_profile=QoSProfile(depth=SERVICE_DEPTH)
    )
    assert graph.spin_until(client.service_is_ready)
    futures = [client.call_async(SetBool.Request(data=bool(i % 2))) for i in range(1000)]
    assert graph.spin_until(lambda: all(f.done() for f in futures), 120.0)
    assert sum(f.result().success for f in futures) == 1000
    for i, f in enumerate(futures):  # each answer is the answer to its own request
        words = ("paused",) if i % 2 else ("running", "resumed")
        assert f.result().message.startswith(words), (i, f.result().message)


def test_two_namespaced_instances_are_told_apart():
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.node.node import HdcNode

    ctx = fresh_context()
    params = [Parameter(k, value=v) for k, v in LIGHT.items()]
    a = HdcNode(context=ctx, namespace="/cyl1", parameter_overrides=params)
    b = HdcNode(
        context=ctx,
        namespace="/cyl2",
        parameter_overrides=[*params, Parameter("hardware_id", value="rig-7")],
    )
    probe = rclpy.create_node("probe_two", context=ctx)
    got: list = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", got.append, 50)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (a, b, probe):
        ex.add_node(n)
    try:
        names: dict[str, str] = {}

        def both() -> bool:
            names.update({s.name: s.hardware_id for m in got for s in m.status})
            return len(names) >= 2

        spin_until(ex, both)
        assert names == {
            "/cyl1/fuzzy_hdc: fuzzy dry_friction": "fuzzy_hdc_ros/dry_friction/cyl1/fuzzy_hdc",
            "/cyl2/fuzzy_hdc: fuzzy dry_friction": "rig-7",
        }
    finally:
        ex.shutdown(timeout_sec=1.0)
        for n in (a, b):
            n.close()
            n.destroy_node()
        probe.destroy_node()
        ctx.try_shutdown()


def test_an_unknown_parameter_is_rejected_with_the_closest_known_name(graph):
    r = _set(graph, "rate_hzz", 50.0)
    assert not r.successful and "'rate_hzz'" in r.reason and "did you mean 'rate_hz'" in r.reason
    r = _set(graph, "qqqqqq", 1.0)
    assert not r.successful and "unknown parameter(s) 'qqqqqq'" in r.reason
    assert "did you mean" not in r.reason


@pytest.mark.parametrize(
    ("name", "value", "word"),
    [
        ("a", 1e6, "viscous damping"),  # the step guard: dt a < 1 (dt = 1e-4 s)
        ("initial_velocity", 1e308, "no physical sense"),
        ("initial_position", [-1e300, 0.0, 0.0, 1.0], "no physical sense"),
        ("max_valve_voltage", 1e6, "velocity reaches"),  # u = 1e6 for dry friction
        ("dt", 1e-9, "more than 100000"),  # 1e7 substeps per tick
    ],
)
def test_absurd_values_are_rejected_and_the_device_keeps_running(graph, name, value, word):
    from std_srvs.srv import Trigger

    pos = graph.listen("position", Float64MultiArray)
    r = _set(graph, name, value)
    assert not r.successful and word in r.reason, r.reason
    n = len(pos)
    assert graph.spin_until(lambda: len(pos) >= n + 5)
    assert graph.node.device.fault is None
    assert graph.call(Trigger, "fuzzy_hdc/reset", Trigger.Request()).success
    assert all(np.all(np.isfinite(m.data)) for m in pos)


@pytest.mark.parametrize("graph", [{"lifecycle": True}], indirect=True)
def test_lifecycle_configure_activate_deactivate_cleanup(graph):
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from std_srvs.srv import SetBool

    def change(tid: int) -> bool:
        req = ChangeState.Request(transition=Transition(id=tid))
        return graph.call(ChangeState, "fuzzy_hdc/change_state", req).success

    def state() -> int:
        return graph.call(GetState, "fuzzy_hdc/get_state", GetState.Request()).current_state.id

    pos = graph.listen("position", Float64MultiArray)
    alpha = graph.listen("alpha_levels", Float64MultiArray, LATCHED)
    assert state() == State.PRIMARY_STATE_UNCONFIGURED and graph.node.device is None
    assert graph.node.count_publishers("/t/position") == 0
    # parameters are checked while unconfigured too
    assert not _set(graph, "rate_hz", 300.0).successful  # 1/(300 * 1e-4) substeps
    assert _set(graph, "alpha_levels", 7).successful

    assert change(Transition.TRANSITION_CONFIGURE)  # builds the model: inactive, no ticks
    assert state() == State.PRIMARY_STATE_INACTIVE and graph.node.device.cfg.k == 7
    assert graph.spin_until(lambda: alpha) and len(alpha[-1].data) == 7
    graph.spin_for(0.3)
    assert pos == [] and graph.node.device.ticks == 0

    assert change(Transition.TRANSITION_ACTIVATE)  # ticks
    assert graph.spin_until(lambda: len(pos) >= 5)
    assert state() == State.PRIMARY_STATE_ACTIVE

    assert change(Transition.TRANSITION_DEACTIVATE)  # paused, state kept
    ticks = graph.node.device.ticks
    res = graph.call(SetBool, "fuzzy_hdc/pause", SetBool.Request(data=False))
    assert not res.success and "inactive" in res.message  # only activate resumes
    graph.spin_for(0.3)
    assert graph.node.device.ticks == ticks and state() == State.PRIMARY_STATE_INACTIVE

    assert change(Transition.TRANSITION_CLEANUP)  # releases the model and its entities
    assert state() == State.PRIMARY_STATE_UNCONFIGURED and graph.node.device is None
    assert graph.node.count_publishers("/t/position") == 0
    assert graph.node.count_subscribers("/t/valve_voltage") == 0

    # the step guard checks a configuration while unconfigured too: refused, the last good
    # one is what configure builds
    r = _set(graph, "a", 1e6)
    assert not r.successful and "viscous damping" in r.reason, r.reason
    assert change(Transition.TRANSITION_CONFIGURE) and change(Transition.TRANSITION_ACTIVATE)
    assert graph.node.device.cfg.params.a != 1e6
    n = len(pos)
    assert graph.spin_until(lambda: len(pos) >= n + 5)
