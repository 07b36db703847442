"""``fuzzy-hdc command``: input checks, a profile that starts when the subscriber has it, and
``--ros-args`` (remaps, a params file with ``use_sim_time``)."""

import math
import random
import subprocess

import numpy as np
import pytest
from bag_helpers import cli_command, probe_graph, ros_env, spin_until

from fuzzy_hdc_ros.testing.graph import spin_for


@pytest.mark.slow
def test_profile_values_follow_the_schedule_from_the_first_acknowledged_message():
    """Every message carries the profile at a slot time k / rate, slots strictly increase,
    the first is the value at t = 0, and about rate * duration messages arrive."""
    from std_msgs.msg import Float64

    domain = random.randint(1, 200)
    rate, amp, freq = 20.0, 0.4, 1.0
    with probe_graph(domain) as (node, executor):
        got = []
        node.create_subscription(Float64, "/cmd_probe", lambda m: got.append(m.data), 100)
        proc = subprocess.Popen(
            cli_command(
                "command", f"sine:{amp},{freq}", "-t", "/cmd_probe", "-r", str(rate),
                "-d", "1", "-w", "1", "--final", "0", "-q",
            ),
            env=ros_env(domain),
            stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        try:
            assert spin_until(executor, lambda: proc.poll() is not None, limit=60)
            # the --final value (0.0; the sine's other zeros are not exactly 0) ends the run
            assert spin_until(executor, lambda: len(got) > 1 and got[-1] == 0.0, limit=10)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, proc.stderr.read()
    values, final = got[:-1], got[-1]
    assert final == 0.0 and values[0] == 0.0
    slots = []
    for v in values:
        ks = [
            k
            for k in range(0, 60)
            if math.isclose(v, amp * math.sin(2 * math.pi * freq * k / rate), abs_tol=1e-12)
        ]
        assert ks, v
        slots.append(min(k for k in ks if not slots or k > slots[-1]))
    assert np.all(np.diff(slots) > 0)
    assert 15 <= len(values) <= 22


@pytest.mark.slow
def test_ros_args_remap_namespace_and_sim_time_from_a_params_file(tmp_path):
    """``--ros-args -r __ns:=/cyl --params-file`` (``/**: use_sim_time: true``): the command
    goes to /cyl/valve_voltage, waits for /clock, sends nothing more while ROS time stands
    still (whatever the wall time does), then the profile at slots k / rate of ROS time, none
    before ROS time has reached its slot (ROS time runs at a quarter of the wall time, so
    wall-time pacing would be four times early)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    params = tmp_path / "sim.yaml"
    params.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n")
    domain = random.randint(1, 200)
    rate, amp, freq = 10.0, 0.5, 0.5
    sim = [700 * 10**9]
    with probe_graph(domain) as (node, executor):
        got, seen_at = [], []
        node.create_subscription(
            Float64,
            "/cyl/valve_voltage",
            lambda m: (got.append(m.data), seen_at.append(sim[0])),
            100,
        )
        clock_pub = node.create_publisher(
            Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        step = [0]  # ROS time advanced per 20 ms timer tick (ns)

        def tick() -> None:
            sim[0] += step[0]
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(sim[0], 10**9)
            clock_pub.publish(c)

        node.create_timer(0.02, tick)
        proc = subprocess.Popen(
            cli_command(
                "command", f"sine:{amp},{freq}", "-r", str(rate), "--times", "8", "-w", "1",
                "-q", "--ros-args", "-r", "__ns:=/cyl", "--params-file", str(params),
            ),
            env=ros_env(domain),
            stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        try:
            assert spin_until(executor, lambda: len(got) >= 1, limit=60)
            spin_for(executor, 1.5)  # 1.5 s of wall time, frozen ROS time
            assert len(got) == 1 and proc.poll() is None
            step[0] = 5_000_000  # ROS time at a quarter of the wall time: 0.1 s per 0.4 s
            assert spin_until(executor, lambda: proc.poll() is not None, limit=60)
            spin_until(executor, lambda: len(got) >= 8, limit=10)  # --times 8
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, proc.stderr.read()
    assert len(got) == 8 and got[0] == 0.0
    slots = [0]
    for v in got[1:]:  # the first slot after the previous one whose profile value this is
        ks = [k for k in range(slots[-1] + 1, 80) if math.isclose(
            v, amp * math.sin(2 * math.pi * freq * k / rate), abs_tol=1e-12)]  # fmt: skip
        assert ks, v
        slots.append(ks[0])
    start = 700 * 10**9  # ROS time when the first message went out (frozen then)
    for k, ros_now in zip(slots, seen_at, strict=True):
        assert start + k * 10**8 <= ros_now, (k, ros_now - start)
