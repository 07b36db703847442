"""Several 1 kHz cylinders on one machine: ``hdc_multi --count N`` seen from this process.

``make bench WORKLOAD=multi`` puts the settings of :data:`PAGE_SETTINGS` on the page;
``python -m tools.bench.multi [--counts 1,2,3,4] [--publish-every 1,10] [--processes 1,auto]
[--seconds 10]`` prints the rows of any matrix of settings (an investigation tool). For each
setting, N cylinders (model ``hdc``, K = 11, 1 kHz, dt = 1e-5 s: 100 substeps per tick)
run in one ``hdc_multi --count N --processes P`` (``auto``: one process per core; one
tick thread per cylinder). This process subscribes (raw, rclpy's EventsExecutor) to every
cylinder's ``joint_states`` (published every ``publish_every`` ticks; the devices'
publishers get a history of HISTORY_S seconds through a params file, so that this process
loses no message when it lags behind), drives each cylinder with the node benchmark's
U(t) at 50 Hz while it measures, and counts late ticks two ways, as the node
benchmark does, per cylinder: by arrival (a message more than one publishing period behind
the schedule fitted to the median offset: message i is due at t0 + i periods, so once
ticks go missing, dropped by the device's catch-up limit, the later half of the run counts
as late and the figure sits near 50 %; the received rate tells that case apart), which
includes the delivery and this process's own scheduling; and by the message's stamp (the
time the device started the tick, same test): what the device did, seen over the wire.
Each publish_every starts with a baseline: one plain ``hdc_node``, measured the same way.
Rows per setting: late ticks by arrival and by stamp (all cylinders, and the worst one),
late ticks the nodes counted (diagnostics), received rate per cylinder (messages per
second times publish_every: the tick rate they cover), CPU per tick (utime+stime of the
``hdc_multi`` process and its children over the ticks received) and the CPU in cores, and
the 1-minute load. A setting "sustains" N cylinders when every cylinder's messages
arrive at the tick rate (at least RATE_SHARE of it) and its late ticks by stamp are <= 1 %,
and so are the late ticks the devices counted (which see every tick, also the ones that
publish nothing).
This process runs with normal scheduling beside real-time tick threads, so from about 1.4
busy cores on it is the one that falls behind, and late ticks by arrival then say more
about it than about the devices.
Each setting runs once per ``--priorities`` value (the nodes' ``thread_priority``, default
50 then 0: normal scheduling), back to back, with the ratio on / off in the ``ratio``
column.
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
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.node.shards import process_count
from tools.bench.flood import PRIORITIES
from tools.bench.node import _cpu_s, _late, bench_env, drive, spin_driven, stamp_ns, stop
from tools.bench.page import cpu_ticks, steal_pct
from tools.bench.registry import Row, Target, Workload

RATE = 1000.0
K = 11
PREFIX = "/bench_cyl"
#: a setting sustains its cylinders when every cylinder has at most this many late ticks (%)
LATE_LIMIT = 1.0
#: ... and its messages arrive at no less than this share of the tick rate (no dropped ticks)
RATE_SHARE = 0.99
#: seconds of ``joint_states`` the devices' publishers and this process's subscriptions keep
HISTORY_S = 2


def _tree_cpu_s(proc: subprocess.Popen) -> float:
    """utime + stime of ``proc`` and its child processes (``hdc_multi --processes``)."""
    import psutil

    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.Error:
        kids = []
    return _cpu_s(proc.pid) + sum(_cpu_s(k.pid) for k in kids)


def run_setting(
    count: int,
    publish_every: int,
    processes: str,
    seconds: float,
    env: dict,
    baseline: bool = False,
    priority: int = PRIORITIES[0],
) -> dict[str, Any]:
    """One setting: start the processes, measure ``seconds`` after a warm-up, stop them.
    ``baseline``: one plain ``hdc_node`` (namespaced, same parameters) instead of
    ``hdc_multi``, measured the same way. ``priority``: the nodes' ``thread_priority``."""
    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.executors import make_executor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"bench_multi_{random.randrange(1 << 16)}", context=ctx)
    arrivals: dict[str, list[int]] = {}
    stamps: dict[str, list[int]] = {}
    diags: list[Any] = []
    mono = time.monotonic_ns
    tmp = tempfile.TemporaryDirectory(prefix="bench_multi_")
    names = [f"{PREFIX}{j}" for j in range(1, count + 1)]  # as hdc_multi numbers them
    params = Path(tmp.name) / "depth.yaml"
    params.write_text(_history_params(names, publish_every))
    start = (
        ["fuzzy_hdc_ros.node.main", "--ros-args", "-r", f"__ns:={names[0]}"]
        if baseline
        else ["fuzzy_hdc_ros.node.multi", "--count", str(count), "--processes", str(processes),
              "--prefix", PREFIX, "--ros-args"]
    )  # fmt: skip
    cmd = [
        sys.executable, "-m", *start,
        "-p", "model:=hdc", "-p", f"rate_hz:={RATE}", "-p", f"alpha_levels:={K}",
        "-p", "command_timeout:=0.0", "-p", f"publish_every:={publish_every}",
        "-p", f"thread_priority:={priority}", "--params-file", str(params),
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for ns in names:
        box: list[int] = []
        got: list[int] = []
        arrivals[ns], stamps[ns] = box, got

        def on_joint(d: bytes, box: list[int] = box, got: list[int] = got) -> None:
            box.append(mono())
            got.append(stamp_ns(d))

        node.create_subscription(
            JointState, f"{ns}/{topics.JOINT_STATES}", on_joint, int(HISTORY_S * RATE), raw=True
        )
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diags.append, 100)
    # each cylinder driven as the node workload drives its node (during the measured window)
    commands = [node.create_publisher(Float64, f"{ns}/{topics.VALVE_VOLTAGE}", 10) for ns in names]
    ex = make_executor("events", ctx)
    ex.add_node(node)
    load0 = os.getloadavg()[0]
    out: dict[str, Any] = {"count": count, "publish_every": publish_every, "processes": processes}
    try:
        end = time.monotonic() + 90
        while not all(arrivals.values()) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        while any(c.get_subscription_count() < 1 for c in commands) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        warm = time.monotonic() + 2.0
        while time.monotonic() < warm:
            ex.spin_once(timeout_sec=0.01)
        for box in (*arrivals.values(), *stamps.values()):
            box.clear()
        diags.clear()
        cpu0, w0, ticks0 = _tree_cpu_s(proc), time.monotonic(), cpu_ticks()
        spin_driven(ex, commands, drive, w0, w0 + seconds)  # U = drive(t) to every cylinder
        cpu1, w1 = _tree_cpu_s(proc), time.monotonic()
        steal = steal_pct(ticks0, cpu_ticks())
        period = publish_every / RATE
        late_pct, worst_late_pct = _late_shares(arrivals.values(), period)
        stamp_late_pct, worst_stamp_late_pct = _late_shares(stamps.values(), period)
        counts = [len(a) for a in arrivals.values()]
        n_total = sum(counts)
        node_late = _node_late(diags)
        per_device = _node_late_by_device(diags)
        ticks = {ns: max(len(s), 1) * publish_every for ns, s in stamps.items()}
        # a cylinder without diagnostics in the run has no count of its own: nan (not met)
        worst_node = (
            max(100.0 * per_device[ns] / ticks[ns] for ns in ticks)
            if set(ticks) <= set(per_device)
            else math.nan
        )
        out.update(
            rate=float(np.median(counts)) / (w1 - w0) * publish_every,
            late_pct=late_pct,
            worst_late_pct=worst_late_pct,
            stamp_late_pct=stamp_late_pct,
            worst_stamp_late_pct=worst_stamp_late_pct,
            slowest_rate=min(counts) / (w1 - w0) * publish_every,
            node_late_pct=100.0 * node_late / max(n_total * publish_every, 1),
            worst_node_late_pct=worst_node,
            cpu_per_tick_us=(cpu1 - cpu0) / max(n_total * publish_every, 1) * 1e6,
            cores=(cpu1 - cpu0) / (w1 - w0),
            steal_pct=steal,
        )
    finally:
        out["exit_code"] = stop([proc])
        out["load"] = max(load0, os.getloadavg()[0])
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
        tmp.cleanup()
    return out


def gil_release(seconds: float = 1.0) -> float:
    """Speed of a pure Python loop while another thread runs the cylinder's kernel
    (``advance_held``, K = 11, 100 substeps) back to back, over its speed alone (1: the
    kernel holds no GIL; with a long switch interval a GIL-holding kernel starves it)."""
    import threading

    from fuzzy_hdc_ros.solver.factory import make_stepper

    st = make_stepper("hdc", K, None, 1e-5, "semi-implicit")
    st.advance_held(100, [0.0, 0.0])
    stop = threading.Event()

    def kernel() -> None:
        while not stop.is_set():
            st.advance_held(100, [0.0, 0.0])

    def count() -> int:
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            n += 1
        return n

    old = sys.getswitchinterval()
    sys.setswitchinterval(0.5)
    try:
        alone = count()
        th = threading.Thread(target=kernel, daemon=True)
        th.start()
        beside = count()
        stop.set()
        th.join()
    finally:
        sys.setswitchinterval(old)
    return beside / alone


def _late_shares(series: Any, period: float) -> tuple[float, float]:
    """Late ticks (:func:`~.node._late`) of each cylinder's time series, in % of all their
    messages together and of the worst cylinder's."""
    counted = [(len(t), _late(t, period)) for t in series]
    total = 100.0 * sum(late for _, late in counted) / max(sum(n for n, _ in counted), 1)
    return total, max(100.0 * late / max(n, 1) for n, late in counted)


def _history_params(namespaces: list[str], publish_every: int) -> str:
    """A params file that gives each device's ``joint_states`` publisher a history of
    HISTORY_S seconds (its qos_overrides depth), so that a measuring process that lags
    behind loses no message and the stamps keep their tick index."""
    import yaml

    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.node import NODE_NAME

    depth = max(10, int(HISTORY_S * RATE / publish_every))

    def node(ns: str) -> dict:  # a dict of its own per node: no YAML anchors for rcl's parser
        topic = f"{ns}/{topics.JOINT_STATES}"
        return {"ros__parameters": {"qos_overrides": {topic: {"publisher": {"depth": depth}}}}}

    return yaml.safe_dump({f"{ns}/{NODE_NAME}": node(ns) for ns in namespaces})


def sustained(result: dict[str, Any]) -> bool:
    """Whether a setting kept every cylinder at the tick rate with <= LATE_LIMIT % late
    ticks by stamp (publishing ticks) and counted by the devices (every tick; all of them
    and each)."""
    rate_ok = result.get("slowest_rate", 0.0) >= RATE_SHARE * RATE
    keys = ("worst_stamp_late_pct", "node_late_pct", "worst_node_late_pct")
    late = (result.get(k, math.inf) for k in keys)
    return rate_ok and all(v <= LATE_LIMIT for v in late)


def _node_late(diags: list[Any]) -> float:
    """Sum of ``late_ticks_window`` over every device's diagnostics (all windows)."""
    total = 0.0
    for m in diags:
        for st in m.status:
            if PREFIX not in st.name:
                continue
            for kv in st.values:
                if kv.key == "late_ticks_window":
                    total += float(kv.value)
    return total


def _node_late_by_device(diags: list[Any]) -> dict[str, float]:
    """``late_ticks_window`` summed per device, by its namespace (the status name's part
    before the node name)."""
    out: dict[str, float] = {}
    for m in diags:
        for st in m.status:
            if PREFIX not in st.name:
                continue
            ns = st.name.split(":", 1)[0].rsplit("/", 1)[0]
            for kv in st.values:
                if kv.key == "late_ticks_window":
                    out[ns] = out.get(ns, 0.0) + float(kv.value)
    return out


def run(
    counts: tuple[int, ...] = (1, 2, 3, 4),
    publish_every: tuple[int, ...] = (1, 10),
    processes: tuple[str, ...] = ("1", "auto"),
    seconds: float = 10.0,
    priorities: tuple[int, ...] = PRIORITIES,
) -> list[dict]:
    """Rows ``{"benchmark", "value", "unit"}`` for every setting, once per priority (back
    to back; the rows of each but the last have the ratio to the last one's)."""
    env = bench_env()
    run_setting(1, 1, "1", 0.5, env)  # warm the JIT cache
    rows: list[dict] = [
        {
            "benchmark": "Python loop speed beside a kernel thread / alone (switch interval "
            "0.5 s; 1: the kernel releases the GIL)",
            "value": round(gil_release(), 2),
            "unit": "",
        }
    ]
    for pe in publish_every:
        settings = [(1, "1", True)] + [(n, p, False) for p in processes for n in counts]
        for n, procs, baseline in settings:
            results = [
                (p, run_setting(n, pe, procs, seconds, env, baseline, p)) for p in priorities
            ]
            base = results[-1][1]
            for priority, r in results:
                what = "hdc_node (baseline)" if baseline else f"hdc_multi --processes {procs}"
                tag = (
                    f"{n} x hdc K={K} 1 kHz, publish_every {pe}, {what}, thread_priority {priority}"
                )
                ok = sustained(r)
                for label, key, digits, unit in ROWS:
                    v = r.get(key, math.nan)
                    row = {
                        "benchmark": f"{label} ({tag})",
                        "value": v if key == "exit_code" else round(v, digits),
                        "unit": unit,
                    }
                    b = base.get(key, math.nan)
                    if key in RATIO_KEYS and r is not base and b:
                        row["ratio"] = round(v / b, 3)
                    rows.append(row)
                rows.append(
                    {"benchmark": f"sustained: every cylinder at >= {RATE_SHARE * RATE:g} Hz "
                     f"and <= {LATE_LIMIT:g} % late by stamp and by the nodes ({tag})",
                     "value": "yes" if ok else "no", "unit": ""}
                )  # fmt: skip
    return rows


ROWS = (
    ("late ticks by arrival, all cylinders", "late_pct", 2, "%"),
    ("late ticks by arrival, worst cylinder", "worst_late_pct", 2, "%"),
    ("late ticks by joint_states stamp, all cylinders", "stamp_late_pct", 2, "%"),
    ("late ticks by joint_states stamp, worst cylinder", "worst_stamp_late_pct", 2, "%"),
    ("late ticks counted by the nodes", "node_late_pct", 2, "%"),
    ("late ticks counted by the nodes, worst cylinder", "worst_node_late_pct", 2, "%"),
    ("received rate per cylinder (median)", "rate", 1, "Hz"),
    ("received rate, slowest cylinder", "slowest_rate", 1, "Hz"),
    ("CPU per tick", "cpu_per_tick_us", 1, "us"),
    ("CPU", "cores", 2, "cores"),
    ("exit code after SIGINT (largest)", "exit_code", 0, ""),
    ("machine load, 1 min", "load", 2, ""),
    ("CPU time the host took (steal)", "steal_pct", 2, "%"),
)
#: the rows that also get the ratio priority on / priority off (same run)
RATIO_KEYS = (
    "late_pct",
    "worst_late_pct",
    "stamp_late_pct",
    "worst_stamp_late_pct",
    "node_late_pct",
    "rate",
    "cpu_per_tick_us",
)


#: the page's settings: (id, cylinders, processes, baseline), every tick published,
#: thread_priority 50; ``hdc_multi --count 4`` (``--processes auto``) sustained is the target
#: of issue #29
PAGE_SETTINGS = (("baseline", 1, "1", True), ("4x1", 4, "1", False), ("4", 4, "auto", False))
#: (id, what, field, unit) of each setting's rows
PAGE_ROWS = (
    (
        "late_stamp_worst",
        "late ticks by `joint_states` stamp, worst cylinder",
        "worst_stamp_late_pct",
        "%",
    ),
    ("late_node", "late ticks counted by the devices", "node_late_pct", "%"),
    (
        "late_node_worst",
        "late ticks counted by the devices, worst cylinder",
        "worst_node_late_pct",
        "%",
    ),
    ("late_arrival_worst", "late ticks by arrival here, worst cylinder", "worst_late_pct", "%"),
    ("rate_slowest", "received rate, slowest cylinder", "slowest_rate", "Hz"),
    ("cpu_tick", "CPU per tick", "cpu_per_tick_us", "us"),
    ("cores", "CPU", "cores", "cores"),
    ("steal", "CPU time the host took from this machine meanwhile (steal)", "steal_pct", "%"),
)
PAGE_SECONDS = 10.0


def rows() -> list[Row]:
    env = bench_env()
    run_setting(1, 1, "1", 0.5, env)  # warm the JIT cache
    out = [
        Row(
            "multi.gil",
            "Python loop speed beside a kernel thread over its speed alone "
            "(switch interval 0.5 s; 1: the kernel releases the GIL)",
            gil_release(),
            "",
        )
    ]
    for sid, n, procs, baseline in PAGE_SETTINGS:
        r = run_setting(n, 1, procs, PAGE_SECONDS, env, baseline, PRIORITIES[0])
        what = (
            "one `hdc_node`"
            if baseline
            else f"`hdc_multi --count {n} --processes {procs}`"
            + (f" ({process_count(procs, n)} processes here)" if procs == "auto" else "")
        )
        command = (
            f"python -m tools.bench.multi --counts {n} --publish-every 1 --processes "
            f"{procs} --seconds {PAGE_SECONDS:g} --priorities {PRIORITIES[0]}"
        )
        for rid, label, field, unit in PAGE_ROWS:
            out.append(
                Row(
                    f"multi.{sid}.{rid}",
                    f"{what}: {label}",
                    r.get(field, math.nan),
                    unit,
                    None,
                    command,
                )
            )
        out.append(
            Row(
                f"multi.{sid}.sustained",
                f"{what}: sustained (every cylinder at >= "
                f"{RATE_SHARE * RATE:g} Hz, <= {LATE_LIMIT:g} % late by stamp and by "
                "the devices)",
                "yes" if sustained(r) else "no",
                "",
                Target("==", "yes", 29) if procs == "auto" else None,
                command,
            )
        )
    return out


WORKLOAD = Workload(
    name="multi",
    title="Several cylinders on one machine (`hdc_multi`)",
    about=f"N cylinders (model `hdc`, K = {K}, {RATE:g} Hz, dt = 1e-5 s, every tick "
    f"published, `thread_priority` {PRIORITIES[0]}) in one `hdc_multi` process and in "
    "`hdc_multi --count 4` as it runs by default (`--processes auto`: one process per core), "
    "beside one plain `hdc_node` as the baseline, seen from a measuring process that "
    "subscribes to every cylinder's `joint_states` and drives every cylinder with U = 0.4 "
    "sin(pi t) at 50 Hz during the measured window (as the node workload drives its node): "
    "late ticks by stamp (the time the device started the tick), by the devices' own count "
    "and by arrival here (which also counts this process's own delays), the received rate "
    "and the CPU of the device "
    f"processes, over {PAGE_SECONDS:g} s per setting, with the CPU time the host took from "
    "this virtual machine meanwhile (late ticks at 1 kHz follow it).",
    rows=rows,
)


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split(","))


def _processes(text: str) -> tuple[str, ...]:
    return tuple(v if v == "auto" else str(int(v)) for v in text.split(","))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", type=_ints, default=(1, 2, 3, 4))
    ap.add_argument("--publish-every", type=_ints, default=(1, 10))
    ap.add_argument("--processes", type=_processes, default=("1", "auto"),
                    help="hdc_multi --processes values (auto: one per core)")  # fmt: skip
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--priorities", type=_ints, default=PRIORITIES, help="thread_priority values")
    a = ap.parse_args(argv)
    for row in run(a.counts, a.publish_every, a.processes, a.seconds, a.priorities):
        print(f"| {row['benchmark']} | {row['value']} | {row['unit']} | {row.get('ratio', '')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
