"""A device started from launch/hdc.launch.py's action with the command line launch_ros
builds (the launch API stand-in: test/support/launch_stub.py)."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from launch_stub import load_launch_file, run_description

from fuzzy_hdc_ros.resources import share_dir, share_file

REPO = Path(__file__).resolve().parents[2]
SHARES = {"fuzzy_hdc_ros": str(share_dir())}


def launch(name: str, **args: str):
    return run_description(load_launch_file(share_file(f"launch/{name}")), args, SHARES)


@pytest.mark.slow
def test_launched_device_runs_with_the_arguments(tmp_path):
    """The command line launch_ros builds from the action starts a device that has the
    params file's values, the namespace and the recording."""
    pytest.importorskip("rclpy")
    from bag_helpers import probe_graph, ros_env, spin_until
    from rcl_interfaces.srv import GetParameters

    bag = tmp_path / "cyl.mcap"
    (node,) = launch(
        "hdc.launch.py",
        namespace="cyl",
        params_file=str(REPO / "config" / "dry_friction.yaml"),
        record_path=str(bag),
    )
    domain = random.randint(1, 200)
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", *node.ros_args(tmp_path)]
    proc = subprocess.Popen(
        cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    names = ["model", "record_path", "use_sim_time", "max_valve_voltage"]
    try:
        with probe_graph(domain) as (probe, executor):
            client = probe.create_client(GetParameters, "/cyl/fuzzy_hdc/get_parameters")
            assert spin_until(executor, client.service_is_ready, 60), "no device under /cyl"
            fut = client.call_async(GetParameters.Request(names=names))
            assert spin_until(executor, fut.done)
            values = fut.result().values
    finally:
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    got = [values[0].string_value, values[1].string_value, values[2].bool_value,
           values[3].double_value]  # fmt: skip
    assert got == ["dry_friction", str(bag), False, 10.0]
    assert bag.stat().st_size > 0
