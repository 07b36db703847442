"""Fault injection against ``hdc_node`` running as its own process: a command flood from
another process, SIGKILL while recording followed by ``fuzzy-hdc reindex``, and a full disk
on a small tmpfs. Each case asserts what survived. (Bad values, parameter attacks and
service bursts: test_node_habits.py; bad start-ups: test_node_startup.py.) The long run is
``make soak``."""

from __future__ import annotations

import contextlib
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from bag_helpers import cli_command, probe_graph, ros_env, small_tmpfs, spin_until

from fuzzy_hdc_ros.testing.graph import spin_until_quiet, wait_until

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _node(ns: str, *params: str) -> list[str]:
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args", "-r", f"__ns:={ns}"]
    for p in params:
        cmd += ["-p", p]
    return cmd


def _values(msg) -> dict[str, str]:
    return {kv.key: kv.value for st in msg.status for kv in st.values}


@contextlib.contextmanager
def _process(cmd: list[str], env: dict):
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


@pytest.mark.slow
@pytest.mark.parametrize("qos", ["reliable", "best_effort"])
def test_a_flood_from_another_process_leaves_ticks_diagnostics_and_services(qos, tmp_path):
    domain = random.randint(1, 200)
    env = ros_env(domain)
    ns = "/flood"
    cmd = _node(ns, "command_timeout:=0.0", "max_valve_voltage:=1000000.0")
    with _process(cmd, env) as node, probe_graph(domain) as (probe, ex):
        pos, applied, diags = [], [], []
        probe.create_subscription(Float64MultiArray, f"{ns}/position", pos.append, 100)
        probe.create_subscription(Float64, f"{ns}/applied_valve_voltage", applied.append, 100)
        probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        pause = probe.create_client(SetBool, f"{ns}/fuzzy_hdc/pause")
        assert spin_until(ex, lambda: len(pos) >= 3, 90), node.stderr.read1()
        origin = float(int(time.time()) - 1)
        flood = [
            sys.executable, "-m", "tools.bench.flood", "publish",
            "--topic", f"{ns}/valve_voltage", "--rate", "0", "--seconds", "4",
            "--origin", repr(origin), "--qos", qos, "--times", str(tmp_path / "sent.npy"),
        ]  # fmt: skip
        flooder = subprocess.Popen(flood, env=env, stdout=subprocess.PIPE, text=True)
        # the flood has begun when a command it sent (its send time, > 0) was applied
        assert spin_until(ex, lambda: applied and applied[-1].data > 0, 60)
        n_pos, n_diag = len(pos), len(diags)
        fut = pause.call_async(SetBool.Request(data=False))
        assert spin_until(ex, fut.done, 30) and fut.result().success  # a service answers
        spin_until(ex, lambda: flooder.poll() is not None, 60)
        sent, _took, last = flooder.communicate(timeout=30)[0].split()
        during_pos, during_diag = len(pos) - n_pos, len(diags) - n_diag
        # the latest command wins: the last one sent is applied once the flood is over (a
        # best-effort flood may lose its last messages: then one sent just before them)
        if qos == "reliable":
            assert spin_until(ex, lambda: applied[-1].data == float(last), 30)
        else:
            spin_until(ex, lambda: applied[-1].data == float(last), 5)
            assert float(last) - 0.5 <= applied[-1].data <= float(last)
        assert int(sent) > 10_000
        # the flooder's record of its send times (the flood benchmark's gaps): every send
        import numpy as np

        times = np.load(tmp_path / "sent.npy")
        assert len(times) == int(sent) and times[-1] == float(last)
        assert np.all(np.diff(times) >= 0) and times[0] > 0
        # the device ticked and reported through the flood (100 Hz, 1 s diagnostics)
        assert during_pos >= 50 and during_diag >= 1, (during_pos, during_diag)
        received = int(_values(diags[-1])["commands_received"])
        assert 0 < received < int(sent)  # the excess was dropped before Python saw it
        node.send_signal(signal.SIGINT)
        assert node.wait(30) == 0


def _positions_mcap(path: Path) -> list[tuple[float, ...]]:
    """The position messages of a bag through mcap's reader (summary and CRCs checked)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        return [
            tuple(msg.data)
            for _s, ch, _m, msg in reader.iter_decoded_messages()
            if ch.topic.endswith("/position")
        ]


@pytest.mark.slow
def test_sigkill_while_recording_then_reindex_keeps_what_reached_the_disk(tmp_path):
    domain = random.randint(1, 200)
    env = ros_env(domain)
    bag, copy = tmp_path / "killed.mcap", tmp_path / "copy.mcap"
    cmd = [
        *_node("/k", f"record_path:={bag}", "rate_hz:=100.0", "dt:=1e-4"),
        "--params-file",
        str(REPO / "config" / "dry_friction.yaml"),
    ]
    with probe_graph(domain) as (probe, ex):
        live: list = []
        probe.create_subscription(Float64MultiArray, "/k/position", live.append, 1000)
        with _process(cmd, env) as node:
            assert spin_until(ex, lambda: len(live) >= 300, 120), node.stderr.read1()
            node.send_signal(signal.SIGKILL)
            node.wait(30)
            assert spin_until_quiet(ex, live)  # what was on its way has arrived
    assert wait_until(lambda: not _writer_process_runs(bag), 30.0, step=0.1)
    seen = [tuple(m.data) for m in live]
    from mcap.reader import make_reader

    with open(bag, "rb") as fh:  # the writer process finalized the bag after the kill
        assert make_reader(fh).get_summary() is not None
    res = subprocess.run(
        cli_command("reindex", str(bag), "-o", str(copy)), env=env, capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    kept = _positions_mcap(copy)
    # the bag starts with the node (the probe matched a little later) and ends with the last
    # drain handed to the writer process: an exact run of what was published, with a short
    # tail lost
    start = kept.index(seen[0])
    overlap = kept[start:]
    assert overlap and overlap == seen[: len(overlap)]
    lost = len(seen) - len(overlap)
    assert lost <= 40, lost  # the queue (<= 0.25 s) at 100 Hz
    from rosbags.highlevel import AnyReader

    with AnyReader([copy]) as reader:  # an independent reader opens the copy
        assert sum(c.msgcount for c in reader.connections if c.topic == "/k/position") == len(kept)


def _writer_process_runs(bag: Path) -> bool:
    """Whether a recording writer process of ``bag`` runs (its argument is the path)."""
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        if b"fuzzy_hdc_ros.device.recorder_process" in args and str(bag).encode() in args:
            return True
    return False


@pytest.mark.slow
def test_a_full_disk_stops_the_recording_not_the_device(tmp_path):
    from fuzzy_hdc_ros.bag.reader import BagReader

    domain = random.randint(1, 200)
    env = ros_env(domain)
    with small_tmpfs(tmp_path / "disk", "2m") as disk:  # a few 1 s chunks fit
        bag = disk / "full.mcap"
        cmd = _node(
            "/d",
            "model:=dry_friction",
            "rate_hz:=1000.0",
            "dt:=1e-4",
            f"record_path:={bag}",
            "record_compression:=none",
        )
        with probe_graph(domain) as (probe, ex):
            pos, diags = [], []
            probe.create_subscription(Float64MultiArray, "/d/position", pos.append, 1000)
            probe.create_subscription(
                DiagnosticArray, "/diagnostics", diags.append, QoSProfile(depth=50)
            )

            def failed() -> bool:
                return bool(diags) and _values(diags[-1]).get("recording_error", "") != ""

            with _process(cmd, env) as node:
                assert spin_until(ex, failed, 120), node.stderr.read1()
                n = len(pos)
                assert spin_until(ex, lambda: len(pos) >= n + 200, 30)  # still ticking
                # the counts settle: nothing more reaches the file once writing has failed
                k = len(diags)
                assert spin_until(ex, lambda: len(diags) >= k + 2, 30)
                last = _values(diags[-1])
                node.send_signal(signal.SIGINT)
                assert node.wait(30) == 0
        assert "No space left" in last["recording_error"] and int(last["dropped"]) > 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with BagReader(bag) as r:
                held = sum(1 for _ in r.messages(raw=True))
        assert held == int(last["recorded"]) > 0
