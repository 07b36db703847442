"""``hdc_node`` as a separate process, driven as a user would, ending with SIGINT (exit 0);
and ``fuzzy-hdc command`` publishing a profile to it."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from bag_helpers import cli_command, probe_graph, ros_env, spin_until

rclpy = pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[2]


#: commands the tool sends in test_node_process_driven_by_the_command_tool
COMMANDS = 6


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_node_process_driven_by_the_command_tool(sig, tmp_path):
    from std_msgs.msg import Float64, Float64MultiArray
    from std_srvs.srv import SetBool

    from fuzzy_hdc_ros.bag.reader import BagReader

    domain = random.randint(1, 200)
    env = ros_env(domain)
    bag = tmp_path / "proc.mcap"
    node_cmd = [
        sys.executable,
        "-m",
        "fuzzy_hdc_ros.node.main",
        "--ros-args",
        "--params-file",
        str(REPO / "config" / "dry_friction.yaml"),
        "-p",
        "rate_hz:=100",
        "-p",
        "dt:=1e-4",
        "-p",
        f"record_path:={bag}",
        "-r",
        "__ns:=/proc",
    ]
    proc = subprocess.Popen(
        node_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    with probe_graph(domain) as (probe, executor):
        pos, applied = [], []
        probe.create_subscription(Float64MultiArray, "/proc/position", pos.append, 50)
        probe.create_subscription(Float64, "/proc/applied_valve_voltage", applied.append, 500)
        try:
            assert spin_until(executor, lambda: len(pos) >= 3), proc.stderr
            # 2 Hz: the commands are keep last 1 (the newest wins), and DDS here may hold a
            # process's traffic for ~0.3 s when a new participant (the tool) appears; the
            # commands held together would reach the device as one
            cmd = subprocess.run(
                cli_command(
                    "command",
                    "const:0.25",
                    "--topic",
                    "/proc/valve_voltage",
                    "--rate",
                    "2",
                    "--times",
                    f"{COMMANDS}",
                    "-w",
                    "1",
                    "-q",
                ),
                env=env,
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert cmd.returncode == 0, cmd.stderr
            assert spin_until(executor, lambda: any(m.data == 0.25 for m in applied))
            client = probe.create_client(SetBool, "/proc/fuzzy_hdc/pause")
            assert spin_until(executor, client.service_is_ready)
            fut = client.call_async(SetBool.Request(data=True))
            assert spin_until(executor, fut.done) and fut.result().success
        finally:
            proc.send_signal(sig)
            _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    with BagReader(bag) as r:
        assert r.has_summary  # finalized on the signal
        assert r.topics["/proc/valve_voltage"].message_count == COMMANDS
        assert r.metadata["custom_data"]["fuzzy_hdc.model"] == "dry_friction"


@pytest.mark.slow
def test_invalid_start_configuration_exits_2():
    env = ros_env(random.randint(1, 200))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzy_hdc_ros.node.main",
            "--ros-args",
            "-p",
            "rate_hz:=300.0",
            "-p",
            "dt:=1e-4",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "integer" in proc.stderr


@pytest.mark.slow
def test_hdc_params_file_loads():
    from node_helpers import hdc_or_skip

    hdc_or_skip()
    path = REPO / "config" / "hdc.yaml"
    if not path.exists():
        pytest.skip("config/hdc.yaml is not there yet (written by the model engineer)")
    env = ros_env(random.randint(1, 200))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzy_hdc_ros.node.main",
            "--ros-args",
            "--params-file",
            str(path),
            "-p",
            "model:=hdc",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err


def test_initial_position_outside_the_stroke_exits_2_with_the_reason():
    from node_helpers import hdc_or_skip

    hdc_or_skip()
    env = ros_env(random.randint(1, 200))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzy_hdc_ros.node.main",
            "--ros-args",
            "-p",
            "model:=hdc",
            "-p",
            "initial_position:=0.5",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "hdc_node: error" in ln]
    assert len(lines) == 1, proc.stderr
    assert "initial position 0.5 m is outside the stroke [0, 0.2] m" in lines[0]
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_node_process_services_parameters_and_diagnostics(executor):
    """Both executors of ``hdc_node`` serve ~/pause, parameter sets and the 1 Hz
    diagnostics timer (steady clock), and stop on SIGINT with exit code 0."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_msgs.msg import Float64
    from std_srvs.srv import SetBool

    domain = random.randint(1, 200)
    node_cmd = [
        sys.executable,
        "-m",
        "fuzzy_hdc_ros.node.main",
        "--ros-args",
        "-p",
        "model:=dry_friction",
        "-p",
        "rate_hz:=100",
        "-p",
        "dt:=1e-4",
        "-p",
        f"executor:={executor}",
        "-r",
        "__ns:=/ex",
    ]
    proc = subprocess.Popen(
        node_cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    with probe_graph(domain) as (probe, ex):
        diags, applied = [], []
        probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        probe.create_subscription(Float64, "/ex/applied_valve_voltage", applied.append, 100)
        try:
            assert spin_until(ex, lambda: len(diags) >= 2)
            pub = probe.create_publisher(Float64, "/ex/valve_voltage", 10)
            assert spin_until(ex, lambda: pub.get_subscription_count() >= 1)
            pub.publish(Float64(data=0.3))
            assert spin_until(ex, lambda: any(m.data == 0.3 for m in applied))
            client = probe.create_client(SetParameters, "/ex/fuzzy_hdc/set_parameters")
            assert spin_until(ex, client.service_is_ready)
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=2.0)
            fut = client.call_async(
                SetParameters.Request(parameters=[Parameter(name="delta", value=pv)])
            )
            assert spin_until(ex, fut.done) and not fut.result().results[0].successful
            pause = probe.create_client(SetBool, "/ex/fuzzy_hdc/pause")
            assert spin_until(ex, pause.service_is_ready)
            fut = pause.call_async(SetBool.Request(data=True))
            assert spin_until(ex, fut.done) and fut.result().success
        finally:
            proc.send_signal(signal.SIGINT)
            _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
