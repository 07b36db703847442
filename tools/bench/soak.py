"""Soak run (``make soak``): ``hdc_node`` for a long time at 1 kHz with recording.

``python -m tools.bench.soak [--minutes 10]``. The node (model ``hdc``, K = 11,
1 kHz, default executor, every topic recorded to a bag in a temporary directory) is driven by
a 50 Hz sine on ``valve_voltage`` from this process, which also samples the node's RSS every
RSS_EVERY_S and collects its ``/diagnostics``. At the end the node gets SIGINT and the bag is
read back. Checks (PASS/FAIL, exit code 1 on a failure):

- flat RSS (the node's and its bag writer process's together): after the first minute (the
  JIT, DDS and the recorder settle) the RSS grows by at most RSS_GROWTH_MIB (also the slope
  of a least-squares line, per minute, is printed);
- late ticks (the node's own count over its diagnostics windows) <= LATE_PCT of the ticks;
- the recording: no message dropped, the bag holds what the last diagnostics counted as
  recorded, exit code 0.

It runs once per ``--priorities`` value (the node's ``thread_priority``; default 50, then 0:
normal scheduling), back to back; the exit code is the first run's checks. Rows also give the
node's CPU per tick and the priority its tick thread got.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

from tools.bench.flood import PRIORITIES, _diag, _rss_kib
from tools.bench.node import _cpu_s, bench_env, stop, writer_process

RATE = 1000.0
K = 11
NS = "/soak"
RSS_EVERY_S = 5.0
#: the first minute is the warm-up of the RSS check
SETTLE_S = 60.0
RSS_GROWTH_MIB = 5.0
LATE_PCT = 1.0
COMMAND_HZ = 50.0


def run(
    minutes: float = 10.0, priority: int = PRIORITIES[0], record: bool = True
) -> tuple[list[dict], bool]:
    """Rows and whether every check passed (tick thread at SCHED_FIFO ``priority``;
    ``record``: with the recording, else its checks are skipped)."""
    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.executors import make_executor

    env = bench_env()
    seconds = minutes * 60.0
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_soak_") as tmp:
        bag = Path(tmp) / "soak.mcap"
        cmd = [
            sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args",
            "-p", "model:=hdc", "-p", f"rate_hz:={RATE}", "-p", f"alpha_levels:={K}",
            "-p", f"thread_priority:={priority}", "-r", f"__ns:={NS}",
        ] + (["-p", f"record_path:={bag}"] if record else [])  # fmt: skip
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
        node = rclpy.create_node(f"soak_{random.randrange(1 << 16)}", context=ctx)
        diags: list[Any] = []
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diags.append, 50)
        pub = node.create_publisher(Float64, f"{NS}/{topics.VALVE_VOLTAGE}", 10)
        ex = make_executor("events", ctx)
        ex.add_node(node)
        load: list[float] = [os.getloadavg()[0]]
        rss: list[tuple[float, int]] = []
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            end = time.monotonic() + 120
            while not diags and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.05)
            if not diags:
                raise RuntimeError("the node did not start: " + proc.stderr.read1().decode())
            diags.clear()
            writer = writer_process(proc.pid) if record else None
            cpu0, wcpu0 = _cpu_s(proc.pid), _cpu_s(writer) if writer else math.nan
            t0 = time.monotonic()
            next_cmd, next_rss, next_load = t0, t0, t0 + 60
            while (now := time.monotonic()) < t0 + seconds:
                if now >= next_cmd:
                    u = 0.5 * math.sin(2 * math.pi * 0.2 * (now - t0))
                    pub.publish(Float64(data=u))
                    next_cmd += 1.0 / COMMAND_HZ
                if now >= next_rss:
                    v = _rss_kib(proc.pid)
                    w = _rss_kib(writer) if writer else 0
                    if v is not None and w is not None:
                        rss.append((now - t0, v + w))
                    next_rss += RSS_EVERY_S
                if now >= next_load:
                    load.append(os.getloadavg()[0])
                    next_load += 60
                ex.spin_once(timeout_sec=0.005)
            cpu1, wcpu1 = _cpu_s(proc.pid), _cpu_s(writer) if writer else math.nan
        finally:
            stop([proc], timeout=60)
            ex.shutdown()
            node.destroy_node()
            ctx.try_shutdown()
        vals = [_diag(m) for m in diags]
        first, last = (vals[0], vals[-1]) if vals else ({}, {})
        ticks = int(last.get("ticks", 0)) - int(first.get("ticks", 0))  # between the two
        late = sum(int(v.get("late_ticks_window", 0)) for v in vals[1:])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            in_bag, bag_mib = 0, 0.0
            if record:
                with BagReader(bag) as r:
                    in_bag = r.message_count
                bag_mib = bag.stat().st_size / 2**20
    t = np.array([a for a, _ in rss])
    m = np.array([b for _, b in rss]) / 1024.0
    after = t >= SETTLE_S
    if not after.any():  # a run shorter than the warm-up: all of it
        after = np.ones(t.shape, dtype=bool)
    settled = m[after]
    growth = float(settled[-1] - settled[0]) if settled.size else math.nan
    slope = float(np.polyfit(t[after] / 60, settled, 1)[0]) if settled.size > 2 else 0.0
    late_pct = 100.0 * late / max(ticks, 1)
    per_minute = _late_per_minute(vals)
    recorded = int(last.get("recorded", -1))
    dropped = int(last.get("dropped", -1))
    checks = {
        "RSS flat": growth <= RSS_GROWTH_MIB,
        "late ticks": late_pct <= LATE_PCT,
        "exit code 0": proc.returncode == 0,
    }
    if record:
        checks["recording complete"] = dropped == 0 and in_bag >= recorded > 0
    how = "with recording" if record else "without recording"
    tag = f"hdc K={K} at {RATE:g} Hz {how}, {minutes:g} min, thread_priority {priority}"
    got = [v["tick_thread_priority"] for v in vals if "tick_thread_priority" in v]
    rows = [
        ("RSS after the first minute", float(settled[0]) if settled.size else math.nan, "MiB"),
        ("RSS growth after the first minute", growth, "MiB"),
        ("RSS slope after the first minute", slope, "MiB/min"),
        ("RSS largest", float(m.max()) if m.size else math.nan, "MiB"),
        ("ticks (diagnostics)", ticks, ""),
        ("late ticks counted by the node", late_pct, "%"),
        ("late ticks per minute of the run", per_minute, "%"),
        ("node CPU per tick", (cpu1 - cpu0) / max(ticks, 1) * 1e6, "us"),
        ("bag writer process CPU per tick", (wcpu1 - wcpu0) / max(ticks, 1) * 1e6, "us"),
        ("tick thread SCHED_FIFO priority got (diagnostics)", got[-1] if got else "none", ""),
        ("dropped ticks", float(last.get("dropped_ticks", math.nan)), ""),
        ("messages recorded (last diagnostics)", recorded, ""),
        ("messages in the bag", in_bag, ""),
        ("messages dropped by the recorder", dropped, ""),
        ("bag size", bag_mib, "MiB"),
        ("exit code after SIGINT", proc.returncode, ""),
        ("machine load, 1 min (smallest to largest)", f"{min(load):.2f} to {max(load):.2f}", ""),
    ]
    out = [
        {"benchmark": f"{label} ({tag})", "value": _round(v), "unit": unit}
        for label, v, unit in rows
    ]
    out += [
        {"benchmark": f"check: {name} ({tag})", "value": "PASS" if ok else "FAIL", "unit": ""}
        for name, ok in checks.items()
    ]
    return out, all(checks.values())


def _late_per_minute(vals: list[dict]) -> str:
    """The late ticks of each minute of diagnostics windows, in % of that minute's ticks."""
    out, ticks, late = [], 0, 0
    for i, v in enumerate(vals[1:], 1):
        ticks += int(v.get("ticks", 0)) - int(vals[i - 1].get("ticks", 0))
        late += int(v.get("late_ticks_window", 0))
        if i % 60 == 0 or i == len(vals) - 1:
            out.append(f"{100.0 * late / max(ticks, 1):.2f}")
            ticks = late = 0
    return " ".join(out)


def _round(v: Any) -> Any:
    return round(v, 3) if isinstance(v, float) else v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="soak run of hdc_node (see the module docstring)")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument(
        "--priorities",
        default=",".join(str(p) for p in PRIORITIES),
        help="thread_priority of each run, back to back; the checks are the first run's",
    )
    ap.add_argument("--no-record", action="store_true", help="without the recording (to compare)")
    args = ap.parse_args(argv)
    passed = []
    for priority in (int(p) for p in args.priorities.split(",")):
        rows, ok = run(args.minutes, priority, record=not args.no_record)
        for r in rows:
            print(f"| {r['benchmark']} | {r['value']} | {r['unit']} |", flush=True)
        passed.append(ok)
    print("soak: PASS" if passed[0] else "soak: FAIL")
    return 0 if passed[0] else 1


if __name__ == "__main__":
    sys.exit(main())
