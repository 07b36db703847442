"""``fuzzy-hdc play``: the bag clock (``--clock``), ``--start-paused`` with the player's
services, ``--exclude``, and ``--ros-args`` remaps, seen by a probe subscriber in a real rclpy
graph (localhost discovery, random domain)."""

from __future__ import annotations

import contextlib
import random
import subprocess
from pathlib import Path

import pytest
from bag_helpers import cli_command, probe_graph, ros_env, spin_until

from fuzzy_hdc_ros.testing.graph import spin_for, spin_until_quiet, wait_matched

rclpy = pytest.importorskip("rclpy")

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
PLAYER = "/fuzzy_hdc_player"


# ---------------------------------------------------------------- through a graph
def _bag(path: Path, n: int, period_ms: int = 20) -> Path:
    """/velocity (Float64, -i) from T0 and /position (i) from T0 + 10 ms, every period, and a
    /clock of the bag's own with times no player clock can show (42 s)."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.bag.writer import open_bag

    with open_bag(path) as w:
        for i in range(n):
            t = T0 + (10 + i * period_ms) * MS
            w.write("/velocity", Float64(data=-float(i)), t - 10 * MS)
            w.write("/position", Float64(data=float(i)), t)
            c = Clock()
            c.clock.sec = 42
            w.write("/clock", c, t)
    return path


class Player:
    """Clients of the player's services, created (and discovered) before playback starts."""

    def __init__(self, node, executor) -> None:
        from std_srvs.srv import Empty, Trigger

        self.executor = executor
        self.clients = {
            name: node.create_client(Empty if kind == "e" else Trigger, f"{PLAYER}/{name}")
            for name, kind in [("pause", "e"), ("resume", "e"), ("toggle_paused", "e"),
                               ("is_paused", "t"), ("play_next", "t")]
        }  # fmt: skip
        for name, client in self.clients.items():
            assert spin_until(executor, client.service_is_ready), name

    def __call__(self, name: str):
        client = self.clients[name]
        future = client.call_async(client.srv_type.Request())
        assert spin_until(self.executor, future.done, 30.0), name
        return future.result()


def _start_player(domain: int, *argv: str) -> subprocess.Popen:
    return subprocess.Popen(
        cli_command("play", *argv),
        env=ros_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@contextlib.contextmanager
def _running(play: subprocess.Popen):
    """Kill the player if it still runs; a failure inside names the player's stderr."""
    try:
        yield
    except AssertionError as exc:
        if play.poll() is None:
            play.kill()
        _out, err = play.communicate(timeout=30)
        raise AssertionError(f"{exc}\nplayer stderr: {err}") from None
    finally:
        if play.poll() is None:
            play.kill()


@pytest.mark.slow
def test_start_paused_clock_play_next_exclude_and_ros_args_remap(tmp_path: Path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    n = 20
    bag = _bag(tmp_path / "bag", n)
    domain = random.randint(1, 200)
    with probe_graph(domain) as (node, executor):
        other, position, velocity, clock = [], [], [], []
        sub = node.create_subscription(Float64, "/other", lambda m: other.append(m.data), 100)
        node.create_subscription(Float64, "/position", lambda m: position.append(m.data), 100)
        node.create_subscription(Float64, "/velocity", lambda m: velocity.append(m.data), 100)
        best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        clock_sub = node.create_subscription(
            Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
            best_effort,
        )  # fmt: skip
        play = _start_player(
            domain, str(bag), "--clock", "50", "-p", "--exclude", "/vel.*",
            "--ros-args", "-r", "/position:=/other",
        )  # fmt: skip
        with _running(play):
            assert wait_matched(executor, sub, clock_sub)  # the player's publishers
            call = Player(node, executor)
            assert spin_until(executor, lambda: len(clock) >= 5)
            assert set(clock) == {T0}  # paused at the bag's start: the clock stands still
            assert call("is_paused").success
            spin_for(executor, 0.5)
            assert other == []  # nothing is published while paused
            res = call("play_next")
            assert res.success and res.message == "/other"
            assert spin_until(executor, lambda: len(other) == 1)
            seen = len(clock)
            assert spin_until(executor, lambda: len(clock) >= seen + 3)
            assert clock[-1] == T0 + 10 * MS  # the clock jumped to the message played
            call("toggle_paused")
            assert spin_until(executor, lambda: play.poll() is not None, limit=60)
            spin_until(executor, lambda: len(other) >= n, limit=5)
        _out, err = play.communicate(timeout=30)
    assert play.returncode == 0, err
    assert other == [float(i) for i in range(n)]
    assert position == [] and velocity == []  # remapped away; excluded
    end = T0 + (10 + (n - 1) * 20) * MS
    assert all(T0 <= c <= end for c in clock)  # the bag's own /clock (42 s) was not played
    assert clock == sorted(clock) and clock[-1] > T0 + 10 * MS


@pytest.mark.slow
def test_pause_stops_publishing_until_resume(tmp_path: Path):
    from std_msgs.msg import Float64

    n = 200
    bag = _bag(tmp_path / "bag", n)  # 4 s of messages
    domain = random.randint(1, 200)
    with probe_graph(domain) as (node, executor):
        got: list[float] = []
        sub = node.create_subscription(Float64, "/position", lambda m: got.append(m.data), 200)
        play = _start_player(domain, str(bag), "--start-paused", "--topics", "/position")
        with _running(play):
            assert wait_matched(executor, sub)  # the player's publisher
            call = Player(node, executor)
            call("resume")
            assert spin_until(executor, lambda: len(got) >= 10)
            call("pause")
            assert spin_until_quiet(executor, got, limit=20.0)  # what was in flight arrived
            held = len(got)
            spin_for(executor, 1.0)
            assert len(got) == held < n  # paused for 1 s: nothing more
            assert call("play_next").success
            assert spin_until(executor, lambda: len(got) == held + 1)
            call("resume")
            assert not call("is_paused").success
            assert spin_until(executor, lambda: play.poll() is not None, limit=60)
            spin_until(executor, lambda: len(got) >= n, limit=5)
        _out, err = play.communicate(timeout=30)
    assert play.returncode == 0, err
    assert got == [float(i) for i in range(n)]
