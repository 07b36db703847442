"""``fuzzy-hdc demo`` as a newcomer runs it from a fresh clone (an empty JIT cache), on a
machine where another graph publishes ``position``, ``valve_voltage`` and a
``model_config`` on the user's ROS domain: the demo says that it compiles, keeps to a domain
of its own and to its own node, and its first picture shows bands a user can see (checked
on the data it is drawn from, against rosbags' reading of the bag)."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import ros_env

from fuzzy_hdc_ros.testing.graph import ProbeGraph, random_domain

rclpy = pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[2]
#: what the foreign graph publishes (no demo value looks like it)
FOREIGN_U, FOREIGN_Y = 0.77, 9.0

pytestmark = pytest.mark.slow


class ForeignGraph:
    """A graph on ``domain`` that publishes ``position``, ``valve_voltage`` and a latched
    ``model_config`` at 50 Hz from a thread, as another user's node would."""

    def __init__(self, domain: int) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import Float64, Float64MultiArray, String

        self.graph = ProbeGraph("foreign", domain_id=domain)
        probe = self.graph.probe
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pos = probe.create_publisher(Float64MultiArray, "/position", 10)
        self.u = probe.create_publisher(Float64, "/valve_voltage", 10)
        self.cfg = probe.create_publisher(String, "/model_config", latched)
        self.cfg.publish(String(data=json.dumps({"model": "hdc", "parameters": {}})))
        self.msgs = (Float64MultiArray(data=[FOREIGN_Y, FOREIGN_Y]), Float64(data=FOREIGN_U))
        # the graph is live: a listener on the same domain hears it
        heard = self.graph.listen("position", Float64MultiArray)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        assert self.graph.spin_until(lambda: heard, 10.0), "the foreign graph is not heard"

    def _run(self) -> None:
        while not self.stop.wait(0.02):
            self.pos.publish(self.msgs[0])
            self.u.publish(self.msgs[1])

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5.0)
        self.graph.close()


def fresh_env(domain: int, cache: Path) -> dict[str, str]:
    """A process on ``domain`` with an empty JIT cache of its own (as a fresh clone)."""
    env = ros_env(domain) | {"NUMBA_CACHE_DIR": str(cache)}
    return {k: v for k, v in env.items() if not k.startswith("NUMBA_") or k == "NUMBA_CACHE_DIR"}


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo's output directory, its output (stdout and stderr in one stream, in order)
    and the user's domain: run as ``make demo`` does (its defaults), with an empty JIT cache
    and a foreign graph on the user's domain."""
    out = tmp_path_factory.mktemp("demo")
    cache = tmp_path_factory.mktemp("numba_cache")
    domain = random_domain()
    foreign = ForeignGraph(domain)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "fuzzy_hdc_ros.cli.main", "demo", "-o", str(out)],
            env=fresh_env(domain, cache),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=1200,
            cwd=REPO,
        )
    finally:
        foreign.close()
    assert proc.returncode == 0, proc.stdout[-5000:]
    return out, proc.stdout, domain


def _rosbags(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """(log time, message) per topic, read by rosbags (an independent reader)."""
    from rosbags.highlevel import AnyReader

    got: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            got.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return got


def test_a_first_demo_says_it_compiles_and_its_node_does_not_again(demo):
    _, output, _ = demo
    lines = output.splitlines()
    notice = next(i for i, x in enumerate(lines) if x.startswith("fuzzy-hdc demo: compiling"))
    start = next(i for i, x in enumerate(lines) if x.startswith("demo: starting hdc_node"))
    assert notice < start  # the compile is announced before anything waits on it
    assert any(
        x.startswith("fuzzy-hdc demo: numba kernels compiled in") for x in lines[notice:start]
    )
    assert not any(x.startswith("hdc_node: compiling") for x in lines)  # it loads the cache


def test_the_demo_keeps_to_its_own_domain_and_node(demo):
    out, output, domain = demo
    assert "Traceback" not in output
    line = next(x for x in output.splitlines() if "of its own" in x)
    own = int(line.split("ROS domain ")[1].split()[0])
    assert own != domain and f"yours, {domain}," in line
    msgs = _rosbags(out / "demo.mcap")
    sent = [m.data for _, m in msgs["/valve_voltage"]]
    assert len(sent) > 100 and FOREIGN_U not in sent  # only the demo's commands reached it
    assert max(np.abs(sent)) <= 0.25 + 1e-12 and sent[-1] == 0.0  # sine:-0.25,0.5, --final 0
    assert all(FOREIGN_Y not in m.data for _, m in msgs["/position"])
    (cfg,) = [json.loads(m.data) for _, m in msgs["/model_config"]]
    assert cfg["parameters"]["hardware_id"].startswith("fuzzy_hdc_demo_")
    assert {"viscous_friction", "coulomb_friction", "bulk_modulus", "disturbance_spread"} <= set(
        cfg["fuzzy_parameters"]
    )  # the uncertain cylinder of config/hdc_uncertain.yaml
    assert cfg["solution"] == "extension"


def test_the_demo_picture_shows_a_position_band_of_millimetres(demo):
    """alpha = 0 position band at least 1 mm wide (median over the driven time), on the data
    demo.png is drawn from, which starts at the start of motion; both against the bag as
    rosbags reads it."""
    from fuzzy_hdc_ros.cli.demo import MOVING_U, demo_bands

    out, _, _ = demo
    bag = out / "demo.mcap"
    msgs = _rosbags(bag)
    moving = [t for t, m in msgs["/valve_voltage"] if abs(m.data) > MOVING_U]
    t0, t1 = moving[0], msgs["/valve_voltage"][-1][0]
    pos = [(t, np.asarray(m.data)) for t, m in msgs["/position"]]
    driven = np.array([d for t, d in pos if t0 <= t <= t1])
    widths = driven[:, 1] - driven[:, 0]  # [lo(alpha=0), up(alpha=0), ...]
    assert len(driven) > 500 and np.median(widths) >= 1e-3, np.median(widths)

    data, (since, until) = demo_bands(bag)
    assert since == t0 and until > t1
    p = data.states["position"]
    assert p.t[0] < 0.05 and p.t[-1] == pytest.approx((until - t0) / 1e9, abs=0.05)
    inside = np.array([d for t, d in pos if since <= t <= until])
    assert p.lower[:, 0].min() == inside[:, 0].min()  # the envelope of the recorded cuts
    assert p.upper[:, 0].max() == inside[:, 1].max()
    drawn = (p.upper[:, 0] - p.lower[:, 0])[p.t <= (t1 - t0) / 1e9]
    assert np.median(drawn) >= 1e-3  # what the picture draws over the driven time, too
    # from the start of motion: the piston is at its initial 0.1 m when the picture begins
    # and has left it within the first second
    mid = 0.5 * (p.lower[:, -1] + p.upper[:, -1])
    assert abs(mid[0] - 0.1) < 2e-3 and np.abs(mid[p.t < 1.0] - 0.1).max() > 0.02
    png = (out / "demo.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_demo_recording_is_complete_and_reproduced(demo):
    """What the demo leaves is a real recording: every state topic in each tick, and the
    offline re-simulation reproduces every recorded bounds message."""
    from mcap_ros2.reader import read_ros2_messages

    from fuzzy_hdc_ros.offline.resimulate import resimulate

    out, output, _ = demo
    bag = out / "demo.mcap"
    counts: dict[str, int] = {}
    for m in read_ros2_messages(str(bag)):
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
    n = counts["/position"]
    assert n > 6 * 200  # 6 s of driving at 200 Hz and more
    assert all(counts[f"/{s}"] == n for s in ("velocity", "pressure_a", "pressure_b"))
    res = resimulate(bag)
    assert res.compared == 4 * n and res.max_abs_diff == 0.0
    assert (out / "demo_attainable.png").read_bytes()[:4] == b"\x89PNG"
    assert "max |difference| = 0" in output


def test_a_demo_that_cannot_go_on_says_why_in_one_line(tmp_path):
    """A node that is not up in time: the cause in one line as the last line, exit 2, no
    traceback (the node, stopped while it starts, leaves none either)."""
    argv = ["demo", "-o", str(tmp_path), "--start-timeout", "0.01"]
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzy_hdc_ros.cli.main", *argv],
        env=ros_env(random_domain()),  # the JIT cache of the tree: no compile
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last == "fuzzy-hdc demo: error: hdc_node did not start within 0.01 s (--start-timeout)"
