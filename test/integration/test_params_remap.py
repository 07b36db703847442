"""Params files keyed ``/**`` apply under any namespace and node name: the reader's matching
rules (as rcl's) and ``hdc_node`` in a subprocess under ``-r __ns:=`` and ``-r __node:=``."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _get_parameters(domain: int, service: str, names: list[str]) -> list:
    from bag_helpers import probe_graph, spin_until
    from rcl_interfaces.srv import GetParameters

    with probe_graph(domain) as (probe, executor):
        client = probe.create_client(GetParameters, service)
        assert spin_until(executor, client.service_is_ready, 60), f"no {service}"
        fut = client.call_async(GetParameters.Request(names=names))
        assert spin_until(executor, fut.done), f"{service} did not answer"
        return list(fut.result().values)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("remap", "service"),
    [("__ns:=/cyl", "/cyl/fuzzy_hdc/get_parameters"), ("__node:=cyl1", "/cyl1/get_parameters")],
)
def test_node_applies_the_params_file_under_a_remap(remap, service, tmp_path):
    pytest.importorskip("rclpy")
    from bag_helpers import ros_env

    # the shipped dry-friction file, plus an hdc.yaml copy with two values changed
    hdc = (REPO / "config" / "hdc.yaml").read_text()
    hdc = hdc.replace("    mass: 20.0", "    mass: 33.0").replace(
        "    alpha_levels: 11", "    alpha_levels: 5"
    )
    assert "mass: 33.0" in hdc and "alpha_levels: 5" in hdc
    changed = tmp_path / "hdc.yaml"
    changed.write_text(hdc)
    cases = [
        (REPO / "config" / "dry_friction.yaml", {"command_timeout": 0.0, "max_valve_voltage": 10.0,
                                                 "model": "dry_friction"}),
        (changed, {"mass": 33.0, "alpha_levels": 5, "model": "hdc"}),
    ]  # fmt: skip
    for path, expected in cases:
        domain = random.randint(1, 200)
        cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args",
               "--params-file", str(path), "-r", remap]  # fmt: skip
        proc = subprocess.Popen(
            cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        try:
            values = _get_parameters(domain, service, list(expected))
        finally:
            proc.send_signal(signal.SIGINT)
            _out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        got = {}
        for name, v in zip(expected, values, strict=True):
            got[name] = {1: v.bool_value, 2: v.integer_value, 3: v.double_value}.get(
                v.type, v.string_value
            )
        assert got == expected, (path.name, remap)
        assert "has no entry" not in err, err


def test_node_warns_about_a_params_file_it_ignores(tmp_path):
    pytest.importorskip("rclpy")
    from bag_helpers import ros_env

    named = tmp_path / "named.yaml"
    named.write_text("fuzzy_hdc:\n  ros__parameters:\n    alpha_levels: 5\n")
    domain = random.randint(1, 200)
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args", "-p",
           "model:=dry_friction", "--params-file", str(named), "-r", "__ns:=/cyl"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        (levels,) = _get_parameters(domain, "/cyl/fuzzy_hdc/get_parameters", ["alpha_levels"])
    finally:
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert levels.integer_value == 11  # the file did not apply
    assert f"params file {named} has no entry for /cyl/fuzzy_hdc" in err, err
