"""Fuzzy parameters through a process: ``fuzzy-hdc simulate --param NAME=A,B,C,D`` with the
extension method, and ``hdc_node`` taking fuzzy parameters as ROS double arrays."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from node_helpers import nested


@pytest.mark.slow
def test_cli_fuzzy_param_and_extension(tmp_path):
    """--param NAME=A,B,C,D and --solution extension write a CSV of nested cuts; a bad fuzzy
    parameter is one line and exit 2."""
    out = tmp_path / "ext.csv"
    args = [sys.executable, "-m", "fuzzy_hdc_ros.cli.main", "simulate", "--model", "hdc",
            "--solution", "extension", "--samples", "4", "-K", "3", "--t-end", "0.05",
            "--param", "coulomb_friction=90,120,120,150", "--input", "const:0.3", "-q",
            "-o", str(out)]  # fmt: skip
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    from fuzzy_hdc_ros.offline.output import read_csv

    names, table = read_csv(out)
    v = table[:, [names.index(f"velocity_{b}_{k}") for k in range(3) for b in ("lower", "upper")]]
    assert np.all(np.diff(v[:, 0::2], axis=1) >= 0) and np.all(np.diff(v[:, 1::2], axis=1) <= 0)
    assert (v[-1, 1] - v[-1, 0]) > 0
    bad = subprocess.run([*args[:-2], "--param", "mass=30,20,10"], capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "mass" in bad.stderr


def test_the_node_takes_fuzzy_parameters_as_double_arrays_and_rejects_bad_ones():
    """A ROS double-array parameter is a fuzzy parameter (integers too); an unordered one or
    one whose support leaves the range is rejected with the reason, the node keeps running."""
    import json

    from node_helpers import Graph, bounds
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Float64MultiArray, String

    g = Graph({"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-3, "alpha_levels": 4,
               "mu": [0.3, 0.4, 0.5], "a": [1, 1, 1]})  # fmt: skip
    try:
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        cfg = g.listen("model_config", String, latched)
        vel = g.listen("velocity", Float64MultiArray)
        assert g.spin_until(lambda: cfg and len(vel) > 5)
        desc = json.loads(cfg[-1].data)
        assert desc["fuzzy_parameters"] == {"mu": [0.3, 0.4, 0.4, 0.5]}
        assert desc["model_parameters"]["a"] == 1.0
        assert nested(bounds(vel[-1])[None])
        for bad, words in (([0.5, 0.4, 0.3], "ordered"), ([-0.1, 0.4, 0.5], "alpha = 0")):
            req = SetParameters.Request(parameters=[Parameter("mu", value=bad).to_parameter_msg()])
            res = g.call(SetParameters, "/t/fuzzy_hdc/set_parameters", req).results[0]
            assert not res.successful and "mu" in res.reason and words in res.reason
        n = len(vel)
        assert g.spin_until(lambda: len(vel) > n + 5)  # still ticking
    finally:
        g.close()
