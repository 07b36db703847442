"""record and play through a real rclpy graph (localhost discovery, random domain)."""

from __future__ import annotations

import random
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from bag_helpers import cli_command, probe_graph, reference_bag, ros_env, spin_until

from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.testing.graph import spin_for, wait_acked, wait_matched, wait_until

#: s for the recorder's executor to take what its middleware has acknowledged (nothing
#: outside the process shows when it has)
TAKE_S = 0.5

rclpy = pytest.importorskip("rclpy")


@pytest.fixture
def graph():
    """(None, node, executor, domain) on a fresh context."""
    domain = random.randint(1, 200)
    with probe_graph(domain, "bag_test") as (node, executor):
        yield None, node, executor, domain


@pytest.mark.slow
def test_record_then_play_round_trip(graph, tmp_path: Path):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

    _ctx, node, executor, domain = graph
    env = ros_env(domain)
    bag = tmp_path / "rec.mcap"
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_pos = node.create_publisher(Float64MultiArray, "/hdc/position", 10)
    pub_alpha = node.create_publisher(Float64MultiArray, "/hdc/alpha_levels", latched)
    pub_u = node.create_publisher(Float64, "/hdc/applied_valve_voltage", 10)
    alpha = Float64MultiArray(data=[0.0, 0.5, 1.0])
    pub_alpha.publish(alpha)
    rec = subprocess.Popen(
        cli_command("record", "-o", str(bag), "-a", "-p", "50"),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # the recorder subscribes once it has discovered a publisher, so it matched that
        # publisher when it subscribed: matched from here means matched both ways
        assert wait_matched(executor, pub_pos, pub_u, pub_alpha)
        n = 50
        for i in range(n):
            m = Float64MultiArray(data=[float(i), float(i) + 1])
            m.layout.dim = [
                MultiArrayDimension(label="alpha", size=1, stride=2),
                MultiArrayDimension(label="bound", size=2, stride=2),
            ]
            pub_pos.publish(m)
            pub_u.publish(Float64(data=i / 100))
            executor.spin_once(timeout_sec=0.01)
        assert wait_acked(pub_pos, pub_u, pub_alpha)
        spin_for(executor, TAKE_S)
    finally:
        rec.send_signal(signal.SIGINT)
        _out, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    with BagReader(bag) as r:
        assert r.has_summary
        pos = [m.msg for m in r.messages(["/hdc/position"])]
        assert [list(m.data) for m in pos] == [[float(i), float(i) + 1] for i in range(n)]
        assert pos[0].layout.dim[1].label == "bound"
        assert [m.msg.data for m in r.messages(["/hdc/alpha_levels"])] == [alpha.data]
        assert r.topics["/hdc/alpha_levels"].offered_qos_profiles[0].durability == (
            "transient_local"
        )
        assert r.topics["/hdc/position"].offered_qos_profiles[0].durability == "volatile"
        assert r.topics["/hdc/applied_valve_voltage"].message_count == n

    # play it back, remapped; the latched topic reaches a late subscriber
    got, got_alpha = [], []
    node.create_subscription(Float64MultiArray, "/replay/position", got.append, 100)
    node.create_subscription(Float64MultiArray, "/hdc/alpha_levels", got_alpha.append, latched)
    play = subprocess.Popen(
        cli_command(
            "play",
            str(bag),
            "--remap",
            "/hdc/position:=/replay/position",
            "-d",
            "5",
            "--rate",
            "4",
            "--topics",
            "/hdc/position",
            "/hdc/alpha_levels",
        ),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        spin_until(executor, lambda: len(got) >= n and got_alpha, limit=30)
    finally:
        _out, err = play.communicate(timeout=30)
    assert play.returncode == 0, err
    assert got_alpha, err
    assert [list(m.data) for m in got] == [[float(i), float(i) + 1] for i in range(n)]
    assert list(got_alpha[0].data) == [0.0, 0.5, 1.0]


def _line_starting(stream, prefix: str, limit: float) -> str | None:
    """The first line of ``stream`` (a pipe) starting with ``prefix``, read for at most
    ``limit`` seconds (None at the end of the stream or the limit)."""
    done: list[str] = []

    def read() -> None:
        for line in stream:
            if line.startswith(prefix):
                done.append(line)
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(limit)
    return done[0] if done else None


def test_record_sigterm_finalizes(graph, tmp_path: Path):
    _ctx, _node, _executor, domain = graph
    bag = tmp_path / "term.mcap"
    rec = subprocess.Popen(
        cli_command("record", "-o", str(bag), "/nothing_here"),
        env=ros_env(domain),
        stderr=subprocess.PIPE,
        text=True,
    )
    first = _line_starting(rec.stderr, "Recording to", limit=60.0)  # its handlers are set
    assert first is not None, "record did not start"
    rec.send_signal(signal.SIGTERM)
    _, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    with BagReader(bag) as r:
        assert r.has_summary and r.message_count == 0 and r.metadata["version"] == 9


@pytest.mark.slow
def test_play_reference_talker(graph):
    from std_msgs.msg import String

    _ctx, node, executor, domain = graph
    got: list[str] = []
    node.create_subscription(String, "/topic", lambda m: got.append(m.data), 10)
    play = subprocess.Popen(
        cli_command("play", str(reference_bag("talker")), "-d", "6", "-r", "5"),  # discovery
        env=ros_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        spin_until(executor, lambda: len(got) >= 10, limit=30)
    finally:
        _, err = play.communicate(timeout=30)
    assert play.returncode == 0, err
    assert got == [f"Hello, world! {i}" for i in range(10)]


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["file", "directory"])
def test_record_sigkill_then_reindex(graph, tmp_path: Path, layout: str):
    """A real ``fuzzy-hdc record`` killed with SIGKILL mid-recording: reindex finalizes what
    reached the file (every closed chunk), a contiguous run from the first message. A killed
    bag directory has no metadata.yaml; its copy is a directory with one."""
    from mcap.reader import make_reader
    from std_msgs.msg import Float64

    _ctx, node, executor, domain = graph
    bag = tmp_path / ("killed.mcap" if layout == "file" else "killed")
    pub = node.create_publisher(Float64, "/hdc/applied_valve_voltage", 1000)
    rec = subprocess.Popen(
        cli_command("record", "-o", str(bag), "/hdc/applied_valve_voltage", "--chunk-size", "2000"),
        env=ros_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert wait_matched(executor, pub)
        file = bag / "killed_0.mcap" if layout == "directory" else bag
        start = _size(file)
        for i in range(600):
            pub.publish(Float64(data=float(i)))
            executor.spin_once(timeout_sec=0.002)
        assert wait_acked(pub)
        assert _grows_then_settles(file, start)
    finally:
        rec.send_signal(signal.SIGKILL)
        rec.communicate(timeout=30)
    assert rec.returncode == -signal.SIGKILL
    if layout == "directory":
        assert sorted(p.name for p in bag.iterdir()) == ["killed_0.mcap"]  # no metadata.yaml
    copy = tmp_path / ("copy.mcap" if layout == "file" else "copy")
    done = subprocess.run(
        cli_command("reindex", str(bag), "-o", str(copy)),
        env=ros_env(domain),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "no usable summary (file is truncated)" in done.stderr
    inside = copy if layout == "file" else copy / "copy_0.mcap"
    with open(inside, "rb") as fh:
        values = [m for _s, _c, m in make_reader(fh, validate_crcs=True).iter_messages()]
    from rosbags.highlevel import AnyReader

    with AnyReader([copy]) as reader:  # rosbags reads a directory through its metadata.yaml
        got = [reader.deserialize(raw, c.msgtype).data for c, _t, raw in reader.messages()]
    assert len(got) == len(values) > 100  # several 2000-byte chunks were closed
    assert got == [float(i) for i in range(len(got))]


def _size(path: Path) -> int:
    return path.stat().st_size if path.exists() else -1


def _grows_then_settles(path: Path, start: int, quiet: float = 0.5, limit: float = 30.0) -> bool:
    """Until the file at ``path`` has grown past ``start`` bytes and then kept its size for
    ``quiet`` s (the writer has closed the chunks it will close), at most ``limit`` s."""
    last = {"size": _size(path), "since": time.monotonic()}

    def settled() -> bool:
        size, now = _size(path), time.monotonic()
        if size != last["size"]:
            last.update(size=size, since=now)
        return size > start and now - last["since"] >= quiet

    return wait_until(settled, limit, step=0.05)


def _publish_until_recorded(node, executor, pub, msgs, limit: float = 30.0) -> None:
    """Publish ``msgs`` once the recorder has matched ``pub`` (it subscribed after it had
    discovered the publisher: matched both ways), then until they are acknowledged and
    taken."""
    assert wait_matched(executor, pub, limit=limit)
    for m in msgs:
        pub.publish(m)
        executor.spin_once(timeout_sec=0.005)
    assert wait_acked(pub, limit=limit)
    spin_for(executor, TAKE_S)


@pytest.mark.slow
def test_record_directory_with_a_remap_records_the_remapped_name(graph, tmp_path: Path):
    """``record -o NAME /position --ros-args -r /position:=/other`` subscribes to /other and
    records it under that name, in rosbag2's directory layout that rosbags and mcap read."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import Float64

    _ctx, node, executor, domain = graph
    bag = tmp_path / "run"
    pub = node.create_publisher(Float64, "/other", 100)
    decoy = node.create_publisher(Float64, "/position", 100)  # not what the remap asks for
    rec = subprocess.Popen(
        cli_command("record", "-o", str(bag), "/position", "--ros-args", "-r",
                    "/position:=/other", "-r", "__node:=my_recorder"),
        env=ros_env(domain),
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        assert spin_until(executor, lambda: "my_recorder" in node.get_node_names())
        decoy.publish(Float64(data=-1.0))
        _publish_until_recorded(node, executor, pub, [Float64(data=i / 4) for i in range(25)])
    finally:
        rec.send_signal(signal.SIGINT)
        _out, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    assert decoy.get_subscription_count() == 0
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        assert [c.topic for c in reader.connections] == ["/other"]
        got = [store.deserialize_cdr(raw, c.msgtype).data for c, _t, raw in reader.messages()]
    assert got == [i / 4 for i in range(25)]
    inside = [m.ros_msg.data for m in read_ros2_messages(str(bag / "run_0.mcap"))]
    assert inside == got


@pytest.mark.slow
def test_record_with_use_sim_time_stamps_ros_time_and_waits_for_clock(graph, tmp_path: Path):
    """With ``-p use_sim_time:=true`` the recorder subscribes only once /clock runs, and log
    times are the published ROS time (5000 s), not the wall time."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    _ctx, node, executor, domain = graph
    bag = tmp_path / "sim.mcap"
    pub = node.create_publisher(Float64, "/u", 100)
    clock_pub = node.create_publisher(
        Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    sim = [5000 * 10**9]

    def tick() -> None:
        sim[0] += 10_000_000
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(sim[0], 10**9)
        clock_pub.publish(c)

    rec = subprocess.Popen(
        cli_command("record", "-o", str(bag), "/u", "--ros-args", "-p", "use_sim_time:=true"),
        env=ros_env(domain),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert wait_matched(executor, clock_pub)
        spin_for(executor, 1.5)
        assert pub.get_subscription_count() == 0  # no /clock yet: not subscribed
        node.create_timer(0.01, tick)
        first = sim[0]
        _publish_until_recorded(node, executor, pub, [Float64(data=float(i)) for i in range(20)])
        last = sim[0]
    finally:
        rec.send_signal(signal.SIGINT)
        _out, err = rec.communicate(timeout=30)
    assert rec.returncode == 0, err
    with BagReader(bag) as r:
        msgs = list(r.messages(["/u"]))
    assert [m.msg.data for m in msgs] == [float(i) for i in range(20)]
    assert all(first < m.log_time_ns <= last for m in msgs)  # ROS time, not ~1.8e18 ns wall
