"""Node benchmark: ``hdc_node`` at 1 kHz in its own process, seen from this process.

Rows: start-up time to the first ``position`` message (JIT cache warmed by a first start),
late ticks as seen by a subscriber (a tick is late when its ``position`` message arrives
more than one period behind the schedule fitted to the median), the node's own late/dropped
counts (diagnostics), CPU per tick (utime+stime of the node process / ticks), and
command-to-publish latency (``valve_voltage`` sent here -> the ``applied_valve_voltage``
carrying that value received here; median and p99), each with recording off and on.
Model: ``hdc`` at K = 11 when registered, else ``dry_friction`` at K = 11 (said in the
rows). About a minute on two cores.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

RATE = 1000.0


def _model() -> str:
    from fuzzy_hdc_ros.models import registry

    return "hdc" if "hdc" in registry.names() else "dry_friction"


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _run_once(model: str, record: str | None, seconds: float, env: dict) -> dict[str, Any]:
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64, Float64MultiArray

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
        "alpha_levels:=11",
        "-p",
        "command_timeout:=0.0",
        "-r",
        "__ns:=/bench",
    ]
    if record:
        cmd += ["-p", f"record_path:={record}"]
    domain = int(env["ROS_DOMAIN_ID"])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node(f"bench_{random.randrange(1 << 16)}", context=ctx)
    arrivals: list[int] = []
    applied: list[tuple[int, bytes]] = []
    pos_sub = node.create_subscription(
        Float64MultiArray,
        "/bench/position",
        lambda d: arrivals.append(time.monotonic_ns()),
        1000,
        raw=True,
    )
    pub = node.create_publisher(Float64, "/bench/valve_voltage", 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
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
        cpu0, w0 = _cpu_s(proc.pid), time.monotonic()
        t_end = w0 + seconds
        while time.monotonic() < t_end:  # phase 1: ticks as seen by a position subscriber
            ex.spin_once(timeout_sec=0.01)
        cpu1, w1 = _cpu_s(proc.pid), time.monotonic()
        node.destroy_subscription(pos_sub)
        node.create_subscription(
            Float64,
            "/bench/applied_valve_voltage",
            lambda d: applied.append((time.monotonic_ns(), d)),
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
                msg = Float64(data=round(1e-4 * i, 6))
                from rclpy.serialization import serialize_message

                data = serialize_message(msg)
                sent[data[4:12]] = time.monotonic_ns()
                pub.publish(data)
                next_cmd += 0.02
            ex.spin_once(timeout_sec=0.002)
        n = len(arrivals)
        a = np.array(arrivals, dtype=float) * 1e-9
        period = 1.0 / RATE
        offs = a - np.arange(n) * period
        late = int(np.sum(offs - np.median(offs) > period)) if n else 0
        seen: dict[bytes, int] = {}
        for t, d in applied:
            seen.setdefault(d[4:12], t)
        lat = np.array([(seen[k] - t) * 1e-9 for k, t in sent.items() if k in seen])
        out.update(
            messages=n,
            rate=n / (w1 - w0),
            late=late,
            late_pct=100.0 * late / max(n, 1),
            cpu_per_tick_us=(cpu1 - cpu0) / max(n, 1) * 1e6,
            cpu_pct=100.0 * (cpu1 - cpu0) / (w1 - w0),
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
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    return out


def run(seconds: float = 10.0) -> list[dict]:
    """Rows ``{"benchmark", "value", "unit"}``."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(random.randint(1, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    model = _model()
    tag = f"{model}, K=11, {RATE:g} Hz"
    _run_once(model, None, 0.5, env)  # warm the JIT cache
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_bench_node_") as tmp:
        res = {
            "off": _run_once(model, None, seconds, env),
            "on": _run_once(model, str(Path(tmp) / "bench.mcap"), seconds, env),
        }
    off, on = res["off"], res["on"]
    rows.append(
        {
            "benchmark": f"start to first position message ({tag}, warm cache)",
            "value": round(off["startup_s"], 2),
            "unit": "s",
        }
    )
    for key, r in res.items():
        t = f"{tag}, recording {key}"
        rows += [
            {"benchmark": f"received rate ({t})", "value": round(r["rate"], 1), "unit": "Hz"},
            {
                "benchmark": f"late ticks seen by a subscriber ({t})",
                "value": round(r["late_pct"], 2),
                "unit": "%",
            },
            {
                "benchmark": f"CPU per tick ({t})",
                "value": round(r["cpu_per_tick_us"], 1),
                "unit": "us",
            },
            {"benchmark": f"CPU ({t})", "value": round(r["cpu_pct"], 1), "unit": "% of a core"},
            {
                "benchmark": f"command-to-publish latency median ({t})",
                "value": round(r["lat_median_ms"], 2),
                "unit": "ms",
            },
            {
                "benchmark": f"command-to-publish latency p99 ({t})",
                "value": round(r["lat_p99_ms"], 2),
                "unit": "ms",
            },
            {"benchmark": f"exit code after SIGINT ({t})", "value": r["exit_code"], "unit": ""},
        ]
    rows.append(
        {
            "benchmark": f"CPU overhead of recording every topic ({tag})",
            "value": round(100 * (on["cpu_per_tick_us"] / off["cpu_per_tick_us"] - 1), 1),
            "unit": "%",
        }
    )
    return rows


def main() -> int:
    for row in run():
        print(f"| {row['benchmark']} | {row['value']} | {row['unit']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
