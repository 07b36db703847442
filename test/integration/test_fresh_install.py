"""``pip install .`` (not editable) into a fresh venv, then the installed entry points as a
user runs them: no AMENT_PREFIX_PATH, no NUMBA_CACHE_DIR. The install pulls in what the
package imports (install_requires), the numba kernels come precompiled with the wheel (no
compile on the first start: numba's cache log shows no save), ``hdc_node`` publishes and
records, ``fuzzy-hdc --help`` and ``simulate`` work, and the test kit runs the example package."""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from repo_files import tracked_files

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.slow, pytest.mark.timeout(2400)]


def _user_env(domain: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "AMENT_"))}
    env.pop("PYTHONPATH", None)
    env.pop("VIRTUAL_ENV", None)
    env.update(
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        NUMBA_DEBUG_CACHE="1",  # numba logs "[cache] data saved to ..." when it compiles
        FUZZY_HDC_NUMBA_INTERNALS="1",
    )
    return env


def _compiled(log: str) -> list[str]:
    return [ln for ln in log.splitlines() if "[cache] data saved" in ln]


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("fresh")
    src = root / "src"
    for f in tracked_files():
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, src / f)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "AMENT_"))}
    env.pop("PYTHONPATH", None)
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True, timeout=300)
    pip = subprocess.run(
        [str(root / "venv/bin/python"), "-m", "pip", "install", "-q", str(src)],
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert pip.returncode == 0, (pip.stdout + pip.stderr)[-3000:]
    return root / "venv"


def test_installed_cli(venv, tmp_path):
    env = _user_env(random.randint(1, 200))
    bin_ = venv / "bin"
    help_ = subprocess.run([str(bin_ / "fuzzy-hdc"), "--help"], env=env, capture_output=True,
                           text=True, timeout=120)  # fmt: skip
    assert help_.returncode == 0 and "commands:" in help_.stdout, help_.stderr
    out = tmp_path / "run.csv"
    sim = subprocess.run(
        [str(bin_ / "fuzzy-hdc"), "simulate", "-K", "3", "--t-end", "0.05",
         "-o", str(out), "-q"],
        env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert sim.returncode == 0, sim.stderr[-3000:]
    rows = out.read_text().splitlines()
    assert rows[0].startswith("t,position_lower_0") and len(rows) > 3
    assert _compiled(sim.stderr) == [], "the installed kernels were compiled again"
    site = next(venv.glob("lib/python3*/site-packages"))
    assert (site / "fuzzy_hdc_ros" / "node").is_dir()  # the product, without the repo's tools
    assert not (site / "tools").exists() and not (site / "fuzzy_hdc_ros" / "bench").exists()


def test_installed_node_publishes_and_records(venv, tmp_path):
    pytest.importorskip("rclpy")
    from bag_helpers import probe_graph, spin_until
    from std_msgs.msg import Float64MultiArray

    from fuzzy_hdc_ros.bag.reader import BagReader

    domain = random.randint(1, 200)
    bag = tmp_path / "node.mcap"
    cmd = [str(venv / "bin" / "hdc_node"), "--ros-args", "-p", "model:=dry_friction",
           "-p", f"record_path:={bag}", "-r", "__ns:=/fresh"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_user_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)  # fmt: skip
    got: list = []
    try:
        with probe_graph(domain) as (probe, executor):
            probe.create_subscription(Float64MultiArray, "/fresh/position", got.append, 10)
            assert spin_until(executor, lambda: len(got) >= 3, 300), "no state from hdc_node"
    finally:
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err[-3000:]
    assert "no definition" not in err and _compiled(err) == [], err[-3000:]
    with BagReader(bag) as r:
        assert r.topics["/fresh/position"].message_count >= 1


def test_installed_test_kit_runs_the_example_package(venv, tmp_path):
    """The pytest plugin of the installed package (entry point pytest11) runs the example
    package's test with the installed params file (share/fuzzy_hdc_ros/config)."""
    user = tmp_path / "hdc_p_controller"
    shutil.copytree(REPO / "examples" / "hdc_p_controller", user,
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    res = subprocess.run(
        [str(venv / "bin" / "pytest"), "-q", "-p", "no:cacheprovider"],
        env=_user_env(random.randint(1, 200)), capture_output=True, text=True, timeout=900,
        cwd=user,
    )  # fmt: skip
    assert res.returncode == 0 and "1 passed" in res.stdout, (res.stdout + res.stderr)[-3000:]
