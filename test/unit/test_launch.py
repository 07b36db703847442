"""launch/hdc.launch.py and launch/multi_hdc.launch.py, loaded with a stand-in of the launch
API (test/support/launch_stub.py): the actions they create for given arguments, and one of them run
as launch_ros would run it."""

from __future__ import annotations

from pathlib import Path

import pytest
from launch_stub import load_launch_file, run_description

from fuzzy_hdc_ros.resources import share_dir, share_file

REPO = Path(__file__).resolve().parents[2]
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
