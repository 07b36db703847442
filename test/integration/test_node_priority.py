"""``thread_priority``: the tick thread runs at SCHED_FIFO with the priority asked for (as the
OS reports it for that thread), the diagnostics say what it got, 0 leaves it alone, a
refused priority gives one warning on /rosout and the node ticks on, hdc_multi's threads
(per node and shared) get it too, and a thread the tick thread starts gets normal
scheduling back (SCHED_RESET_ON_FORK)."""

from __future__ import annotations

import errno
import os
import random
import threading

import node_helpers
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_helpers import needs_fifo
from node_helpers import sched_policy as _policy
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 3}
ROSOUT = QoSProfile(
    depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def _tick_thread_ids() -> set[int]:
    return {t.native_id for t in threading.enumerate() if t.name == "hdc_ticks"}


def _diag_values(diags: list) -> dict[str, str]:
    return {kv.key: kv.value for kv in diags[-1].status[0].values}


@needs_fifo
def test_the_tick_thread_runs_at_sched_fifo_with_the_priority_asked_for():
    g = node_helpers.Graph({**LIGHT, "thread_priority": 7})
    try:
        diags = g.listen("/diagnostics", DiagnosticArray)
        sched = g.node.runtime.tick_scheduling
        assert sched.native_id in _tick_thread_ids()
        assert _policy(sched.native_id) == (os.SCHED_FIFO, 7)
        assert g.spin_until(lambda: any("tick_thread_priority" in _diag_values([d]) for d in diags))
        vals = _diag_values(diags)
        assert (vals["tick_thread_policy"], vals["tick_thread_priority"]) == ("SCHED_FIFO", "7")
        ticks = g.node.device.total_ticks
        assert g.spin_until(lambda: g.node.device.total_ticks > ticks + 10)
    finally:
        g.close()


def test_priority_0_leaves_the_tick_thread_at_normal_scheduling():
    g = node_helpers.Graph({**LIGHT, "thread_priority": 0})
    try:
        diags = g.listen("/diagnostics", DiagnosticArray)
        sched = g.node.runtime.tick_scheduling
        assert _policy(sched.native_id) == (os.SCHED_OTHER, 0)
        assert g.spin_until(lambda: any("tick_thread_priority" in _diag_values([d]) for d in diags))
        vals = _diag_values(diags)
        assert (vals["tick_thread_policy"], vals["tick_thread_priority"]) == ("SCHED_OTHER", "0")
    finally:
        g.close()


def test_a_refused_priority_warns_once_and_the_node_ticks_on(monkeypatch):
    def refuse(pid: int, policy: int, param: object) -> None:
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    g = node_helpers.Graph({**LIGHT, "thread_priority": 50})
    try:
        logs = g.listen("/rosout", Log, ROSOUT)
        diags = g.listen("/diagnostics", DiagnosticArray)
        ticks = g.node.device.total_ticks
        assert g.spin_until(lambda: g.node.device.total_ticks > ticks + 20)
        assert g.spin_until(lambda: any("tick_thread_priority" in _diag_values([d]) for d in diags))
        warnings = [m for m in logs if "FIFO" in m.msg]
        assert len(warnings) == 1
        w = warnings[0]
        assert w.level == Log.WARN and w.name == "t.fuzzy_hdc"
        assert "Operation not permitted" in w.msg and "priority 50" in w.msg
        assert "CAP_SYS_NICE" in w.msg and "limits.conf" in w.msg
        sched = g.node.runtime.tick_scheduling
        assert _policy(sched.native_id) == (os.SCHED_OTHER, 0)
        vals = _diag_values(diags)
        assert (vals["tick_thread_policy"], vals["tick_thread_priority"]) == ("SCHED_OTHER", "0")
    finally:
        g.close()


@needs_fifo
@pytest.mark.parametrize("ticks", ["per-node", "shared"])
def test_hdc_multi_tick_threads_get_the_priority(ticks):
    from rclpy.parameter import Parameter

    from fuzzy_hdc_ros.node.multi import Instances
    from fuzzy_hdc_ros.testing.graph import fresh_context

    ctx = fresh_context()
    over = [Parameter(k, value=v) for k, v in {**LIGHT, "thread_priority": 9}.items()]
    inst = Instances(ctx, 2, "/p", ticks, overrides=over)
    try:
        got = [n.runtime.tick_scheduling for n in inst.nodes]
        ids = {s.native_id for s in got}
        assert len(ids) == (2 if ticks == "per-node" else 1)
        assert ids <= _tick_thread_ids()
        for tid in ids:
            assert _policy(tid) == (os.SCHED_FIFO, 9)
        assert all((s.policy, s.priority) == ("SCHED_FIFO", 9) for s in got)
    finally:
        inst.close()
        ctx.try_shutdown()


def _dds_threads(pid: int) -> dict[str, tuple[int, int]]:
    """Fast DDS's threads of process ``pid`` by name: (policy, real-time priority)."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as fh:
                name = fh.read().strip()
            if name.startswith("dds."):
                out[name] = _policy(int(tid))
        except OSError:  # the thread ended meanwhile
            continue
    return out


@pytest.mark.slow
@needs_fifo
def test_the_realtime_reception_profile_gives_the_nodes_dds_threads_fifo(tmp_path):
    """config/fastdds/realtime_reception.xml, given to a node process through Fast DDS's own
    FASTRTPS_DEFAULT_PROFILES_FILE: its reception threads (dds.shm.<port>, dds.udp.<port>) run
    at SCHED_FIFO 45 and its timed-events thread (dds.ev.<n>) at 44, as the OS reports them,
    and the node ticks and exits 0; the process without it keeps normal scheduling."""
    import signal
    import subprocess
    import sys

    from bag_helpers import REPO, probe_graph, ros_env, spin_until
    from std_msgs.msg import Float64MultiArray

    profile = REPO / "config" / "fastdds" / "realtime_reception.xml"
    for with_profile in (True, False):
        domain = random.randint(1, 200)
        env = ros_env(domain)
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        if with_profile:
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
        cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args",
               *(a for k, v in LIGHT.items() for a in ("-p", f"{k}:={v}"))]  # fmt: skip
        node = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            with probe_graph(domain) as (probe, ex):
                got: list = []
                probe.create_subscription(Float64MultiArray, "position", got.append, 10)
                assert spin_until(ex, lambda got=got: len(got) >= 3, 90), node.stderr.read1()
                threads = _dds_threads(node.pid)
            node.send_signal(signal.SIGINT)
            assert node.wait(30) == 0
        finally:
            if node.poll() is None:
                node.kill()
            node.communicate(timeout=30)
        reception = {n: p for n, p in threads.items() if n.startswith(("dds.shm.", "dds.udp."))}
        reception.pop("dds.shm.wdog", None)  # the watchdog is no reception thread
        events = {n: p for n, p in threads.items() if n.startswith("dds.ev.")}
        assert reception and events, threads
        fifo = (os.SCHED_FIFO, 45), (os.SCHED_FIFO, 44)
        other = (os.SCHED_OTHER, 0), (os.SCHED_OTHER, 0)
        want_reception, want_events = fifo if with_profile else other
        assert set(reception.values()) == {want_reception}, threads
        assert set(events.values()) == {want_events}, threads
