"""Command-line habits (issue 26, 28): ``command -w`` sends as soon as the subscriber matches
and never stalls, its errors are one line and exit 2, a closed stdout pipe ends a command
quietly, ``hdc_node`` warns about arguments outside ``--ros-args``, and ``record_path``
without ``.mcap`` writes rosbag2's bag directory."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import cli_command, probe_graph, reference_bag, ros_env
from node_helpers import Graph


@pytest.mark.slow
def test_command_w_sends_within_half_a_second_of_the_match_and_never_stalls():
    """From the subscriber's side: the first message arrives within 0.5 s of its match with
    the command's publisher (before: 1-2 s), and no gap between messages is longer than a
    fraction of a second (before: a 3 s stall after the first one)."""
    from std_msgs.msg import Float64

    domain = random.randint(1, 200)
    rate, count = 50.0, 50
    with probe_graph(domain) as (node, executor):
        got: list[float] = []
        sub = node.create_subscription(
            Float64, "/cmd_habits", lambda m: got.append(time.monotonic()), 100
        )
        proc = subprocess.Popen(
            cli_command("command", "const:0.5", "-t", "/cmd_habits", "-r", str(rate),
                        "--times", str(count), "-w", "1", "-q"),
            env=ros_env(domain), stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        matched = None
        try:
            end = time.monotonic() + 120
            while (len(got) < count or matched is None) and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.001)
                if matched is None and sub.get_publisher_count() > 0:
                    matched = time.monotonic()
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, proc.stderr.read()
    assert matched is not None and len(got) == count, (matched, len(got))
    assert got[0] - matched <= 0.5, got[0] - matched
    gaps = np.diff(got)
    assert gaps.max() < 0.5, gaps.max()  # 20 ms apart; the stall was 3 s
    assert got[-1] - got[0] == pytest.approx((count - 1) / rate, abs=0.5)


def test_command_without_a_subscriber_is_one_line_and_exit_2():
    domain = random.randint(1, 200)
    run = subprocess.run(
        cli_command("command", "const:0.1", "-t", f"/nobody_{random.randrange(1 << 30)}",
                    "-w", "1", "--wait-timeout", "2"),
        env=ros_env(domain), capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    err = run.stderr.strip().splitlines()
    assert run.returncode == 2, run.stderr
    assert len(err) == 1 and err[0].startswith("fuzzy-hdc command: error: no subscriber on ")
    assert err[0].endswith("after 2 s")


def _closed_pipe_run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``argv`` with stdout a pipe whose reader is gone before it writes (as after ``| head``)."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run(argv, stdout=w, stderr=subprocess.PIPE, text=True, timeout=300,
                              cwd=cwd, env=ros_env(random.randint(1, 200)))  # fmt: skip
    finally:
        os.close(w)


@pytest.fixture(scope="module")
def node_bag(tmp_path_factory) -> Path:
    """A short offline run of the cylinder written as a bag (what ``plot`` draws)."""
    out = tmp_path_factory.mktemp("pipe") / "sim.mcap"
    run = subprocess.run(
        cli_command("simulate", "--model", "hdc", "-K", "3", "--t-end", "0.02",
                    "--input", "const:0.5", "-o", str(out), "-q"),
        env=ros_env(random.randint(1, 200)), capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    return out


@pytest.mark.parametrize(
    "argv",
    [["info", "TALKER"], ["info", "TALKER", "--topic-name"], ["help", "profiles"],
     ["plot", "NODE_BAG", "-o", "out.png"]],
    ids=["info", "info-topic-names", "help", "plot"],
)  # fmt: skip
def test_a_closed_pipe_ends_quietly(argv, tmp_path, request):
    """No ``Broken pipe`` error, no traceback: the exit code of a command that SIGPIPE ended
    (141), and the work done (plot's PNG) kept."""
    subs = {"TALKER": str(reference_bag("talker"))}
    if "NODE_BAG" in argv:
        subs["NODE_BAG"] = str(request.getfixturevalue("node_bag"))
    run = _closed_pipe_run(cli_command(*[subs.get(a, a) for a in argv]), tmp_path)
    assert run.returncode == 128 + signal.SIGPIPE, run.stderr
    assert run.stderr == "", run.stderr
    if argv[0] == "plot":
        assert (tmp_path / "out.png").stat().st_size > 0


def test_info_piped_into_head_prints_no_error(tmp_path):
    """The shell pipe of the issue: ``fuzzy-hdc info BAG | head -1``."""
    import shlex

    cmd = " ".join(shlex.quote(a) for a in cli_command("info", str(reference_bag("talker"))))
    run = subprocess.run(["sh", "-c", f"{cmd} | head -c 1 >/dev/null"], capture_output=True,
                         text=True, timeout=300, env=ros_env(1))  # fmt: skip
    assert run.returncode == 0, run.stderr
    for word in ("Broken pipe", "error", "Traceback", "Exception ignored"):
        assert word not in run.stderr, run.stderr


def test_a_node_argument_outside_ros_args_gets_a_one_line_warning():
    """``hdc_node -p rate_hz:=200.0`` (no ``--ros-args``): rcl ignores it; the node says so
    in one line, naming the argument and the form that works, before anything else."""
    env = ros_env(random.randint(1, 200))
    proc = subprocess.Popen([sys.executable, "-m", "fuzzy_hdc_ros.node.main", "-p",
                             "rate_hz:=200.0", "--ros-args", "-r", "__ns:=/warned"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        first = proc.stderr.readline()
    finally:
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=300)[1]
    assert first.startswith("hdc_node: warning: ignored argument(s) outside --ros-args: "), (
        first + rest
    )
    assert "-p rate_hz:=200.0" in first and "hdc_node --ros-args -p rate_hz:=200.0" in first
    assert "Traceback" not in rest and proc.returncode == 0, rest


def test_record_path_without_mcap_writes_a_bag_directory_rosbags_opens(tmp_path):
    """``record_path:=run`` -> ``run/run_0.mcap`` and ``run/metadata.yaml`` (as ``record -o
    run``), which rosbags' reader (an independent implementation) opens as a rosbag2 bag."""
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import Float64MultiArray

    bag = tmp_path / "run"
    g = Graph({"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 3,
               "record_path": str(bag)})  # fmt: skip
    try:
        pos = g.listen("position", Float64MultiArray)
        assert g.spin_until(lambda: len(pos) >= 10)
        assert g.node.out.recorder.error is None
    finally:
        g.close()
    assert bag.is_dir() and sorted(p.name for p in bag.iterdir()) == [
        "metadata.yaml",
        "run_0.mcap",
    ]
    with Reader(bag) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        assert reader.message_count == sum(topics.values()) > 0
    assert topics.get("/t/position", 0) >= 10, topics
