"""Re-simulation of node recordings (``simulate --input FILE.mcap``) and offline bags
(``simulate -o FILE.mcap``) read back by an independent decoder (the demo end to end:
test_demo.py)."""

from pathlib import Path

import numpy as np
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


def test_the_attainable_set_with_live_refinement_re_simulates_to_the_bit(tmp_path, capsys):
    """The node's attainable set adopts refinement rounds on a schedule of model steps (not
    of the background thread's progress): re-simulating its bag gives a difference of 0,
    also after the design grew during the recording."""
    from diagnostic_msgs.msg import DiagnosticArray

    bag = tmp_path / "ext.mcap"
    g = Graph({"model": "hdc", "solution": "extension", "rate_hz": 200.0, "alpha_levels": 3,
               "coulomb_friction": [90.0, 120.0, 150.0], "extension_edge_points": 0,
               "record_path": str(bag)})  # fmt: skip
    try:
        diag = g.listen("/diagnostics", DiagnosticArray)
        pos = g.listen("position", Float64MultiArray)
        g.publisher(Float64, "valve_voltage").publish(Float64(data=0.6))

        def samples() -> list[int]:
            vals = [{kv.key: kv.value for st in d.status for kv in st.values} for d in diag]
            return [int(v["extension_samples"]) for v in vals if "extension_samples" in v]

        # the first round is adopted after 3000 model steps (0.3 s at the 1e-4 s step)
        assert g.spin_until(lambda: len(set(samples())) >= 2 and len(pos) >= 100, limit=120)
    finally:
        g.close()
    assert samples()[-1] > samples()[0]
    assert main(["simulate", "--input", str(bag)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.endswith("max |difference| = 0"), line
