"""Several cylinders in one process (``hdc_multi``'s Instances): two namespaced devices side
by side without crosstalk, with a tick thread each and with one shared tick thread; their
diagnostics tell them apart by fully qualified name."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64, Float64MultiArray

from fuzzy_hdc_ros.testing.graph import ProbeGraph, fresh_context, spin_until

LIGHT = {"model": "hdc", "rate_hz": 100.0, "alpha_levels": 3, "command_timeout": 0.0}


@pytest.mark.parametrize("ticks", ["per-node", "shared"])
def test_two_namespaced_devices_run_side_by_side_without_crosstalk(ticks):
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.node.multi import Instances, namespaces

    assert namespaces(2, "m") == ["/m1", "/m2"]
    g = ProbeGraph("probe_multi")
    inst = Instances(
        g.context, 2, "/m", ticks, overrides=[Parameter(k, value=v) for k, v in LIGHT.items()]
    )
    g.add(*inst.all_nodes, close=inst.close)
    probe = g.probe
    got: dict[str, list] = {"/m1": [], "/m2": []}
    applied: dict[str, list] = {"/m1": [], "/m2": []}
    diags: list = []
    for ns in got:
        probe.create_subscription(
            Float64MultiArray, f"{ns}/position", lambda m, ns=ns: got[ns].append(m.data), 100
        )
        probe.create_subscription(
            Float64, f"{ns}/applied_valve_voltage", lambda m, ns=ns: applied[ns].append(m.data), 100
        )
    probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 50)
    pubs = {ns: probe.create_publisher(Float64, f"{ns}/valve_voltage", 10) for ns in got}
    try:
        assert g.wait_matched(*pubs.values())
        pubs["/m1"].publish(Float64(data=0.5))
        pubs["/m2"].publish(Float64(data=-0.3))
        assert g.spin_until(lambda: all(len(a) > 30 and a[-1] != 0.0 for a in applied.values())), {
            k: len(v) for k, v in applied.items()
        }
        names = {}
        assert g.spin_until(
            lambda: len(names.update({s.name: s for m in diags for s in m.status}) or names) >= 2
        )
        devices = [n.device for n in inst.nodes]
    finally:
        g.close()
    # each device applied only its own command
    assert set(applied["/m1"]) <= {0.0, 0.5} and set(applied["/m2"]) <= {0.0, -0.3}
    core = {ns: np.array(v)[:, -2:].mean(axis=1) for ns, v in got.items()}  # core midpoints
    assert np.all(np.diff(core["/m1"]) >= 0) and core["/m1"][-1] > 0.11  # extends
    assert np.all(np.diff(core["/m2"]) <= 0) and core["/m2"][-1] < 0.09  # retracts
    assert devices[0].u_cmd.received == 1 and devices[1].u_cmd.received == 1
    assert {"/m1/fuzzy_hdc: fuzzy hdc", "/m2/fuzzy_hdc: fuzzy hdc"} <= set(names)
    hw = {names[f"/m{i}/fuzzy_hdc: fuzzy hdc"].hardware_id for i in (1, 2)}
    assert len(hw) == 2


@pytest.mark.parametrize("bad", [["--count", "0"], ["--processes", "0"], ["--processes", "x"]])
def test_multi_entry_point_rejects_a_bad_count_with_one_line(capfd, bad):
    from fuzzy_hdc_ros.node.multi import run

    assert run(["hdc_multi", *bad]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hdc_multi: error:") and bad[0] in err[0]


def test_a_controller_node_in_each_namespace_closes_its_own_loop():
    """``--controller-node``: each namespace's hdc_position_controller reads its own device's
    position and drives its own valve: two setpoints on opposite sides of mid-stroke (0.1 m)
    settle each cylinder into the 2 % band (4 mm) of its own setpoint at the same time."""
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.node.multi import Instances

    g = ProbeGraph("probe_multi_ctl")
    inst = Instances(
        g.context, 2, "/k", "shared", controller_node=True,
        overrides=[Parameter(k, value=v) for k, v in LIGHT.items()],
    )  # fmt: skip
    g.add(*inst.all_nodes, close=inst.close)
    probe = g.probe
    target = {"/k1": 0.15, "/k2": 0.05}
    core: dict[str, list] = {ns: [] for ns in target}
    for ns in target:
        probe.create_subscription(
            Float64MultiArray,
            f"{ns}/position",
            lambda m, ns=ns: core[ns].append(0.5 * (m.data[-2] + m.data[-1])),
            100,
        )
    pubs = {ns: probe.create_publisher(Float64, f"{ns}/position_setpoint", 10) for ns in target}

    def settled():
        return all(len(v) > 5 and abs(v[-1] - target[ns]) < 4e-3 for ns, v in core.items())

    try:
        names = [n.get_fully_qualified_name() for n in inst.all_nodes]
        assert g.wait_matched(*pubs.values())
        assert g.spin_until(lambda: all(c.controller.period for c in inst.controllers))
        for ns, pub in pubs.items():
            pub.publish(Float64(data=target[ns]))
        assert g.spin_until(settled), {ns: v[-1:] for ns, v in core.items()}
        received = [c.controller.loop.setpoint.received for c in inst.controllers]
        outputs = [n.device.u_cmd.received for n in inst.nodes]
    finally:
        g.close()
    assert names == ["/k1/fuzzy_hdc", "/k2/fuzzy_hdc", "/k1/hdc_position_controller",
                     "/k2/hdc_position_controller"]  # fmt: skip
    # each controller got its own setpoint once and drove its own device (the path there is
    # not asserted: under load positions queue up and the delayed loop may overshoot)
    assert received == [1, 1] and all(n > 5 for n in outputs)


def test_a_global_rate_hz_sets_the_tick_rate_not_the_controllers_period():
    """``-p rate_hz:=`` reaches every node of the process; the controller's own rate is
    ``position_rate_hz``, so with publish_every 2 its period is the device's tick x 2."""
    from rclpy.executors import SingleThreadedExecutor

    from fuzzy_hdc_ros.node.multi import Instances

    args = ["hdc_multi", "--ros-args", "-p", "rate_hz:=200.0", "-p", "publish_every:=2",
            "-p", "alpha_levels:=3", "-p", "model:=hdc"]  # fmt: skip
    ctx = fresh_context(args=args)
    inst = Instances(ctx, 1, "/q", "shared", controller_node=True)
    ex = SingleThreadedExecutor(context=ctx)
    for n in inst.all_nodes:
        ex.add_node(n)
    ctl = inst.controllers[0].controller
    try:
        spin_until(ex, lambda: ctl.period is not None)
        tick = inst.nodes[0].device.cfg.period
    finally:
        ex.shutdown(timeout_sec=1.0)
        inst.close()
        ctx.try_shutdown()
    assert tick == pytest.approx(1 / 200.0)
    assert ctl.period == pytest.approx(2 / 200.0)
