"""``hdc_node`` at 1 kHz in its own process, seen from this process (``make bench
WORKLOAD=node``). The subscriber uses raw subscriptions of only the topics it needs and
rclpy's C++ EventsExecutor."""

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
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tools.bench.page import cpu_ticks, steal_pct
from tools.bench.registry import Row, Workload, at_most

MODEL = "hdc"
RATE = 1000.0
K = 11


def drive(t: float) -> float:
    """U(t) of the measured runs: the piston moves over most of its stroke."""
    return 0.4 * math.sin(math.pi * t)


def spin_driven(ex: Any, publishers: list[Any], profile: Any, w0: float, t_end: float) -> None:
    """Spin ``ex`` until ``t_end`` (``time.monotonic`` s), sending U = ``profile(t - w0)``
    as a std_msgs/Float64 to every publisher at 50 Hz (nothing when ``profile`` is None)."""
    from std_msgs.msg import Float64

    next_cmd = w0
    while time.monotonic() < t_end:
        if profile is not None and time.monotonic() >= next_cmd:
            msg = Float64(data=float(profile(time.monotonic() - w0)))
            for pub in publishers:
                pub.publish(msg)
            next_cmd += 0.02
        ex.spin_once(timeout_sec=0.005 if profile is not None else 0.01)


def _paced(ticks: int) -> Iterator[int]:
    """``range(ticks)``, each one after sleeping until it is due on a ``RATE`` schedule (as
    the node's tick thread sleeps)."""
    due = time.monotonic()
    for i in range(ticks):
        due += 1.0 / RATE
        rest = due - time.monotonic()
        if rest > 0:
            time.sleep(rest)
        yield i


#: the node's namespace in the benchmark
NS = "/bench"
#: off/on runs, alternating: the node's CPU varies by several percent between runs on a
#: shared machine, so the overhead is taken from the medians
PAIRS = 5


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


def stop(procs: list[subprocess.Popen], timeout: float = 30.0) -> int:
    """SIGINT to every process, then wait for each (at most ``timeout`` s, then SIGKILL);
    the largest exit code."""
    for p in procs:
        p.send_signal(signal.SIGINT)
    codes = []
    for p in procs:
        try:
            p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
        codes.append(p.returncode)
    return max(codes)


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


def _run_once(
    model: str,
    record: str | None,
    seconds: float,
    env: dict,
    extra: tuple[str, ...] = (),
    diag_keys: tuple[str, ...] = (),
    profile: Any = None,
) -> dict[str, Any]:
    """One run of the node (``extra``: more node arguments); ``diag_keys``: diagnostics
    values to report as well (their last value, as numbers where they are); ``profile``:
    U(t) to drive it with while it is measured (None: no command)."""
    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray

    from fuzzy_hdc_ros.device.recording import RECORDER_THREAD
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.node.executors import make_executor
    from fuzzy_hdc_ros.node.ticks import TICK_THREAD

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
    cmd += list(extra)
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
        cpu0, w0, ticks0 = _cpu_s(proc.pid), time.monotonic(), cpu_ticks()
        rec0 = _cpu_s(proc.pid, rec_tid) if rec_tid else math.nan
        tick_tid = _thread_id(proc.pid, TICK_THREAD)
        tick0 = _cpu_s(proc.pid, tick_tid) if tick_tid else math.nan
        # phase 1: ticks as seen by a subscriber
        spin_driven(ex, [pub], profile, w0, w0 + seconds)
        cpu1, w1, steal = _cpu_s(proc.pid), time.monotonic(), steal_pct(ticks0, cpu_ticks())
        rec1 = _cpu_s(proc.pid, rec_tid) if rec_tid else math.nan
        tick1 = _cpu_s(proc.pid, tick_tid) if tick_tid else math.nan
        wcpu1 = _cpu_s(writer) if writer else (math.nan if record else 0.0)
        n, n_stamps = len(arrivals), len(stamps)
        late, late_stamp = _late(arrivals, 1.0 / RATE), _late(stamps, 1.0 / RATE)
        node_late = _diag_value(diags, "late_ticks_window", sum_all=True)
        for key in diag_keys:
            v = _diag_value(diags, key)
            if v is not None:
                out[key] = v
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
            tick_thread_per_tick_us=(tick1 - tick0) / max(n, 1) * 1e6,
            writer_per_tick_us=(wcpu1 - wcpu0) / max(n, 1) * 1e6,
            cpu_pct=100.0 * (cpu1 - cpu0 + wcpu1 - wcpu0) / (w1 - w0),
            steal_pct=steal,
            lat_median_ms=float(np.median(lat)) * 1e3 if lat.size else float("nan"),
            lat_p99_ms=float(np.percentile(lat, 99)) * 1e3 if lat.size else float("nan"),
        )
    finally:
        out["exit_code"] = stop([proc])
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
                    v = {"True": 1.0, "False": 0.0}.get(kv.value, kv.value)
                    try:
                        vals.append(float(v))
                    except ValueError:
                        continue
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


#: a subscriber process for :func:`cross_process_publish` (domain and topic as arguments)
_SUBSCRIBER = """
import sys, time, rclpy
from std_msgs.msg import Float64
ctx = rclpy.Context(); rclpy.init(context=ctx, domain_id=int(sys.argv[1]))
node = rclpy.create_node(sys.argv[3], context=ctx)
node.create_subscription(Float64, sys.argv[2], lambda d: None, 1000, raw=True)
ex = rclpy.executors.SingleThreadedExecutor(context=ctx); ex.add_node(node)
end = time.monotonic() + 300  # ends at SIGINT, at the latest after 300 s
try:
    while ctx.ok() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
finally:
    ctx.try_shutdown()
"""


def cross_process_publish(env: dict, ticks: int = 2000, repeats: int = 5) -> float:
    """CPU seconds per publish of a serialized std_msgs/Float64 by ``publish_raw`` at
    ``RATE`` to a subscriber in another process (the publisher sleeps between publishes,
    as the tick thread does), median of ``repeats`` runs: what delivering one tick to one
    subscriber process costs the publishing thread."""
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.interface import wire
    from fuzzy_hdc_ros.node.output import fast_publish

    topic, name = f"bench_cross_{random.randrange(1 << 16)}", f"bench_sub_{os.getpid()}"
    sub = subprocess.Popen(
        [sys.executable, "-c", _SUBSCRIBER, env["ROS_DOMAIN_ID"], topic, name],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"bench_cross_pub_{random.randrange(1 << 16)}", context=ctx)
    try:
        pub = node.create_publisher(Float64, topic, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        end = time.monotonic() + 20
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        if pub.get_subscription_count() < 1:
            return math.nan
        data, raw = wire.float64(0.5), fast_publish(pub)
        runs = []
        for _ in range(repeats):
            cpu = 0.0
            for _ in _paced(ticks):
                c = time.thread_time()
                raw(data)
                cpu += time.thread_time() - c
            runs.append(cpu / ticks)
        ex.shutdown()
        return float(np.median(runs))
    finally:
        node.destroy_node()
        ctx.try_shutdown()
        stop([sub])


def floors(repeats: int = 5, ticks: int = 2000) -> dict[str, float]:
    """CPU seconds per tick of the two parts of the node's tick that no Python around them
    removes, in this process, medians of ``repeats`` alternating runs: ``wake``, a thread
    that only sleeps to the node's schedule (``RATE``); ``kernel``, the tick's kernel call
    (the device's stepper advancing its substeps, U following :func:`drive` from tick to
    tick, as in the node runs)."""
    import numpy as np

    from fuzzy_hdc_ros.device.device import Device
    from fuzzy_hdc_ros.models import registry

    model = registry.get(MODEL)
    dev = Device(model, {"model": MODEL, "rate_hz": RATE, "alpha_levels": K})
    st, substeps = dev.stepper, dev.cfg.substeps
    u = np.zeros(len(model.inputs))
    st.advance_held(substeps, u)  # loads the kernel
    wake, kernel = [], []
    tick = 0
    for _ in range(repeats):
        cpu = time.thread_time()
        for _ in _paced(ticks):
            pass
        wake.append((time.thread_time() - cpu) / ticks)
        cpu = time.thread_time()
        for _ in range(ticks // 4):
            u[0] = drive(tick / RATE)
            st.advance_held(substeps, u)
            tick += 1
        kernel.append((time.thread_time() - cpu) / (ticks // 4))
    return {"wake": float(np.median(wake)), "kernel": float(np.median(kernel))}


def _median(runs: list[dict[str, Any]], key: str) -> float:
    import numpy as np

    return float(np.median([r[key] for r in runs]))


def bench_env() -> dict[str, str]:
    """This environment on a random ROS domain, discovery on this host only, with the
    repository on the path of the processes it starts."""
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(random.randint(1, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return env


#: (id, what, field of a run, unit, target) of each run's rows
PER_RUN = (
    ("rate", "received rate", "rate", "Hz", None),
    (
        "late_arrival",
        "late ticks seen by a subscriber, by arrival",
        "late_pct",
        "%",
        at_most(1.0, 4),
    ),
    (
        "late_stamp",
        "late ticks seen by a subscriber, by `joint_states` stamp",
        "late_stamp_pct",
        "%",
        None,
    ),
    ("late_node", "late ticks counted by the node", "node_late_pct", "%", None),
    ("dropped", "dropped ticks", "node_dropped", "", None),
    ("cpu_tick", "CPU per tick (node and bag writer processes)", "cpu_per_tick_us", "us", None),
    ("cpu", "CPU (node and bag writer processes)", "cpu_pct", "% of a core", None),
    (
        "tick_thread",
        "CPU per tick of the tick thread (kernel, the tick's Python, publishing, sleep and wake)",
        "tick_thread_per_tick_us",
        "us",
        None,
    ),
    ("latency_p50", "command-to-publish latency, median", "lat_median_ms", "ms", None),
    ("latency_p99", "command-to-publish latency, p99", "lat_p99_ms", "ms", None),
    ("exit_code", "exit code after SIGINT (largest)", "exit_code", "", None),
)


def rows(seconds: float = 10.0, pairs: int = PAIRS) -> list[Row]:
    """Medians over ``pairs`` alternating runs with recording off and on."""
    env = bench_env()
    paths = publish_paths(env)
    floor = floors()
    cross = cross_process_publish(env)
    _run_once(MODEL, None, 0.5, env)  # warm the JIT cache
    res: dict[str, list[dict[str, Any]]] = {"off": [], "on": []}
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_bench_node_") as tmp:
        for i in range(pairs):  # alternating, so that slow phases of the machine hit both
            res["off"].append(_run_once(MODEL, None, seconds, env, profile=drive))
            bag = str(Path(tmp) / f"bench{i}.mcap")
            res["on"].append(_run_once(MODEL, bag, seconds, env, profile=drive))
    out = [
        Row(
            "node.start",
            "start to the first `position` message (warm JIT cache)",
            _median(res["off"], "startup_s"),
            "s",
        )
    ]
    for key, runs in res.items():
        for rid, label, field, unit, target in PER_RUN:
            value = max(r[field] for r in runs) if field == "exit_code" else _median(runs, field)
            if rid == "cpu_tick" and key == "off":
                target = at_most(120.0, 29)
            out.append(Row(f"node.{key}.{rid}", f"recording {key}: {label}", value, unit, target))
    on = res["on"]
    recorder, writer = _median(on, "recorder_per_tick_us"), _median(on, "writer_per_tick_us")
    out.append(
        Row(
            "node.on.recorder_tick",
            "recording on: CPU per tick of the recorder thread",
            recorder,
            "us",
        )
    )
    out.append(
        Row(
            "node.on.writer_tick",
            "recording on: CPU per tick of the bag writer process",
            writer,
            "us",
        )
    )
    off_cpu, on_cpu = _median(res["off"], "cpu_per_tick_us"), _median(on, "cpu_per_tick_us")
    ratios = sorted(
        100 * (b["cpu_per_tick_us"] / a["cpu_per_tick_us"] - 1)
        for a, b in zip(res["off"], on, strict=True)
    )
    out += [
        Row(
            "node.recording_overhead",
            "CPU overhead of recording every topic (ratio of the medians)",
            100 * (on_cpu / off_cpu - 1),
            "%",
            at_most(10.0, 5),
        ),
        Row(
            "node.recording_share",
            "recorder thread and writer process over the median CPU per tick without recording",
            100 * (recorder + writer) / off_cpu,
            "%",
        ),
        Row(
            "node.recording_overhead.pairs",
            "CPU overhead of recording, per off/on pair: median",
            ratios[len(ratios) // 2],
            "%",
        ),
        Row("node.recording_overhead.smallest", "the same, smallest pair", ratios[0], "%"),
        Row("node.recording_overhead.largest", "the same, largest pair", ratios[-1], "%"),
        Row(
            "node.floor.wake",
            f"a thread that only sleeps to a {RATE:g} Hz schedule: CPU per wake",
            floor["wake"] * 1e6,
            "us",
        ),
        Row(
            "node.floor.kernel",
            "one tick's kernel call (the node's stepper, its substeps, U as in the runs): CPU",
            floor["kernel"] * 1e6,
            "us",
        ),
        Row(
            "node.floor.publish",
            f"publish a serialized Float64 at {RATE:g} Hz to a subscriber in another process: "
            "CPU per publish",
            cross * 1e6,
            "us",
        ),
        Row(
            "node.publish",
            "publish a serialized Float64 by `Publisher.publish` (one subscriber)",
            paths["publish"] * 1e6,
            "us",
        ),
        Row(
            "node.publish_raw",
            "the same by `Publisher.handle.publish_raw` (the node's path)",
            paths["handle"] * 1e6,
            "us",
        ),
    ]
    return out


WORKLOAD = Workload(
    name="node",
    title="`hdc_node` at 1 kHz",
    about=f"`hdc_node` in its own process (model `{MODEL}`, K = {K}, {RATE:g} Hz, "
    "`command_timeout` 0, driven by U = 0.4 sin(pi t) at 50 Hz), seen from a measuring process "
    "on the same machine: late ticks by "
    "arrival (a `position` message more than one period behind the schedule fitted to the "
    "median; includes delivery and the subscriber's own delays), by the `joint_states` stamp "
    "(the time the node started the tick) and by the node's own count (diagnostics); CPU per "
    "tick of the node process and, with recording, its bag writer process; the latency from "
    "a `valve_voltage` sent to the `applied_valve_voltage` carrying it. Medians over "
    f"{PAIRS} alternating runs of 10 s with recording off and on (a node's CPU varies by "
    "several percent between runs on a shared machine); the recording overhead is the ratio "
    "of the two medians. The floor rows measure in the measuring process what a tick cannot "
    "cost less than on this machine: a thread's sleep and wake at the tick rate, the first "
    "delivery of a tick to a subscriber in another process (it wakes that process) and the "
    "kernel call of one tick.",
    rows=rows,
)
