"""Re-simulation of node recordings (``simulate --input FILE.mcap``), offline bags
(``simulate -o FILE.mcap``) read back by an independent decoder, and the demo end to end."""

import subprocess
import sys
from pathlib import Path

import numpy as np
from node_helpers import Graph
from std_msgs.msg import Float64, Float64MultiArray

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.offline.output import read_csv

REPO = Path(__file__).resolve().parents[1]


def _record(tmp_path: Path, overrides: dict, commands: list[tuple[str, float]]) -> Path:
    bag = tmp_path / "node.mcap"
    g = Graph({**overrides, "record_path": str(bag)})
    try:
        pos = g.listen("position", Float64MultiArray)
        pubs = {}
        for topic, value in commands:
            pubs.setdefault(topic, g.publisher(Float64, topic)).publish(Float64(data=value))
            n = len(pos)
            g.spin_until(lambda n=n: len(pos) >= n + 4)
    finally:
        g.close()
    return bag


def test_simulate_input_bag_reproduces_the_recorded_hdc_bounds(tmp_path, capsys):
    over = {"model": "hdc", "rate_hz": 200.0, "alpha_levels": 4, "publish_every": 2}
    cmds = [("valve_voltage", 0.5), ("disturbance_force", 200.0), ("valve_voltage", -0.8)]
    bag = _record(tmp_path, over, cmds)
    out = tmp_path / "re.csv"
    assert main(["simulate", "--input", str(bag), "-o", str(out)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.endswith("max |difference| = 0"), line
    header, data = read_csv(out)
    assert header[1] == "position_lower_0" and header[-1] == "pressure_b_upper_3"
    assert len(data) >= 6
    # the re-simulated rows are the recorded bounds, decoded by rosbags (independent reader)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith("/position")]
        rec = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(conns)]
    np.testing.assert_array_equal(np.array(rec), data[:, 1:9])


def test_simulate_output_bag_is_read_back_by_mcap_ros2(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    bag, csv = tmp_path / "off.mcap", tmp_path / "off.csv"
    run = ["simulate", "-K", "3", "--dt", "1e-4", "--t-end", "1", "--init",
           "position=-0.1,0,0,0.1", "-q", "-o"]  # fmt: skip
    assert main([*run, str(bag)]) == 0
    assert main([*run, str(csv)]) == 0
    _, table = read_csv(csv)
    got = {"/position": [], "/velocity": [], "/applied_valve_voltage": []}
    for m in read_ros2_messages(str(bag)):
        if m.channel.topic in got:
            got[m.channel.topic].append(m.ros_msg.data)
        if m.channel.topic == "/position":
            assert [d.label for d in m.ros_msg.layout.dim] == ["alpha", "bound"]
            assert [d.size for d in m.ros_msg.layout.dim] == [3, 2]
    np.testing.assert_array_equal(np.array(got["/position"]), table[:, 1:7])
    np.testing.assert_array_equal(np.array(got["/velocity"]), table[:, 7:13])
    np.testing.assert_allclose(got["/applied_valve_voltage"], np.sin(table[:, 0]), atol=1e-12)


def test_demo_runs_end_to_end(tmp_path):
    """The demo ends by itself, and what it leaves is a real recording: an independent reader
    finds the ticks, and re-simulating the bag reproduces every recorded bounds message."""
    from mcap_ros2.reader import read_ros2_messages

    from fuzzy_hdc_ros.offline.resimulate import resimulate

    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_hdc_ros.cli.main", "demo", "-o", str(tmp_path), "-d", "2"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    bag = tmp_path / "demo.mcap"
    counts: dict[str, int] = {}
    voltages = []
    for m in read_ros2_messages(str(bag)):
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        if m.channel.topic == "/applied_valve_voltage":
            voltages.append(m.ros_msg.data)
    # 2 s of driving at 200 Hz and more: hundreds of ticks, every state topic in each
    n = counts["/position"]
    assert n > 300
    assert all(counts[f"/{s}"] == n for s in ("velocity", "pressure_a", "pressure_b"))
    assert max(voltages) > 0.3 and min(voltages) < -0.3  # the sine:0.4 profile was applied
    res = resimulate(bag)
    assert res.compared == 4 * n and res.max_abs_diff == 0.0
    assert (tmp_path / "demo.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "demo_attainable.png").read_bytes()[:4] == b"\x89PNG"
    # the node ran the uncertain cylinder: its model_config names the fuzzy parameters
    import json

    cfg = next(
        m.ros_msg.data for m in read_ros2_messages(str(bag)) if m.channel.topic == "/model_config"
    )
    fuzzy = json.loads(cfg)["fuzzy_parameters"]
    assert {"viscous_friction", "coulomb_friction", "bulk_modulus", "disturbance_spread"} <= set(
        fuzzy
    )


def test_a_tick_that_diverged_is_re_simulated_into_the_same_fault(tmp_path, monkeypatch):
    """A tick publishes its applied input before its step, so the bag of a device that
    diverged holds that tick's input and no state. Re-simulation meets the same divergence
    there, holds like the device until its reset, and still reproduces every recorded state.
    The divergence is forced by a non-finite command that got past the checks (patched)."""
    from fuzzy_hdc_ros.bag.writer import BagWriter
    from fuzzy_hdc_ros.device.device import Device
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.offline.resimulate import resimulate

    model = registry.get("dry_friction")
    now = [1_700_000_000_000_000_000]
    bag = tmp_path / "diverged.mcap"
    dev = Device(model, {"rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 3}, clock=lambda: now[0])
    with BagWriter(bag) as w:
        for c in dev.outputs:
            w.add_topic(f"/{c.topic}", c.type)

        def sink(t_ns, names, msgs):
            for name, data in zip(names, msgs, strict=True):
                w.write(f"/{name}", data, t_ns)

        dev.start(sink)
        dev.command(topics.VALVE_VOLTAGE, 0.7, now[0])
        dev.tick(now[0])
        for i in range(16):
            now[0] += 10_000_000
            if i == 10:
                with monkeypatch.context() as m:
                    m.setattr(dev.u_cmd, "current", lambda t: float("inf"))
                    assert dev.tick(now[0]) == 0
                fault = dev.fault
                assert fault is not None and "not finite" in fault
                assert dev.reset()[0]
                dev.tick(now[0])  # the schedule starts again
            else:
                assert dev.tick(now[0]) == 1
    assert dev.ticks == 5  # since the reset; 10 before the fault
    res = resimulate(bag)
    assert len(res.faults) == 1 and res.faults[0] in fault  # the same time and state
    assert res.ticks == 15 and res.compared == 15 * model.n_states
    assert res.max_abs_diff == 0.0
