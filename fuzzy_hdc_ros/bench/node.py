"""Node benchmark: ``hdc_node`` at 1 kHz in its own process, seen from this process.

``python -m fuzzy_hdc_ros.bench node`` (or ``python -m fuzzy_hdc_ros.bench.node``).
Rows: start-up time to the first ``position`` message (JIT cache warmed by a first start);
late ticks as seen by a subscriber in this process, two ways: by arrival (a ``position``
message arriving more than one period behind the schedule fitted to the median; includes
the delivery and the subscriber's own delays) and by the ``joint_states`` stamp (the time
the node started the tick, same test; what the node did, seen over the wire); the node's own
late/dropped counts (diagnostics); CPU per tick (utime+stime of the node process and, with
recording, of its bag writer process / ticks);
command-to-publish latency (``valve_voltage`` sent here -> the ``applied_valve_voltage``
carrying that value received here; median and p99); the 1-minute load average. Each with
recording off and on, as the median over PAIRS alternating off/on runs (a node's CPU varies
by several percent between runs on a shared machine). The recording overhead is the ratio
of the two medians, beside the recorder thread's own CPU (found by its OS name), the writer
process's and the per-pair ratios (median, smallest, largest). The subscriber uses raw
subscriptions of only the topics it needs and rclpy's C++ EventsExecutor when available.
Model: ``hdc`` at K = 11 (``dry_friction`` if hdc is not registered; said in the rows).
docs/NODE.md has the runs and how long they take.
"""

from __future__ import annotations

import math
import os
import random
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

RATE = 1000.0
K = 11
#: the node's namespace in the benchmark
NS = "/bench"
#: off/on runs, alternating: the node's CPU varies by several percent between runs on a
#: shared machine, so the overhead is taken from the medians
PAIRS = 5


def _model() -> str:
    from fuzzy_hdc_ros.models import registry

    return "hdc" if "hdc" in registry.names() else "dry_friction"


def _cpu_s(pid: int, tid: int | None = None) -> float:
    """utime + stime of a process (or of one of its threads) in seconds."""
    path = f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat"
    try:
        with open(path) as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _thread_id(pid: int, name: str) -> int | None:
    """The id of the thread of ``pid`` whose OS name is ``name`` (None if there is none)."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as fh:
                if fh.read().strip() == name:
                    return int(tid)
        except OSError:
            continue
    return None


def writer_process(pid: int) -> int | None:
    """The pid of the bag writer process (:mod:`fuzzy_hdc_ros.device.recorder_process`)
    that process ``pid`` started, None if there is none."""
    from fuzzy_hdc_ros.device import recorder_process

    name = recorder_process.__name__.encode()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            if ppid == pid and name in (stat.parent / "cmdline").read_bytes().split(b"\0"):
                return int(stat.parent.name)
        except (OSError, ValueError, IndexError):
            continue
    return None


def stamp_ns(data: bytes) -> int:
    """``header.stamp`` of a serialized message that starts with a Header (JointState):
    int32 sec, uint32 nanosec after the CDR encapsulation header."""
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nsec


def _late(times_ns: list[int], period: float) -> int:
    """Ticks more than one period behind the schedule fitted to the median offset."""
    import numpy as np

    if not times_ns:
        return 0
    a = np.array(times_ns, dtype=float) * 1e-9
    offs = a - np.arange(len(a)) * period
    return int(np.sum(offs - np.median(offs) > period))


def _run_once(model: str, record: str | None, seconds: float, env: dict) -> dict[str, Any]:
    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray

    from fuzzy_hdc_ros.device.recording import RECORDER_THREAD
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.executors import make_executor

    cmd = [
        sys.executable,
        "-m",
        "fuzzy_hdc_ros.node.main",
        "--ros-args",
        "-p",
        f"model:={model}",
        "-p",
        f"rate_hz:={RATE}",
        "-p",
        f"alpha_levels:={K}",
        "-p",
        "command_timeout:=0.0",
        "-r",
        f"__ns:={NS}",
    ]
    if record:
        cmd += ["-p", f"record_path:={record}"]
    domain = int(env["ROS_DOMAIN_ID"])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node(f"bench_{random.randrange(1 << 16)}", context=ctx)
    arrivals: list[int] = []
    stamps: list[int] = []
    applied: list[tuple[int, bytes]] = []
    diags: list[Any] = []
    mono = time.monotonic_ns

    def on_joint(d: bytes) -> None:
        stamps.append(stamp_ns(d))

    pos_sub = node.create_subscription(
        Float64MultiArray,
        f"{NS}/{topics.STATES[0]}",
        lambda d: arrivals.append(mono()),
        1000,
        raw=True,
    )
    joint_sub = node.create_subscription(
        JointState, f"{NS}/{topics.JOINT_STATES}", on_joint, 1000, raw=True
    )
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diags.append, 10)
    pub = node.create_publisher(Float64, f"{NS}/{topics.VALVE_VOLTAGE}", 10)
    ex = make_executor("events", ctx)  # the lightest: the measuring side must not limit it
    ex.add_node(node)
    load0 = os.getloadavg()[0]
    t_start = time.monotonic_ns()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    out: dict[str, Any] = {}
    try:
        end = time.monotonic() + 60
        while not arrivals and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        out["startup_s"] = (arrivals[0] - t_start) * 1e-9 if arrivals else float("nan")
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        t_warm = time.monotonic() + 1.0
        while time.monotonic() < t_warm:
            ex.spin_once(timeout_sec=0.01)
        arrivals.clear()
        stamps.clear()
        diags.clear()
        rec_tid = _thread_id(proc.pid, RECORDER_THREAD) if record else None
        writer = writer_process(proc.pid) if record else None
        wcpu0 = _cpu_s(writer) if writer else (math.nan if record else 0.0)
        cpu0, w0 = _cpu_s(proc.pid), time.monotonic()
        rec0 = _cpu_s(proc.pid, rec_tid) if rec_tid else math.nan
        t_end = w0 + seconds
        while time.monotonic() < t_end:  # phase 1: ticks as seen by a subscriber
            ex.spin_once(timeout_sec=0.01)
        cpu1, w1 = _cpu_s(proc.pid), time.monotonic()
        rec1 = _cpu_s(proc.pid, rec_tid) if rec_tid else math.nan
        wcpu1 = _cpu_s(writer) if writer else (math.nan if record else 0.0)
        n, n_stamps = len(arrivals), len(stamps)
        late, late_stamp = _late(arrivals, 1.0 / RATE), _late(stamps, 1.0 / RATE)
        node_late = _diag_value(diags, "late_ticks_window", sum_all=True)
        node_dropped = _diag_value(diags, "dropped_ticks")
        node.destroy_subscription(pos_sub)
        node.destroy_subscription(joint_sub)
        node.create_subscription(
            Float64,
            f"{NS}/{topics.APPLIED_VALVE_VOLTAGE}",
            lambda d: applied.append((mono(), d)),
            1000,
            raw=True,
        )
        time.sleep(0.5)
        sent: dict[bytes, int] = {}
        i = 0
        t_end = time.monotonic() + seconds / 2
        next_cmd = time.monotonic() + 0.5
        while time.monotonic() < t_end:  # phase 2: command-to-publish latency
            if time.monotonic() >= next_cmd:
                i += 1
                data = serialize_message(Float64(data=round(1e-4 * i, 6)))
                sent[data[4:12]] = mono()
                pub.publish(data)
                next_cmd += 0.02
            ex.spin_once(timeout_sec=0.002)
        seen: dict[bytes, int] = {}
        for t, d in applied:
            seen.setdefault(d[4:12], t)
        lat = np.array([(seen[k] - t) * 1e-9 for k, t in sent.items() if k in seen])
        out.update(
            messages=n,
            rate=n / (w1 - w0),
            late=late,
            late_pct=100.0 * late / max(n, 1),
            late_stamp_pct=100.0 * late_stamp / max(n_stamps, 1),
            node_late_pct=100.0 * node_late / max(n, 1) if node_late is not None else math.nan,
            node_dropped=node_dropped if node_dropped is not None else math.nan,
            cpu_per_tick_us=(cpu1 - cpu0 + wcpu1 - wcpu0) / max(n, 1) * 1e6,
            recorder_per_tick_us=(rec1 - rec0) / max(n, 1) * 1e6,
            writer_per_tick_us=(wcpu1 - wcpu0) / max(n, 1) * 1e6,
            cpu_pct=100.0 * (cpu1 - cpu0 + wcpu1 - wcpu0) / (w1 - w0),
            lat_median_ms=float(np.median(lat)) * 1e3 if lat.size else float("nan"),
            lat_p99_ms=float(np.percentile(lat, 99)) * 1e3 if lat.size else float("nan"),
        )
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            _o, _err = proc.communicate()
        out["exit_code"] = proc.returncode
        out["load"] = max(load0, os.getloadavg()[0])
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    return out


def _diag_value(diags: list[Any], key: str, sum_all: bool = False) -> float | None:
    """A key of the node's /diagnostics: the last value, or the sum over the messages."""
    vals = []
    for m in diags:
        for st in m.status:
            for kv in st.values:
                if kv.key == key:
                    vals.append(float(kv.value))
    if not vals:
        return None
    return sum(vals) if sum_all else vals[-1]


def publish_paths(env: dict, calls: int = 100_000, repeats: int = 5) -> dict[str, float]:
    """Seconds per call of publishing a serialized std_msgs/Float64 through
    ``Publisher.publish`` and through ``Publisher.handle.publish_raw`` (the node's path), in
    this process with one matched subscriber, medians of ``repeats`` alternating runs."""
    import timeit

    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.interface import wire
    from fuzzy_hdc_ros.node.output import fast_publish

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"bench_pub_{random.randrange(1 << 16)}", context=ctx)
    try:
        pub = node.create_publisher(Float64, "bench_publish_path", 10)
        node.create_subscription(Float64, "bench_publish_path", lambda d: None, 10, raw=True)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        end = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        data, raw = wire.float64(0.5), fast_publish(pub)
        times: dict[str, list[float]] = {"publish": [], "handle": []}
        for _ in range(repeats):
            times["publish"].append(timeit.timeit(lambda: pub.publish(data), number=calls))
            times["handle"].append(timeit.timeit(lambda: raw(data), number=calls))
        ex.shutdown()
    finally:
        node.destroy_node()
        ctx.try_shutdown()
    return {k: float(np.median(v)) / calls for k, v in times.items()}


def _median(runs: list[dict[str, Any]], key: str) -> float:
    import numpy as np

    return float(np.median([r[key] for r in runs]))


def run(seconds: float = 10.0, pairs: int = PAIRS) -> list[dict]:
    """Rows ``{"benchmark", "value", "unit"}``: medians over ``pairs`` off/on pairs."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(random.randint(1, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    model = _model()
    tag = f"{model}, K={K}, {RATE:g} Hz"
    paths = publish_paths(env)
    _run_once(model, None, 0.5, env)  # warm the JIT cache
    res: dict[str, list[dict[str, Any]]] = {"off": [], "on": []}
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_bench_node_") as tmp:
        for i in range(pairs):  # alternating, so that slow phases of the machine hit both
            res["off"].append(_run_once(model, None, seconds, env))
            res["on"].append(_run_once(model, str(Path(tmp) / f"bench{i}.mcap"), seconds, env))
    n = f"median of {pairs}"
    rows: list[dict] = [
        {
            "benchmark": f"start to first position message ({tag}, warm cache, {n})",
            "value": round(_median(res["off"], "startup_s"), 2),
            "unit": "s",
        }
    ]
    per_run = [
        ("received rate", "rate", 1, "Hz"),
        ("late ticks seen by a subscriber, by arrival", "late_pct", 2, "%"),
        ("late ticks seen by a subscriber, by joint_states stamp", "late_stamp_pct", 2, "%"),
        ("late ticks counted by the node", "node_late_pct", 2, "%"),
        ("dropped ticks", "node_dropped", 0, ""),
        ("CPU per tick (node and bag writer processes)", "cpu_per_tick_us", 1, "us"),
        ("CPU (node and bag writer processes)", "cpu_pct", 1, "% of a core"),
        ("command-to-publish latency median", "lat_median_ms", 2, "ms"),
        ("command-to-publish latency p99", "lat_p99_ms", 2, "ms"),
        ("exit code after SIGINT (largest)", "exit_code", 0, ""),
        ("machine load, 1 min", "load", 2, ""),
    ]
    for key, runs in res.items():
        t = f"{tag}, recording {key}, {n}"
        for label, field, digits, unit in per_run:
            if field == "exit_code":
                value: float = max(r[field] for r in runs)
            else:
                value = round(_median(runs, field), digits)
            rows.append({"benchmark": f"{label} ({t})", "value": value, "unit": unit})
    on = res["on"]
    for label, field in (
        ("the recorder thread", "recorder_per_tick_us"),
        ("the bag writer process", "writer_per_tick_us"),
    ):
        rows.append(
            {
                "benchmark": f"CPU per tick of {label} ({tag}, {n})",
                "value": round(_median(on, field), 1),
                "unit": "us",
            }
        )
    recording_us = rows[-2]["value"] + rows[-1]["value"]
    off_cpu, on_cpu = _median(res["off"], "cpu_per_tick_us"), _median(on, "cpu_per_tick_us")
    ratios = sorted(
        100 * (b["cpu_per_tick_us"] / a["cpu_per_tick_us"] - 1)
        for a, b in zip(res["off"], on, strict=True)
    )
    for label, value in (
        (f"ratio of the medians of {pairs} runs each", 100 * (on_cpu / off_cpu - 1)),
        ("recorder thread and writer / median CPU per tick off", 100 * recording_us / off_cpu),
        (f"median of {pairs} pair ratios", ratios[len(ratios) // 2]),
        ("smallest pair", ratios[0]),
        ("largest pair", ratios[-1]),
    ):
        rows.append(
            {
                "benchmark": f"CPU overhead of recording every topic ({tag}, {label})",
                "value": round(value, 1),
                "unit": "%",
            }
        )
    for label, key in (
        ("Publisher.publish", "publish"),
        ("Publisher.handle.publish_raw", "handle"),
    ):
        rows.append(
            {
                "benchmark": f"publish a serialized Float64 via {label} (one subscriber)",
                "value": round(paths[key] * 1e6, 2),
                "unit": "us",
                "ratio": round(paths[key] / paths["publish"], 2),
            }
        )
    return rows


def main() -> int:
    for row in run():
        print(f"| {row['benchmark']} | {row['value']} | {row['unit']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
