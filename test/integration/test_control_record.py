"""A recorded closed loop equals the offline one, on both live paths:

- ``hdc_node`` with ``controller:=pid`` (the loop inside the tick): the recorded bounds
  equal ``fuzzy-hdc simulate --controller ... --setpoint ...`` row for row, and the bag
  re-simulates to round-off (``simulate --input FILE.mcap``);
- ``hdc_position_controller`` beside ``hdc_node``: the bag re-simulates to round-off, and
  the U the device received equal the controller code run offline on the recorded positions.

Bags are read with rosbags (an independent reader)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.offline.output import read_csv
from fuzzy_hdc_ros.offline.resimulate import resimulate
from fuzzy_hdc_ros.testing.graph import fresh_context, spin_until

RATE = 200.0
SETPOINT = "step:0.02,0.15,0.1"
PARAMS = {
    "model": "hdc",
    "rate_hz": RATE,
    "alpha_levels": 3,
    "choice": "friction",
    "initial_position": [0.097, 0.1, 0.1, 0.103],
    "controller": "pid",
    "pid.kp": 30.0,
    "pid.ki": 40.0,
    "pid.kd": 0.02,
    "pid.feedback": "upper",
    "pid.feedback_level": 0.5,
    "pid.setpoint": SETPOINT,
}


def _read(bag: Path, times: dict | None = None) -> dict[str, list]:
    """Decoded messages by topic (and their log times into ``times``)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append(msg)
            if times is not None:
                times.setdefault(conn.topic, []).append(t)
    return out


def _context():
    from rclpy.executors import SingleThreadedExecutor

    ctx = fresh_context()
    return ctx, SingleThreadedExecutor(context=ctx)


def test_in_tick_controller_recording_equals_the_offline_closed_loop(tmp_path):
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.node.node import HdcNode

    bag = tmp_path / "pid.mcap"
    ctx, ex = _context()
    node = HdcNode(
        context=ctx,
        namespace="/r",
        parameter_overrides=[
            Parameter(k, value=v) for k, v in {**PARAMS, "record_path": str(bag)}.items()
        ],
    )
    try:
        ex.add_node(node)
        assert spin_until(ex, lambda: node.device.ticks >= 80)
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.close()
        node.destroy_node()
        ctx.try_shutdown()
    rec = _read(bag)
    pos = np.array([m.data for m in rec["/r/position"]])
    applied = np.array([m.data for m in rec["/r/applied_valve_voltage"]])
    assert len(pos) >= 80 and np.ptp(applied) > 0.1  # the loop did act
    # the same configuration offline, from a params file (nested pid: mapping, as ROS reads it)
    params = {k: v for k, v in PARAMS.items() if not k.startswith("pid.")}
    params["pid"] = {k[4:]: v for k, v in PARAMS.items() if k.startswith("pid.")}
    pfile = tmp_path / "pid.yaml"
    pfile.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    out = tmp_path / "off.csv"
    n = len(pos)
    code = main(["simulate", "--params-file", str(pfile), "--controller", "pid", "--setpoint",
                 SETPOINT, "--t-end", repr(n / RATE), "--sample-period", repr(1 / RATE),
                 "-q", "-o", str(out)])  # fmt: skip
    assert code == 0
    _, table = read_csv(out)
    assert table.shape[0] == n + 1  # the initial row, then one per tick
    np.testing.assert_allclose(table[1:, 1:7], pos, rtol=0, atol=1e-15)
    res = resimulate(bag)
    assert res.ticks == n and res.compared == 4 * n and res.max_abs_diff == 0.0


def test_controller_node_recording_equals_the_controller_run_offline(tmp_path):
    """The device is paused while the controller subscribes, then reset: the controller sees
    every position from the reset on. Replaying those positions through a fresh
    ControllerDevice gives the U sequence the device received (and recorded), exactly."""
    import rclpy
    from rclpy.parameter import Parameter
    from std_srvs.srv import SetBool, Trigger

    from fuzzy_hdc_ros.device.position_controller import ControllerDevice
    from fuzzy_hdc_ros.interface import wire
    from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
    from fuzzy_hdc_ros.node.node import HdcNode

    bag = tmp_path / "graph.mcap"
    rate = 50.0  # the controller's position queue (POSITION_QOS) holds 2 s: none lost under load
    device = {"model": "hdc", "rate_hz": rate, "alpha_levels": 3, "record_path": str(bag)}
    ctl_params = {"kp": 30.0, "ki": 40.0, "setpoint": "sine:0.02,2,0.1", "stale_timeout": 30.0}
    ctx, ex = _context()
    dev = HdcNode(
        context=ctx,
        namespace="/g",
        parameter_overrides=[Parameter(k, value=v) for k, v in device.items()],
    )
    with dev.lock:
        dev.device.pause(True)
    ctl = PositionControllerNode(
        context=ctx,
        namespace="/g",
        parameter_overrides=[Parameter(k, value=v) for k, v in ctl_params.items()],
    )
    probe = rclpy.create_node("probe_rec", context=ctx)
    try:
        for n in (dev, ctl, probe):
            ex.add_node(n)
        assert spin_until(
            ex,
            lambda: (
                ctl.controller.period is not None
                and dev.count_subscribers("/g/position") >= 1
                and dev.count_publishers("/g/valve_voltage") >= 1
            ),
        )

        def call(srv, name, req):
            c = probe.create_client(srv, name)
            assert spin_until(ex, c.service_is_ready)
            f = c.call_async(req)
            assert spin_until(ex, f.done)
            return f.result()

        assert call(Trigger, "/g/fuzzy_hdc/reset", Trigger.Request()).success
        call(SetBool, "/g/fuzzy_hdc/pause", SetBool.Request(data=False))
        assert spin_until(ex, lambda: ctl.controller.positions >= 80)
    finally:
        ex.shutdown(timeout_sec=1.0)
        dev.close()
        for n in (dev, ctl, probe):
            n.destroy_node()
        ctx.try_shutdown()
    res = resimulate(bag)
    assert res.max_abs_diff == 0.0 and res.ticks >= 80
    times: dict = {}
    rec = _read(bag, times)
    configs = [json.loads(m.data) for m in rec["/g/model_config"]]
    assert configs[-1]["event"] == "reset"
    t_reset = times["/g/model_config"][-1]
    received = [m.data for m in rec["/g/valve_voltage"]]
    # every position the device published after the reset, in order (the controller got
    # them all; the last few may have come after it stopped)
    after = [
        m for m, t in zip(rec["/g/position"], times["/g/position"], strict=True) if t > t_reset
    ]
    assert len(after) >= ctl.controller.positions
    replay = ControllerDevice({**ctl_params, "position_rate_hz": rate})
    got: list[float] = []
    replay.start(lambda t, names, msgs: got.append(wire.command_value(msgs[0])))
    for i, m in enumerate(after):
        replay.position(wire.bounds_prefix(3) + np.asarray(m.data).tobytes(), i)
    # the device takes the latest command before each tick (keep-last-1 subscriptions, see
    # docs/NODE.md), so a U superseded before a tick is not received: the recorded commands
    # are the replayed controller's outputs in order, with some left out
    assert 10 <= len(received) <= ctl.controller.positions
    it = iter(got)
    assert all(any(u == g for g in it) for u in received), (received, got)
    assert np.ptp(received) > 0.1
