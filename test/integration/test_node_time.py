"""Sim time without launch: the node as the time source (``publish_clock``) and the node
paced by an external ``/clock`` (``use_sim_time``). Generous bounds only."""

from __future__ import annotations

import itertools
import time

import pytest
from node_helpers import Graph

rclpy = pytest.importorskip("rclpy")

from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 5}
PERIOD_NS = 10_000_000


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_publish_clock_runs_faster_than_real_time_and_stamps_follow_it():
    g = Graph({**LIGHT, "publish_clock": True, "real_time_factor": 5.0})
    try:
        clocks: list[tuple[float, int]] = []
        g.probe.create_subscription(
            Clock, "/clock", lambda m: clocks.append((time.monotonic(), _ns(m.clock))), 1000
        )
        joints = g.listen("joint_states", JointState, 1000)
        assert g.spin_until(lambda: len(clocks) >= 20)
        w0, c0 = clocks[-1]
        ticks0 = g.node.device.total_ticks
        g.spin_for(2.0)
        w1, c1 = clocks[-1]
        ticks1 = g.node.device.total_ticks
        rate = (c1 - c0) * 1e-9 / (w1 - w0)
        # about 5 model seconds per wall second; a starved machine (2 cores shared by
        # several test runs) reaches less, but never more than asked and still faster than
        # real time (the rate itself is measured in bench node, not here)
        assert 1.2 < rate < 7.5, rate
        stamps = [c for _, c in clocks]
        assert all(b > a for a, b in itertools.pairwise(stamps))
        assert all((b - a) % PERIOD_NS == 0 for a, b in itertools.pairwise(stamps))
        # the model keeps pace with the clock it publishes (no ticks dropped here)
        assert g.node.device.pacer.dropped == 0
        model_ns = (ticks1 - ticks0) * PERIOD_NS
        clock_s = (c1 - c0) * 1e-9
        assert clock_s - 0.2 <= model_ns * 1e-9
        # the /clock messages still in flight to the probe (its executor lags the tick thread
        # on a loaded machine) arrive: one per tick, none missing, none ahead of the model
        assert g.spin_until(lambda: clocks[-1][1] - c0 >= model_ns)
        between = [c for _, c in clocks if c0 < c <= c0 + model_ns]
        assert all(b - a == PERIOD_NS for a, b in itertools.pairwise([c0, *between]))
        assert len(between) == ticks1 - ticks0
        # every stamp is a /clock instant: the one published just before it in that tick
        assert g.spin_until(lambda: len(joints) >= 50)
        published = set(stamps)
        js = [_ns(m.header.stamp) for m in joints if _ns(m.header.stamp) <= stamps[-1]]
        assert js and sum(s in published for s in js) >= 0.9 * len(js)
        assert all((s - stamps[0]) % PERIOD_NS == 0 for s in js)
    finally:
        g.close()


def test_use_sim_time_ticks_only_when_the_external_clock_advances():
    g = Graph({**LIGHT, "use_sim_time": True})
    try:
        joints = g.listen("joint_states", JointState, 1000)
        pub = g.probe.create_publisher(Clock, "/clock", 10)
        assert g.spin_until(lambda: pub.get_subscription_count() >= 1)
        node = g.node
        g.spin_for(0.3)
        assert node.device.total_ticks == 0  # no /clock yet: nothing runs

        t0 = 1_000 * 1_000_000_000
        sim = [t0]

        def set_clock(ns: int) -> None:
            sim[0] = ns
            m = Clock()
            m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
            pub.publish(m)
            assert g.spin_until(lambda: node.get_clock().now().nanoseconds == ns)

        set_clock(t0)
        g.spin_for(0.3)  # the schedule starts at the first clock value: no jump from 0
        assert node.device.total_ticks == 0 and node.device.pacer.dropped == 0

        n = 25  # advance one period at a time
        for j in range(1, n + 1):
            set_clock(t0 + j * PERIOD_NS)
        assert g.spin_until(lambda: node.device.total_ticks >= n - 1)
        g.spin_for(0.2)
        assert n - 1 <= node.device.total_ticks <= n
        done = node.device.total_ticks

        g.spin_for(0.5)  # the clock stands still: so does the model
        assert node.device.total_ticks == done

        m = 30  # one jump of m periods: run with catch-up bursts of max_catch_up_ticks
        set_clock(sim[0] + m * PERIOD_NS)
        assert g.spin_until(lambda: node.device.total_ticks >= done + m)
        g.spin_for(0.2)
        assert node.device.total_ticks == done + m and node.device.pacer.late >= m - 2
        assert node.device.pacer.dropped == 0
        assert node.device.stepper.t == pytest.approx(node.device.total_ticks * PERIOD_NS * 1e-9)

        # stamps follow sim time: the last joint_states carries the current clock
        assert g.spin_until(lambda: joints and _ns(joints[-1].header.stamp) == sim[0])
        assert all(t0 <= _ns(j.header.stamp) <= sim[0] for j in joints)

        # the command timeout runs on sim time too: a command stays applied while the
        # clock stands still
        applied = g.listen("applied_valve_voltage", Float64, 100)
        upub = g.publisher(Float64, "valve_voltage")
        upub.publish(Float64(data=0.4))
        assert g.spin_until(lambda: node.device.u_cmd.received == 1)
        set_clock(sim[0] + PERIOD_NS)
        assert g.spin_until(lambda: applied and applied[-1].data == 0.4)
    finally:
        g.close()


def test_use_sim_time_switched_at_run_time():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    g = Graph(dict(LIGHT))
    try:
        node = g.node
        assert g.spin_until(lambda: node.device.total_ticks >= 5)
        pv = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
        req = SetParameters.Request(parameters=[Parameter(name="use_sim_time", value=pv)])
        res = g.call(SetParameters, "fuzzy_hdc/set_parameters", req).results[0]
        assert res.successful, res.reason
        g.spin_for(0.2)
        n = node.device.total_ticks
        g.spin_for(0.4)
        assert node.device.total_ticks == n  # sim time and no /clock: stopped
        pub = g.probe.create_publisher(Clock, "/clock", 10)
        assert g.spin_until(lambda: pub.get_subscription_count() >= 1)
        t0 = 50 * 1_000_000_000
        for j in range(11):
            m = Clock()
            m.clock.sec, m.clock.nanosec = divmod(t0 + j * PERIOD_NS, 1_000_000_000)
            pub.publish(m)
            g.spin_for(0.05)
        assert g.spin_until(lambda: node.device.total_ticks >= n + 9)
        g.spin_for(0.2)
        assert n + 9 <= node.device.total_ticks <= n + 10 and node.device.pacer.dropped == 0
    finally:
        g.close()
