"""The measuring harnesses' own arithmetic (bench): the multi-cylinder run's verdict and
its params file, the soak's late ticks per minute, the flood's timing split."""

import pytest


def test_the_multi_benchmark_judges_a_setting_by_the_stamps_a_real_serializer_wrote():
    """The benchmark reads ``header.stamp`` from raw ``joint_states`` bytes (rclpy's own
    serializer writes them here), and a setting is sustained only when every cylinder kept
    the tick rate and at most 1 % of its ticks started late, by stamp and by the devices'
    own count."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from tools.bench.multi import sustained
    from tools.bench.node import _late, stamp_ns

    msg = JointState(name=["piston"], position=[0.1], velocity=[0.0], effort=[1.0])
    msg.header.stamp = Time(sec=1_700_000_123, nanosec=456_789)
    assert stamp_ns(serialize_message(msg)) == 1_700_000_123_000_456_789
    # 1000 ticks at 1 kHz; tick 500 started 1.5 ms late and 501 right after it (a catch-up
    # batch): one late tick
    t = [1_000_000 * i for i in range(1000)]
    t[500] += 1_500_000
    t[501] += 500_001
    assert _late(t, 1e-3) == 1
    ok = {
        "slowest_rate": 1000.0,
        "worst_stamp_late_pct": 0.1,
        "node_late_pct": 0.2,
        "worst_node_late_pct": 0.4,
    }
    assert sustained(ok)
    assert not sustained({**ok, "worst_stamp_late_pct": 1.5})
    assert not sustained({**ok, "node_late_pct": 1.5})  # late ticks that published nothing
    assert not sustained({**ok, "worst_node_late_pct": 2.5})  # one device late, not all
    assert not sustained({**ok, "worst_node_late_pct": float("nan")})  # a device unheard
    assert not sustained({**ok, "slowest_rate": 700.0})  # ticks dropped, whatever the stamps
    assert not sustained({})


def test_the_multi_benchmark_counts_late_ticks_per_device_by_its_namespace():
    """Each device's ``late_ticks_window`` values are summed under its namespace, read from
    the status name that the node gives its diagnostics (``/<ns>/fuzzy_hdc: fuzzy hdc``)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from tools.bench.multi import PREFIX, _node_late_by_device

    def report(ns: str, late: int) -> DiagnosticArray:
        kv = [KeyValue(key="ticks", value="9"), KeyValue(key="late_ticks_window", value=str(late))]
        st = DiagnosticStatus(name=f"{ns}/fuzzy_hdc: fuzzy hdc", values=kv)
        return DiagnosticArray(status=[st])

    a, b = f"{PREFIX}0_1", f"{PREFIX}0_2"
    diags = [report(a, 2), report(b, 0), report(a, 3), report("/other/cyl", 7)]
    assert _node_late_by_device(diags) == {a: 5.0, b: 0.0}


def test_the_multi_benchmark_deepens_the_joint_states_history_of_each_device_by_name():
    """The params file the benchmark gives each process names every device's node and the
    qos_overrides parameter rclpy declares for its joint_states publisher."""
    import yaml

    from fuzzy_hdc_ros.node import qos
    from tools.bench.multi import HISTORY_S, RATE, _history_params

    doc = yaml.safe_load(_history_params(["/b0_1", "/b0_2"], 10))
    assert sorted(doc) == ["/b0_1/fuzzy_hdc", "/b0_2/fuzzy_hdc"]
    for ns in ("/b0_1", "/b0_2"):
        over = doc[f"{ns}/fuzzy_hdc"]["ros__parameters"]["qos_overrides"]
        (topic,) = over
        name = f"qos_overrides.{topic}.publisher.depth"
        assert name in qos.override_names(f"{ns}/joint_states", "publisher")
        assert over[topic]["publisher"]["depth"] == HISTORY_S * RATE / 10


def test_the_soak_reports_late_ticks_per_minute_of_diagnostics_windows():
    from tools.bench.soak import _late_per_minute

    late = [0] + [10] * 60 + [0] * 60 + [20] * 9  # one diagnostics message per second
    vals = [{"ticks": 1000 * i, "late_ticks_window": n} for i, n in enumerate(late)]
    # 600 of 60 000, 0 of 60 000, then the last 9 s: 180 of 9 000
    assert _late_per_minute(vals) == "1.00 0.00 2.00"


def test_the_flood_benchmark_separates_the_flooders_stalls_from_the_nodes_part():
    """A flood at 10 kHz that stalls for 5 ms once: the ticks during the stall applied the
    newest command there was (nothing is behind), the tick after it a command 0.5 ms
    behind the newest; the gaps are the flooder's own."""
    import numpy as np

    from tools.bench.flood import flood_timing

    origin = 1000.0
    sent = np.concatenate([np.arange(0, 10) * 1e-4, 0.0059 + np.arange(0, 10) * 1e-4])
    # (published at, applied): in the stall at 2 ms and 4 ms the last command before it;
    # at 6.55 ms one sent at 6.0 ms while 6.5 ms was the newest sent
    ticks = [(0.00095, sent[9]), (0.002, sent[9]), (0.004, sent[9]), (0.00655, sent[11])]
    published = np.array([((origin + t) * 1e9, v) for t, v in ticks])
    got = flood_timing(sent, published, origin)
    assert got["flood_gap_max_ms"] == pytest.approx(5.0)
    assert got["flood_gap_p99_ms"] == pytest.approx(5.0, rel=0.1)  # 1 of 7 gaps
    assert got["behind_p50_ms"] == pytest.approx(0.0, abs=1e-9)
    # behind = 0, 0, 0, 0.5 ms; numpy's p99 interpolates 97 % of the way to the largest
    assert got["behind_p99_ms"] == pytest.approx(0.97 * 0.5)


def test_the_cylinder_workload_drives_the_node_workloads_input():
    """``tools.bench.hdc.DRIVE`` (an input profile the kernel evaluates) is the node
    workload's U(t), ``tools.bench.node.drive`` (Python), at every sampled time."""
    import numpy as np

    from fuzzy_hdc_ros.solver.signals import pack, parse, value
    from tools.bench.hdc import DRIVE
    from tools.bench.node import drive

    kinds, par = pack([parse(DRIVE)])
    for t in np.linspace(0.0, 7.3, 97):
        assert abs(value(kinds[0], par, 0, float(t)) - drive(float(t))) < 1e-12, t
