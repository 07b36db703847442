"""Flood harness: ``hdc_node`` at 1 kHz while another process floods ``valve_voltage``.

``make bench WORKLOAD=flood`` puts the product's default settings on the page (:func:`rows`);
``python -m tools.bench.flood --seconds 90 --rates 10000,0 --executors events`` prints the
rows of any matrix of settings (an investigation tool). Three processes: the node (model
``hdc``, K = 11, 1 kHz, ``command_timeout`` 0, ``max_valve_voltage`` 1e6 so that no command
is clamped), the flooder (``python -m tools.bench.flood publish``: a reliable, keep-last 10
publisher like ``ros2 topic pub``, at a fixed rate or, with rate 0, as fast as it can) and
this process, which measures with raw subscriptions on rclpy's C++ EventsExecutor:

- late ticks: the node's own count (diagnostics ``late_ticks_window``, summed) and by the
  ``joint_states`` stamps (a tick more than one period behind the schedule fitted to the
  median offset), over the ticks received;
- the largest gap between two ``/diagnostics`` messages (arrival here; period 1 s);
- the node's RSS (``/proc/<pid>/status``) at the start of the flood, its largest value and
  its value at the end;
- the age of the applied command: every flood message carries its send time (wall clock,
  seconds since the run's origin) as its value, so the ``applied_valve_voltage`` of each
  tick says which command the tick applied; age = its arrival here - that send time (p50,
  p99, max): the age at the tick plus the delivery back to this process, an upper bound;
  and the age at the tick's publication (the message's source time stamp, taken by the
  node's tick thread as it publishes, at the start of the tick, before its step - the send
  time: p50, p99), without the way back;
- what the flood itself did: the flooder saves its send times (``publish --times``), and
  the rows give its gaps between sends (p99, max) while the node published, and the age at
  the tick's publication behind the newest command sent by then (p50, p99;
  :func:`flood_timing`): a flooder that stalls leaves nothing newer to apply, so this is
  the node's part of the age (the command's way in and its wait for the tick);
- the flood rate reached (messages sent / s) and the commands the node took (its
  diagnostics' ``commands_received``: at most one per topic per pass of its tick thread);
- the node's CPU per tick (utime + stime of its process over the ticks received) and the
  SCHED_FIFO priority its tick thread got (diagnostics ``tick_thread_priority``).

Each setting runs once per ``thread_priority`` (default 50, then 0: normal scheduling),
back to back, so that the ratios priority on / off (the ``ratio`` column) compare runs under
the same load; ``--switch-intervals`` also varies the node's ``sys.setswitchinterval``,
``--flooder-priorities`` the SCHED_FIFO priority of the flooder's sending thread (0: normal
scheduling; a real-time command source), ``--dds-profiles`` the Fast DDS profile of the
node's process (``config/fastdds/realtime_reception.xml``: its DDS threads at SCHED_FIFO).

The flood is held for ``seconds`` (default FLOOD_S, or ``$FUZZY_HDC_FLOOD_S``).
"""

from __future__ import annotations

import argparse
import itertools
import os
import random
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from tools.bench.node import _cpu_s, _late, bench_env, stamp_ns, stop
from tools.bench.registry import Row, Workload, at_most

RATE = 1000.0
K = 11
NS = "/flood"
#: flood duration of the command line (s)
FLOOD_S = 20.0
#: flood rates of the command line (messages/s; 0: as fast as the flooder can)
RATES = (10_000.0, 0.0)
EXECUTORS = ("events", "single_threaded")
#: the tick thread's priorities of the command line (run back to back: on, then off)
PRIORITIES = (50, 0)
#: runs the node with the switch interval given as its first argument
SWITCH_WRAPPER = (
    "import sys; import fuzzy_hdc_ros.node.main as m; "
    "m.SWITCH_INTERVAL = float(sys.argv.pop(1)); sys.exit(m.main())"
)
#: seconds of normal ticking before the flood starts (RSS baseline, warm JIT)
SETTLE_S = 3.0
#: the most seconds a reliable flooder waits for its last messages to be acknowledged
ACK_WAIT_S = 10.0
#: the most send times a flooder keeps (8 bytes each)
MAX_TIMES = 5_000_000


# ---------------------------------------------------------------------- the flooder
def publish(
    topic: str,
    rate: float,
    seconds: float,
    origin: float,
    qos: str,
    times: str = "",
    priority: int = 0,
) -> int:
    """Publish std_msgs/Float64 on ``topic`` for ``seconds`` at ``rate`` per second (0: as
    fast as possible), each carrying its send time (``time.time() - origin``); prints the
    messages sent, the seconds taken and the last value sent. A reliable flooder then waits
    (at most ACK_WAIT_S) until its matched readers have acknowledged everything, so that the
    last message sent is delivered. ``times``: save the send times there (``.npy``, the
    first MAX_TIMES); ``priority`` > 0 (with a rate): the sending thread asks for SCHED_FIFO
    at it, as a real-time command source would run."""
    import numpy as np
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.interface import wire
    from fuzzy_hdc_ros.node import realtime
    from fuzzy_hdc_ros.node.output import fast_publish

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(f"flooder_{random.randrange(1 << 16)}", context=ctx)
    profile = qos_profile_sensor_data if qos == "best_effort" else QoSProfile(depth=10)
    pub = node.create_publisher(Float64, topic, profile)
    send = fast_publish(pub)
    end = time.monotonic() + 30
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    if priority > 0 and rate > 0:  # never at the max rate: a busy loop would hog a core
        got = realtime.configure_sched_fifo(priority)
        if got.warning:
            print(got.warning, file=sys.stderr)
    cap = min(int(rate * seconds * 1.1) + 1000 if rate > 0 else MAX_TIMES, MAX_TIMES)
    sent = np.empty(cap if times else 0)
    n = 0
    last = 0.0
    t0 = time.monotonic()
    stop = t0 + seconds
    period = 1.0 / rate if rate > 0 else 0.0
    clock, wall, encode = time.monotonic, time.time, wire.float64
    try:
        while True:
            now = clock()
            if now >= stop:
                break
            if period:  # missed slots are sent at once (bounded: at most 100 per loop)
                due = min(int((now - t0) / period) + 1 - n, 100)
                if due <= 0:
                    time.sleep(min(period, stop - now))
                    continue
            else:
                due = 100
            for _ in range(due):
                last = wall() - origin
                send(encode(last))
                if n < sent.size:
                    sent[n] = last
                n += 1
    finally:
        took = clock() - t0
        if times:
            np.save(times, sent[: min(n, sent.size)])
        if qos != "best_effort":  # a destroyed writer drops what its readers have not acked
            pub.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))
        print(f"{n} {took:.6f} {last!r}", flush=True)
        node.destroy_node()
        ctx.try_shutdown()
    return 0


# ---------------------------------------------------------------------- measuring
def _rss_kib(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _diag(msg: Any) -> dict[str, str]:
    return {kv.key: kv.value for st in msg.status for kv in st.values}


def node_command(params: list[str], switch_interval: float | None = None) -> list[str]:
    """The command line of an ``hdc_node`` with ``-p`` ``params`` (``name:=value``);
    ``switch_interval``: run it with that ``sys.setswitchinterval`` instead of the node's."""
    start = ["-m", "fuzzy_hdc_ros.node.main"]
    if switch_interval is not None:
        start = ["-c", SWITCH_WRAPPER, repr(float(switch_interval))]
    return [sys.executable, *start, "--ros-args", *(a for p in params for a in ("-p", p))]


def run_once(
    executor: str,
    flood_rate: float,
    seconds: float,
    qos: str = "reliable",
    priority: int = PRIORITIES[0],
    switch_interval: float | None = None,
    flooder_priority: int = 0,
    dds_profile: str = "",
) -> dict:
    """One node (tick thread at SCHED_FIFO ``priority``, 0: normal; ``dds_profile``: its
    process's FASTRTPS_DEFAULT_PROFILES_FILE), one flood (its sending thread at
    ``flooder_priority``); the measurements as a dict."""
    import tempfile

    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.executors import make_executor

    env = bench_env()
    origin = float(int(time.time()) - 1)
    params = [
        "model:=hdc",
        f"rate_hz:={RATE}",
        f"alpha_levels:={K}",
        "command_timeout:=0.0",
        "max_valve_voltage:=1000000.0",
        f"executor:={executor}",
        f"thread_priority:={priority}",
    ]
    node_cmd = [*node_command(params, switch_interval), "-r", f"__ns:={NS}"]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"flood_probe_{random.randrange(1 << 16)}", context=ctx)
    applied: list[tuple[int, float]] = []
    stamps: list[int] = []
    diags: list[tuple[float, Any]] = []

    def on_joint(d: bytes) -> None:
        stamps.append(stamp_ns(d))

    def on_applied(d: bytes) -> None:
        applied.append((time.time_ns(), struct.unpack_from("<d", d, 4)[0]))

    # the same topic taken with its message info (source time stamps) by polling: a node
    # no executor spins (the EventsExecutor passes no message info to raw callbacks)
    poller = rclpy.create_node(f"flood_stamps_{random.randrange(1 << 16)}", context=ctx)
    stamped_sub = poller.create_subscription(
        Float64, f"{NS}/{topics.APPLIED_VALVE_VOLTAGE}", lambda d: None, 10_000, raw=True
    )
    published: list[tuple[int, float]] = []

    def spin(timeout: float) -> None:
        ex.spin_once(timeout_sec=timeout)
        with stamped_sub.handle:
            while (got := stamped_sub.handle.take_message(Float64, True)) is not None:
                value = struct.unpack_from("<d", got[0], 4)[0]
                published.append((int(got[1]["source_timestamp"]), value))

    node.create_subscription(JointState, f"{NS}/{topics.JOINT_STATES}", on_joint, 1000, raw=True)
    node.create_subscription(
        Float64, f"{NS}/{topics.APPLIED_VALVE_VOLTAGE}", on_applied, 1000, raw=True
    )
    node.create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS, lambda m: diags.append((time.monotonic(), m)), 50
    )
    ex = make_executor("events", ctx)
    ex.add_node(node)
    load0 = os.getloadavg()[0]
    node_env = dict(env)
    node_env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    if dds_profile:
        node_env["FASTRTPS_DEFAULT_PROFILES_FILE"] = dds_profile
    proc = subprocess.Popen(
        node_cmd, env=node_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    flooder = None
    out: dict[str, Any] = {"executor": executor, "flood_rate": flood_rate, "seconds": seconds}
    scratch = tempfile.TemporaryDirectory(prefix="hdc_flood_")
    times_path = Path(scratch.name) / "sent.npy"
    pub = np.empty((0, 2))

    def spin_for(s: float, rss: list[int] | None = None) -> None:
        end = time.monotonic() + s
        next_rss = time.monotonic()
        while time.monotonic() < end:
            spin(0.01)
            if rss is not None and time.monotonic() >= next_rss:
                v = _rss_kib(proc.pid)
                if v is not None:
                    rss.append(v)
                next_rss += 1.0

    try:
        end = time.monotonic() + 90
        while not stamps and time.monotonic() < end:
            spin(0.05)
        if not stamps:
            raise RuntimeError("the node did not start: " + proc.stderr.read1().decode())
        spin_for(SETTLE_S)
        flooder = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tools.bench.flood",
                "publish",
                "--topic",
                f"{NS}/{topics.VALVE_VOLTAGE}",
                "--rate",
                str(flood_rate),
                "--seconds",
                str(seconds),
                "--origin",
                repr(origin),
                "--qos",
                qos,
                "--times",
                str(times_path),
                "--priority",
                str(flooder_priority),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # the flood starts once the flooder's publisher has matched: wait for the first
        # applied command (commands are the wall time since origin, > 0)
        end = time.monotonic() + 30
        while not any(v > 0 for _t, v in applied[-50:]) and time.monotonic() < end:
            spin(0.01)
        applied.clear()
        published.clear()
        stamps.clear()
        diags.clear()
        rss: list[int] = []
        cpu0 = _cpu_s(proc.pid)
        spin_for(seconds - 1.0, rss)  # the flood's last second is not measured
        cpu1 = _cpu_s(proc.pid)
        n_stamps = len(stamps)
        got = np.array([a for a in applied if a[1] > 0], dtype=float).reshape(-1, 2)
        age = got[:, 0] * 1e-9 - origin - got[:, 1]  # arrival here - send time
        pub = np.array([a for a in published if a[1] > 0], dtype=float).reshape(-1, 2)
        at_tick = pub[:, 0] * 1e-9 - origin - pub[:, 1]  # the node's publication - send time
        gaps = np.diff([t for t, _ in diags]) if len(diags) > 1 else np.array([np.inf])
        vals = [_diag(m) for _, m in diags]
        node_late = sum(int(v.get("late_ticks_window", 0)) for v in vals)
        received = [int(v["commands_received"]) for v in vals if "commands_received" in v]
        window = max(diags[-1][0] - diags[0][0], 1e-9) if len(diags) > 1 else float("nan")
        out.update(
            ticks=n_stamps,
            late_node_pct=100.0 * node_late / max(n_stamps, 1),
            late_stamp_pct=100.0 * _late(stamps, 1.0 / RATE) / max(n_stamps, 1),
            diag_gap_max_s=float(np.max(gaps)) if len(diags) > 1 else float("inf"),
            diagnostics=len(diags),
            rss_start_mib=rss[0] / 1024 if rss else float("nan"),
            rss_max_mib=max(rss) / 1024 if rss else float("nan"),
            rss_growth_mib=(rss[-1] - rss[0]) / 1024 if rss else float("nan"),
            age_p50_ms=float(np.percentile(age, 50)) * 1e3 if age.size else float("nan"),
            age_p99_ms=float(np.percentile(age, 99)) * 1e3 if age.size else float("nan"),
            age_max_ms=float(np.max(age)) * 1e3 if age.size else float("nan"),
            tick_age_p50_ms=_pct(at_tick, 50),
            tick_age_p99_ms=_pct(at_tick, 99),
            intake_hz=(received[-1] - received[0]) / window if len(received) > 1 else 0.0,
            cpu_per_tick_us=(cpu1 - cpu0) / max(n_stamps, 1) * 1e6,
            priority_got=_got_priority(vals),
        )
    finally:
        if flooder is not None:
            try:
                fo, _fe = flooder.communicate(timeout=seconds + 60)
                sent, took = fo.split()[:2]
                out["flood_sent_hz"] = int(sent) / max(float(took), 1e-9)
            except (subprocess.TimeoutExpired, ValueError):
                flooder.kill()
                flooder.communicate()
                out["flood_sent_hz"] = float("nan")
            if times_path.exists() and len(pub):
                out.update(flood_timing(np.load(times_path), pub, origin))
        scratch.cleanup()
        out["exit_code"] = stop([proc])
        out["load"] = max(load0, os.getloadavg()[0])
        ex.shutdown()
        node.destroy_node()
        poller.destroy_node()
        ctx.try_shutdown()
    return out


def flood_timing(sent: Any, published: Any, origin: float) -> dict[str, float]:
    """What the flood itself did while it was measured, and the node's part of the command
    age. ``sent``: the flooder's send times (s since ``origin``, increasing); ``published``:
    rows (source time stamp in ns, command value = its send time) of the node's
    ``applied_valve_voltage``.

    - the flooder's gaps between consecutive sends (p99, max) while the node published: a
      command source that stalls leaves the node nothing newer to apply;
    - ``behind``: for each tick, the newest command sent before the tick published minus
      the one it applied (p50, p99): the age without the flooder's own stalls, i.e. the
      command's way into the node and its wait for the tick.
    """
    import numpy as np

    at = published[:, 0] * 1e-9 - origin
    newest = np.searchsorted(sent, at, side="right") - 1  # index of the newest sent
    ok = newest >= 0
    behind = sent[newest[ok]] - published[ok, 1]
    # the sends from the newest before the first tick to the newest before the last one
    gaps = np.diff(sent[newest[ok].min() : newest.max() + 1]) if ok.any() else np.array([])
    return dict(
        flood_gap_p99_ms=_pct(gaps, 99),
        flood_gap_max_ms=float(gaps.max()) * 1e3 if gaps.size else float("nan"),
        behind_p50_ms=_pct(behind, 50),
        behind_p99_ms=_pct(behind, 99),
    )


def _pct(a: Any, q: float) -> float:
    """Percentile ``q`` of ``a`` in ms (nan when empty)."""
    import numpy as np

    return float(np.percentile(a, q)) * 1e3 if len(a) else float("nan")


def _got_priority(vals: list[dict[str, str]]) -> float:
    """The tick thread's SCHED_FIFO priority as its diagnostics report it (nan: none)."""
    got = [v["tick_thread_priority"] for v in vals if "tick_thread_priority" in v]
    return float(got[-1]) if got else float("nan")


ROWS = (
    ("tick thread SCHED_FIFO priority got (diagnostics)", "priority_got", 0, ""),
    ("flood rate sent", "flood_sent_hz", 0, "msg/s"),
    ("commands taken by the node (latest wins)", "intake_hz", 0, "msg/s"),
    ("late ticks counted by the node", "late_node_pct", 2, "%"),
    ("late ticks by joint_states stamp", "late_stamp_pct", 2, "%"),
    ("largest /diagnostics gap", "diag_gap_max_s", 2, "s"),
    ("RSS at the start of the flood", "rss_start_mib", 1, "MiB"),
    ("RSS growth over the flood", "rss_growth_mib", 2, "MiB"),
    ("RSS largest", "rss_max_mib", 1, "MiB"),
    ("applied-command age p50", "age_p50_ms", 2, "ms"),
    ("applied-command age p99", "age_p99_ms", 2, "ms"),
    ("applied-command age max", "age_max_ms", 2, "ms"),
    ("applied-command age at the tick's publication p50", "tick_age_p50_ms", 2, "ms"),
    ("applied-command age at the tick's publication p99", "tick_age_p99_ms", 2, "ms"),
    ("flooder's gap between sends p99", "flood_gap_p99_ms", 2, "ms"),
    ("flooder's gap between sends max", "flood_gap_max_ms", 2, "ms"),
    (
        "applied command behind the newest sent, at the tick's publication p50",
        "behind_p50_ms",
        2,
        "ms",
    ),
    (
        "applied command behind the newest sent, at the tick's publication p99",
        "behind_p99_ms",
        2,
        "ms",
    ),
    ("node CPU per tick", "cpu_per_tick_us", 1, "us"),
    ("exit code after SIGINT", "exit_code", 0, ""),
    ("machine load, 1 min", "load", 2, ""),
)


#: the rows that also get the ratio priority on / priority off (same run)
RATIO_KEYS = (
    "late_node_pct",
    "late_stamp_pct",
    "age_p50_ms",
    "age_p99_ms",
    "tick_age_p99_ms",
    "cpu_per_tick_us",
)


def run(
    seconds: float | None = None,
    rates: tuple[float, ...] = RATES,
    executors: tuple[str, ...] = EXECUTORS,
    priorities: tuple[int, ...] = PRIORITIES,
    switch_intervals: tuple[float | None, ...] = (None,),
    flooder_priorities: tuple[int, ...] = (0,),
    dds_profiles: tuple[str, ...] = ("",),
) -> list[dict]:
    """Rows ``{"benchmark", "value", "unit"}`` for every executor, flood rate, switch
    interval, flooder priority, node DDS profile and tick-thread priority (the tick-thread
    priorities back to back; the rows of each but the last have the ratio to the last
    one's, e.g. priority 50 / priority 0)."""
    seconds = float(os.environ.get("FUZZY_HDC_FLOOD_S", FLOOD_S)) if seconds is None else seconds
    rows: list[dict] = []
    for executor in executors:
        for rate in rates:
            for si, fp, dp in itertools.product(switch_intervals, flooder_priorities, dds_profiles):
                results = [
                    (p, run_once(executor, rate, seconds, "reliable", p, si, fp, dp))
                    for p in priorities
                ]
                base = results[-1][1]
                for priority, res in results:
                    flood = f"{rate:g}/s" if rate > 0 else "max rate"
                    tag = (
                        f"hdc K={K} at {RATE:g} Hz, {flood} flood for {seconds:g} s, {executor}, "
                        f"thread_priority {priority}"
                    )
                    if si is not None:
                        tag += f", switch interval {si * 1e3:g} ms"
                    if fp > 0:
                        tag += f", flooder at SCHED_FIFO {fp}"
                    if dp:
                        tag += f", node DDS profile {Path(dp).name}"
                    for label, key, digits, unit in ROWS:
                        v = res.get(key, float("nan"))
                        row = {
                            "benchmark": f"{label} ({tag})",
                            "value": round(v, digits),
                            "unit": unit,
                        }
                        b = base.get(key, float("nan"))
                        if key in RATIO_KEYS and res is not base and b:
                            row["ratio"] = round(v / b, 3)
                        rows.append(row)
    return rows


#: the page's floods: (rate, seconds); 10 kHz for 90 s is the setting of issue #12's targets
PAGE_FLOODS = ((10_000.0, 90.0), (0.0, 20.0))
#: (id, what, field, unit, target at 10 kHz) of the page's rows
PAGE_ROWS = (
    ("sent", "flood rate sent", "flood_sent_hz", "msg/s", None),
    ("taken", "commands taken by the node (latest wins)", "intake_hz", "msg/s", None),
    ("late_node", "late ticks counted by the node", "late_node_pct", "%", at_most(2.0, 12)),
    ("late_stamp", "late ticks by `joint_states` stamp", "late_stamp_pct", "%", None),
    (
        "diag_gap",
        "largest gap between `/diagnostics` messages",
        "diag_gap_max_s",
        "s",
        at_most(1.5, 12),
    ),
    ("rss_growth", "RSS growth over the flood", "rss_growth_mb", "MB", at_most(5.0, 12)),
    (
        "age_tick_p99",
        "applied-command age at the tick's publication, p99",
        "tick_age_p99_ms",
        "ms",
        at_most(2.0, 12),
    ),
    ("age_p99", "applied-command age on arrival here, p99", "age_p99_ms", "ms", None),
    (
        "behind_p99",
        "applied command behind the newest sent, at the tick's publication, p99",
        "behind_p99_ms",
        "ms",
        None,
    ),
    ("flooder_gap_p99", "the flooder's gap between sends, p99", "flood_gap_p99_ms", "ms", None),
    ("cpu_tick", "node CPU per tick", "cpu_per_tick_us", "us", None),
    ("priority", "tick thread SCHED_FIFO priority got", "priority_got", "", None),
    ("exit_code", "exit code after SIGINT", "exit_code", "", None),
)


def rows() -> list[Row]:
    """The product's defaults (events executor, thread_priority 50) under each flood."""
    out = []
    for rate, seconds in PAGE_FLOODS:
        res = run_once("events", rate, seconds, "reliable", PRIORITIES[0])
        res["rss_growth_mb"] = res.get("rss_growth_mib", float("nan")) * 2**20 / 1e6
        key = f"{rate / 1000:g}k" if rate else "max"
        flood = (
            f"{rate:g}/s flood for {seconds:g} s" if rate else f"max-rate flood for {seconds:g} s"
        )
        command = (
            f"python -m tools.bench.flood --seconds {seconds:g} --rates {rate:g} "
            f"--executors events --priorities {PRIORITIES[0]}"
        )
        for rid, label, field, unit, target in PAGE_ROWS:
            out.append(
                Row(
                    f"flood.{key}.{rid}",
                    f"{flood}: {label}",
                    res.get(field, float("nan")),
                    unit,
                    target if rate else None,
                    command,
                )
            )
    return out


WORKLOAD = Workload(
    name="flood",
    title="`hdc_node` under a command flood",
    about=f"`hdc_node` (model `hdc`, K = {K}, {RATE:g} Hz, the default executor and "
    f"`thread_priority` {PRIORITIES[0]}, `command_timeout` 0, `max_valve_voltage` 1e6) while "
    "another process floods `valve_voltage` (a reliable keep-last-10 publisher, at 10 kHz "
    "or as fast as it can); every flood message carries its send time, so each tick's "
    "`applied_valve_voltage` says how old the command it applied was. Measured by a third "
    "process: late ticks, diagnostics gaps, RSS, command age and the node's CPU.",
    rows=rows,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="flood benchmark (see the module docstring)")
    sub = ap.add_subparsers(dest="cmd")
    p = sub.add_parser("publish", help="flood a topic (the flooder process)")
    p.add_argument("--topic", required=True)
    p.add_argument("--rate", type=float, default=10_000.0, help="messages/s (0: max)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--origin", type=float, default=0.0)
    p.add_argument("--qos", choices=("reliable", "best_effort"), default="reliable")
    p.add_argument("--times", default="", help="save the send times to this .npy file")
    p.add_argument("--priority", type=int, default=0, help="SCHED_FIFO of the sending thread")
    ap.add_argument("--seconds", type=float, default=None, help=f"flood length (default {FLOOD_S})")
    ap.add_argument("--rates", default=",".join(f"{r:g}" for r in RATES))
    ap.add_argument("--executors", default=",".join(EXECUTORS))
    ap.add_argument(
        "--priorities",
        default=",".join(str(p) for p in PRIORITIES),
        help="thread_priority values, run back to back (0: normal scheduling)",
    )
    ap.add_argument(
        "--switch-intervals",
        default="",
        help="sys.setswitchinterval values of the node (s; default: the node's own)",
    )
    ap.add_argument(
        "--flooder-priorities",
        default="0",
        help="SCHED_FIFO priorities of the flooder's sending thread (0: normal scheduling)",
    )
    ap.add_argument(
        "--dds-profiles",
        default="",
        help="Fast DDS XML profiles for the node's process, comma-separated ('' or none: "
        "without), e.g. none,config/fastdds/realtime_reception.xml",
    )
    args = ap.parse_args(argv)
    if args.cmd == "publish":
        return publish(
            args.topic, args.rate, args.seconds, args.origin, args.qos, args.times, args.priority
        )
    rows = run(
        args.seconds,
        tuple(float(r) for r in args.rates.split(",")),
        tuple(args.executors.split(",")),
        tuple(int(p) for p in args.priorities.split(",")),
        tuple(float(v) for v in args.switch_intervals.split(","))
        if args.switch_intervals
        else (None,),
        tuple(int(p) for p in args.flooder_priorities.split(",")),
        tuple(
            "" if d in ("", "none") else str(Path(d).resolve())
            for d in args.dds_profiles.split(",")
        ),
    )
    for row in rows:
        print(f"| {row['benchmark']} | {row['value']} | {row['unit']} | {row.get('ratio', '')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
