"""Re-simulation of node recordings (``simulate --input FILE.mcap``), offline bags
(``simulate -o FILE.mcap``) read back by an independent decoder, and the demo end to end."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from node_helpers import Graph
from std_msgs.msg import Float64, Float64MultiArray

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.offline.output import read_csv

REPO = Path(__file__).resolve().parents[2]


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


@pytest.mark.slow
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
