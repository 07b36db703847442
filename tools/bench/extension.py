"""The attainable set (``solution: extension``): the crisp ensemble's speed and the node live.

Speed: the uncertain cylinder (``config/hdc_uncertain.yaml``: five fuzzy parameters, 2^7
cut-box vertices per level with the two signum picks) at K = 11 with one point on every box
edge (4928 samples), at the samples' step 1e-4 s (1 % of every state's range against the
stiff reference): sample-steps per second of ``advance_held`` (the fastest of several timed
calls of 10 ticks, after a warm-up) on one thread, in CPU time of that thread, and on every
core; trajectory-seconds per CPU second = sample-steps per CPU second x dt.

Live: ``hdc_node --params-file config/hdc_uncertain.yaml -p rate_hz:=1000.0`` with recording,
driven by U = 0.4 sin(pi t) at 50 Hz and seen from another process (the node workload's
harness): ticks per second received, late ticks by the node's own count and by arrival, the
samples and the error estimate it reports at the end. The live run is repeated; the late
ticks are the median run's, with the worst run and the host's steal of CPU time beside them
(late ticks on a virtual machine follow the steal).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.resources import share_file
from fuzzy_hdc_ros.solver.ensemble import default_threads
from fuzzy_hdc_ros.solver.factory import make_stepper
from tools.bench.registry import Row, Workload, at_least, at_most

K, EDGE, TICK_STEPS = 11, 1, 10
CONFIG = "config/hdc_uncertain.yaml"
LIVE_SECONDS = 20.0
#: live runs (the rows are the median run's, and the worst run's late ticks)
LIVE_RUNS = 3


def _rate(threads: int, calls: int = 20, repeats: int = 12) -> tuple[float, float, int, float]:
    """(sample-steps per wall second, per CPU second of this thread, samples, dt)."""
    params = read_params_file(share_file(CONFIG)).params
    st = make_stepper("hdc", K, params=params, solution="extension", edge_points=EDGE,
                      threads=threads)  # fmt: skip
    st.advance_held(TICK_STEPS, [0.3, 0.0])
    best, best_cpu = math.inf, math.inf
    for r in range(repeats):
        u = [0.3 if r % 2 else -0.3, 0.0]
        t, c = time.perf_counter(), time.thread_time()
        for _ in range(calls):
            if st.advance_held(TICK_STEPS, u) is not None:
                raise RuntimeError("benchmark run diverged")
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.thread_time() - c)
    st.close()
    work = st.design.size * TICK_STEPS * calls
    return work / best, work / max(best_cpu, 1e-9), st.design.size, st.dt


def _live() -> dict:
    from tools.bench.node import _run_once, bench_env, drive

    with tempfile.TemporaryDirectory() as d:
        return _run_once("hdc", str(Path(d) / "run.mcap"), LIVE_SECONDS, bench_env(),
                         ("--params-file", str(share_file(CONFIG))),
                         diag_keys=("extension_samples", "extension_error_share_position",
                                    "extension_error_share_velocity",
                                    "extension_real_time"),
                         profile=drive)  # fmt: skip


def rows() -> list[Row]:
    cores = default_threads()
    one, one_cpu, size, dt = _rate(1)
    many, _, _, _ = _rate(cores)
    tag = f"K = {K}, {EDGE} point per box edge ({size} samples), dt = {dt:g} s"
    out = [
        Row("extension.rate.1", f"{tag}, 1 thread", one / 1e6, "M sample-steps/s"),
        Row("extension.cpu.1", f"{tag}, 1 thread, per CPU second of its thread",
            one_cpu / 1e6, "M sample-steps/CPU s"),
        Row("extension.trajectory.1", f"{tag}: trajectory-seconds per CPU second, 1 thread",
            one_cpu * dt, "traj s/CPU s", at_least(3000, 24)),
        Row("extension.rate.all", f"{tag}, {cores} threads", many / 1e6, "M sample-steps/s"),
        Row("extension.trajectory.all", f"{tag}: trajectory-seconds per wall second, "
            f"{cores} threads", many * dt, "traj s/s",
            at_least(1.7 * 3000, 24) if cores == 2 else None),
        Row("extension.speedup", f"{cores} threads over 1 thread", many / one, "x"),
    ]  # fmt: skip
    runs = sorted((_live() for _ in range(LIVE_RUNS)), key=lambda r: r["node_late_pct"])
    live = runs[len(runs) // 2]
    cmd = (f"hdc_node --ros-args --params-file {CONFIG} -p rate_hz:=1000.0 -p record_path:=... "
           f"(U = 0.4 sin(pi t), {LIVE_SECONDS:g} s, median of {LIVE_RUNS} runs: "
           "tools/bench/extension.py)")  # fmt: skip
    out += [
        Row("extension.node.rate", "the node with the uncertain config at 1 kHz, recording: "
            "ticks per second received", live["rate"], "Hz", at_least(990, 24), cmd),
        Row("extension.node.late", "late ticks counted by the node, the median run",
            live["node_late_pct"], "%", at_most(1.0, 24), cmd),
        Row("extension.node.late_worst", "the same, the worst run", runs[-1]["node_late_pct"],
            "%", None, cmd),
        Row("extension.node.steal", "CPU time the host took from this machine during the "
            "median run (steal)", live["steal_pct"], "%", None, cmd),
        Row("extension.node.late_arrival", "late ticks seen by a subscriber, by arrival",
            live["late_pct"], "%", None, cmd),
        Row("extension.node.samples", "samples at the end (the vertices and what the live "
            "refinement added)", live.get("extension_samples", math.nan), "", None, cmd),
        Row("extension.node.error_position", "error estimate of the position, relative to its "
            "largest support width", 100 * live.get("extension_error_share_position", math.nan),
            "%", None, cmd),
        Row("extension.node.cpu", "CPU of node and writer per tick", live["cpu_per_tick_us"],
            "us per tick", None, cmd),
    ]  # fmt: skip
    return out


WORKLOAD = Workload(
    name="extension",
    title="The attainable set (`solution: extension`)",
    about=__doc__.split("\n\n", 1)[1].replace("\n", " "),
    rows=rows,
)
