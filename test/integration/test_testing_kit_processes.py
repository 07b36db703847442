"""The test kit as a user meets it: the example package run with plain ``pytest`` in a
subprocess (the installed package, nothing of test/ on the path), its failure message, two
runs of one test giving the same positions bit for bit while they load the machine
together, and the teardown after a passing and a failing test (no node, thread, DDS
participant or process left)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "hdc_p_controller"
PYTEST = str(Path(sys.executable).with_name("pytest"))
#: Fast DDS threads of a participant (the shared-memory watchdog, dds.shm.wdog, is global)
PARTICIPANT_THREAD = re.compile(r"^dds\.(udp|shm|tcp|ev|asyn)\.\d")


def _user_env() -> dict[str, str]:
    """This environment without the suite's additions (PYTHONPATH: test/support; the
    AMENT_PREFIX_PATH of the Makefile and test/conftest.py)."""
    drop = ("PYTHONPATH", "PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER", "AMENT_PREFIX_PATH")
    return {k: v for k, v in os.environ.items() if k not in drop}


def _run_pytest(cwd: Path, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [PYTEST, "-q", "-p", "no:cacheprovider", *args],
        cwd=cwd, env=env or _user_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True,
    )  # fmt: skip


def _finish(proc: subprocess.Popen, limit: float = 600.0) -> tuple[int, str]:
    try:
        out, _ = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out


@pytest.mark.slow
def test_the_example_package_passes_with_plain_pytest_and_fails_saying_where(tmp_path: Path):
    user = tmp_path / "hdc_p_controller"
    shutil.copytree(EXAMPLE, user, ignore=shutil.ignore_patterns("__pycache__"))
    code, out = _finish(_run_pytest(user))
    assert code == 0 and re.search(r"^1 passed", out, re.M), out
    # the same test with a band of +-0.5 mm: the failure says where the band went
    test = user / "test" / "test_controller.py"
    test.write_text(test.read_text().replace("0.002", "0.0005"))
    code, out = _finish(_run_pytest(user))
    assert code == 1 and re.search(r"^1 failed", out, re.M), out
    assert re.search(
        r"position: the alpha = 0 cut does not settle within 0\.13 \+- 0\.0005 m "
        r"\(\[0\.1295, 0\.1305\]\): at the end of the history, t = 2 s, it is \[0\.12\d+, "
        r"0\.13\d+\], [\d.e-]+ m below and [\d.e-]+ m above",
        out,
    ), out


DETERMINISM_TEST = '''
import os

import numpy as np
import pytest
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray


class Follower(Node):
    """U from the core of every position: a P law with a setpoint that steps at 0.2 s."""

    def __init__(self, namespace):
        super().__init__("follower", namespace=namespace)
        self.pub = self.create_publisher(Float64, "valve_voltage", 10)
        self.create_subscription(Float64MultiArray, "position", self.on_position, 10)

    def on_position(self, msg):
        t = self.get_clock().now().nanoseconds
        r = 0.12 if t < self.start + 200_000_000 else 0.09
        y = 0.5 * (msg.data[-2] + msg.data[-1])
        self.pub.publish(Float64(data=max(-1.0, min(1.0, 25.0 * (r - y)))))


@pytest.mark.parametrize("config", ["hdc", "hdc_uncertain"])
def test_run(hdc_device, config):
    dev = hdc_device(params_file=f"config/{config}.yaml", rate_hz=1000.0)
    node = dev.add_node(Follower(dev.namespace))
    node.start = node.get_clock().now().nanoseconds  # the graph's time once added
    dev.advance(0.5)
    h = dev.history("position")
    assert len(h) == 500
    np.save(os.path.join(os.environ["KIT_OUT"], config + ".npy"), h.core())
'''


@pytest.mark.slow
def test_two_runs_of_one_test_give_the_same_core_positions_bit_for_bit(tmp_path: Path):
    """Two pytest processes at once (each loads the machine for the other) on the gH and
    the attainable-set configurations: the same core positions to the last bit."""
    (tmp_path / "test_run.py").write_text(DETERMINISM_TEST)
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    procs, outs = [], []
    for i in range(2):
        out = tmp_path / f"run{i}"
        out.mkdir()
        outs.append(out)
        procs.append(_run_pytest(tmp_path, env={**_user_env(), "KIT_OUT": str(out)}))
    for p in procs:
        code, text = _finish(p)
        assert code == 0 and re.search(r"^2 passed", text, re.M), text
    for config in ("hdc", "hdc_uncertain"):
        a, b = (np.load(o / f"{config}.npy") for o in outs)
        assert a.shape == (500,) and a.tobytes() == b.tobytes(), config
        assert a.max() > 0.11 and a[-1] < 0.1  # up to 0.12 m, then down to 0.09 m


TEARDOWN_TEST = """
import json
import os
import sys

import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

SEEN = sys.modules["kit_teardown_probe"]


def _use(hdc_device, tmp_path):
    dev = hdc_device(model="hdc", alpha_levels=3, rate_hz=200.0)
    SEEN.devices.append(dev)
    dev.record(tmp_path / "run.mcap")
    node = dev.add_node(Node("user_node", namespace=dev.namespace))
    node.create_publisher(Float64, "valve_voltage", 10)
    SEEN.nodes.extend([node, dev.node, dev.world.node])
    SEEN.bags.append(str(tmp_path / "run.mcap"))
    SEEN.graphs.append((dev.world.domain, dev.namespace))
    dev.command(0.3)
    dev.advance(0.05)
    return dev


def test_passes(hdc_device, tmp_path):
    assert _use(hdc_device, tmp_path).device.total_ticks == 10


def test_fails(hdc_device, tmp_path):
    dev = _use(hdc_device, tmp_path)
    assert dev.state("position").core() < 0.0, "fails on purpose"
"""


def _os_threads() -> Counter:
    names = Counter()
    for tid in os.listdir("/proc/self/task"):
        try:
            names[Path(f"/proc/self/task/{tid}/comm").read_text().strip()] += 1
        except OSError:
            continue
    return names


def _children() -> set[int]:
    me, out = os.getpid(), set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == me:
                out.add(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue
    return out


@pytest.mark.slow
def test_teardown_after_a_passing_and_a_failing_test_leaves_nothing_behind(tmp_path: Path):
    """The two tests run in this process (pytest.main): afterwards rclpy's default context
    is shut down, every node destroyed, no participant's DDS thread, no thread of the
    kit, no writer process is left, the bags are finalized and the graph is empty."""
    import gc
    import types

    import rclpy
    from mcap.reader import make_reader
    from rclpy.exceptions import InvalidHandle

    from fuzzy_hdc_ros.testing.graph import ProbeGraph

    probe = types.ModuleType("kit_teardown_probe")
    probe.devices, probe.nodes, probe.bags, probe.graphs = [], [], [], []
    sys.modules[probe.__name__] = probe
    inner = tmp_path / "inner"
    inner.mkdir()
    (inner / "test_inner.py").write_text(TEARDOWN_TEST)
    (inner / "pytest.ini").write_text("[pytest]\n")
    gc.collect()
    threads0, py0, children0 = _os_threads(), set(threading.enumerate()), _children()
    try:
        # (pytest-rerunfailures, where installed, leaves a server thread of its own)
        args = ["-q", "-p", "no:cacheprovider", "-p", "no:rerunfailures"]
        code = pytest.main([str(inner), *args, "-c", str(inner / "pytest.ini")])
    finally:
        del sys.modules[probe.__name__]
    assert code == pytest.ExitCode.TESTS_FAILED and len(probe.graphs) == 2
    assert not rclpy.ok()
    for node in probe.nodes:
        with pytest.raises(InvalidHandle), node.handle:
            pass
    left = _os_threads() - threads0
    assert not [n for n in left if PARTICIPANT_THREAD.match(n) or n.startswith("hdc_")], left
    assert set(threading.enumerate()) <= py0
    assert _children() <= children0
    for bag in probe.bags:
        with open(bag, "rb") as fh:
            summary = make_reader(fh).get_summary()
        assert summary is not None and summary.statistics.message_count > 10
    for domain, namespace in probe.graphs:
        with ProbeGraph("teardown", domain_id=domain) as g:
            g.spin_for(1.0)  # discovery of whatever is still there
            names = g.probe.get_node_names_and_namespaces()
        assert not [n for n in names if n[1].startswith(namespace)], names
    json.dumps(probe.graphs)  # plain data only: nothing of the runs is kept alive
