"""``hdc_multi --processes``: the cylinders over several processes, each device ticking and
publishing in its own namespace; the children end with the parent (SIGINT, and SIGKILL of
the parent), and a child that ends on its own stops the parent with one line naming its
cylinders."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import psutil
from std_msgs.msg import Float64MultiArray

from fuzzy_hdc_ros.testing.graph import ProbeGraph, process_env, wait_until

LIGHT = ["-p", "model:=hdc", "-p", "rate_hz:=100.0", "-p", "alpha_levels:=3",
         "-p", "command_timeout:=0.0"]  # fmt: skip
NAMES = ("/cyl1", "/cyl2", "/cyl3")


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    return [c.pid for c in psutil.Process(pid).children()]


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _start(g: ProbeGraph) -> tuple[subprocess.Popen, dict[str, list]]:
    """``hdc_multi --count 3 --processes 2`` on ``g``'s domain, once every device's
    ``position`` arrives."""
    boxes = {ns: g.listen(f"{ns}/position", Float64MultiArray) for ns in NAMES}
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.multi", "--count", "3", "--processes", "2",
           "--ros-args", *LIGHT]  # fmt: skip
    proc = subprocess.Popen(cmd, env=process_env(g.domain), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    ok = g.spin_until(lambda: all(len(b) >= 5 for b in boxes.values()) or proc.poll() is not None,
                      limit=120)  # fmt: skip
    assert ok and proc.poll() is None, proc.stderr.read() if proc.poll() is not None else boxes
    return proc, boxes


def test_three_cylinders_over_two_processes_tick_and_stop_together():
    with ProbeGraph("probe_shards") as g:
        proc, boxes = _start(g)
        try:
            kids = _children(proc.pid)
            assert len(kids) == 1, kids  # the second process, a child of the first
            names = {f"{ns.rstrip('/')}/{n}" for n, ns in g.probe.get_node_names_and_namespaces()}
            assert {f"{ns}/fuzzy_hdc" for ns in NAMES} <= names
            counts = {ns: len(b) for ns, b in boxes.items()}
            g.spin_for(0.5)
            assert all(len(boxes[ns]) > counts[ns] for ns in NAMES)  # all still ticking
            proc.send_signal(signal.SIGINT)
            _out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        assert proc.returncode == 0 and "Traceback" not in err, err
        assert wait_until(lambda: not any(_alive(k) for k in kids), limit=10)


def test_a_killed_parent_takes_its_children_with_it():
    with ProbeGraph("probe_shards_kill") as g:
        proc, _boxes = _start(g)
        kids = _children(proc.pid)
        assert kids
        proc.kill()
        proc.communicate(timeout=30)
        assert wait_until(lambda: not any(_alive(k) for k in kids), limit=10), kids


def test_a_child_that_ends_stops_the_parent_saying_which_cylinders():
    with ProbeGraph("probe_shards_child") as g:
        proc, _boxes = _start(g)
        try:
            (kid,) = _children(proc.pid)
            os.kill(kid, signal.SIGKILL)
            _out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        lines = [ln for ln in err.splitlines() if "hdc_multi:" in ln]
        assert lines == ["hdc_multi: error: the process of /cyl3 exited with code -9"], err
        assert proc.returncode == 1 and "Traceback" not in err
        assert not _alive(kid)
