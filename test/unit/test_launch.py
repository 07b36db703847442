"""launch/hdc.launch.py and launch/multi_hdc.launch.py, loaded with a stand-in of the launch
API (test/launch_stub.py): the actions they create for given arguments, and one of them run
as launch_ros would run it."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from launch_stub import load_launch_file, run_description

from fuzzy_hdc_ros.resources import share_dir, share_file

REPO = Path(__file__).resolve().parents[1]
SHARES = {"fuzzy_hdc_ros": str(share_dir())}


def launch(name: str, **args: str):
    return run_description(load_launch_file(share_file(f"launch/{name}")), args, SHARES)


def test_defaults_start_one_device_with_the_installed_params_file():
    (node,) = launch("hdc.launch.py")
    assert (node.package, node.executable, node.namespace) == ("fuzzy_hdc_ros", "hdc_node", "/")
    assert node.params_files == [str(share_file("config/hdc.yaml"))]
    assert node.overrides == {"record_path": "", "use_sim_time": False}
    assert node.remappings == [] and node.name is None


def test_arguments_reach_the_device_and_the_controller(tmp_path):
    bag = str(tmp_path / "cyl.mcap")
    params = str(REPO / "config" / "dry_friction.yaml")
    device, controller = launch(
        "hdc.launch.py",
        namespace="cyl",
        params_file=params,
        record_path=bag,
        use_sim_time="true",
        controller="true",
    )
    assert (device.executable, device.namespace) == ("hdc_node", "/cyl")
    assert device.params_files == [params]
    assert device.overrides == {"record_path": bag, "use_sim_time": True}
    assert (controller.package, controller.executable) == (
        "fuzzy_hdc_ros",
        "hdc_position_controller",
    )
    assert controller.namespace == "/cyl" and controller.params_files == [params]
    assert controller.overrides == {"use_sim_time": True} and controller.remappings == []
    assert [n.executable for n in launch("hdc.launch.py", controller="false")] == ["hdc_node"]


@pytest.mark.parametrize("bad", [{"use_sim_time": "yes"}, {"controller": "on"}, {"nmspace": "x"}])
def test_bad_arguments_are_refused(bad):
    with pytest.raises((ValueError, KeyError)):
        launch("hdc.launch.py", **bad)


def test_multi_cylinder_example(tmp_path):
    nodes = launch("multi_hdc.launch.py", count="3", record_dir=str(tmp_path))
    assert [n.namespace for n in nodes] == ["/cyl1", "/cyl2", "/cyl3"]
    assert {n.executable for n in nodes} == {"hdc_node"}
    assert [n.overrides["record_path"] for n in nodes] == [
        str(tmp_path / f"cyl{k}.mcap") for k in (1, 2, 3)
    ]
    assert all(n.params_files == [str(share_file("config/hdc.yaml"))] for n in nodes)
    (one,) = launch("multi_hdc.launch.py", count="1", prefix="arm", use_sim_time="true")
    assert one.namespace == "/arm1" and one.overrides == {"use_sim_time": True}
    for bad in ("0", "33", "two"):
        with pytest.raises(ValueError, match="count"):
            launch("multi_hdc.launch.py", count=bad)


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
