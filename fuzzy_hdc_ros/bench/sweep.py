"""Sweep throughput: a 200-scenario dry-friction sweep in this process (the same code path
without Dask) and on a 2-worker local Dask cluster; the cluster's overhead per scenario.

Each run computes everything (a fresh store). The kernels are loaded before the clock
starts everywhere (in this process by one warm-up scenario, on the workers by the sweep's
worker plugin), and the cluster's start-up is a row of its own.

The machine is shared, and what else runs on it changes within seconds. So the
200-scenario sweep runs ROUNDS times, and each round runs it four ways one after the
other: in this process (``run_sweep(..., sequential=True)``), on the cluster (``run_sweep(...,
client=...)``, scenarios batched), on the cluster with one scenario per task
(``max_batch=1``), and in a pool of 2 plain processes (``ProcessPoolExecutor.map`` of the
scenario function, results returned, no store): the machine's own ceiling for two processes
at that moment. Ratios are of the summed times. The overhead per scenario: the cluster's
wall time for 200 near-empty scenarios (t_end = 0: the stepper is built, nothing is
integrated, the result is stored), divided by 200, batched and one per task, beside the
same in this process. Then the CPU time the idle cluster's processes (this one, with the
scheduler, and the workers) take per second of doing nothing, over 3 s. Last, the same
two measures (one scenario per task) on a second local cluster with Dask's default
settings instead of the sweep's (``LOCAL_CLUSTER_CONFIG``): the cluster as it was before
either change.
"""

from __future__ import annotations

import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from fuzzy_hdc_ros.offline.sweep import spec
from fuzzy_hdc_ros.offline.sweep.keys import normalize
from fuzzy_hdc_ros.offline.sweep.run import dask_client, run_sweep
from fuzzy_hdc_ros.offline.sweep.scenario import run as run_one
from fuzzy_hdc_ros.offline.sweep.table import same_table

WORKERS = 2
#: rounds of the whole sweep, each run four ways one after the other (until 2026-12-22: 4
#: blocks of 50 scenarios, each a sweep of its own, which charged the fixed cost of a sweep,
#: its store checks and table, four times; docs/SWEEPS.md, Speed)
ROUNDS = 2
IDLE_S = 3.0
#: 5 rules x 5 eps x 8 delta = 200 runs of the paper's experiment to T = 15 s at
#: dt = 1e-4 s: 150 000 steps each at K = 11
SWEEP = {
    "base": {"model": "dry_friction", "K": 11, "dt": 1e-4, "t_end": 15.0, "sample_period": 0.01},
    "axes": {
        "choice": ["hukuhara", "core_growth", "certain", "floor", "friction"],
        "params.eps": {"start": 1e-5, "stop": 1e-1, "factor": 10},
        "params.delta": {"start": 0.125, "stop": 1.0, "step": 0.125},
    },
}
#: 200 scenarios without a step: what is left is the cost of a task
EMPTY = {
    "base": {"model": "dry_friction", "K": 11, "t_end": 0.0},
    "axes": {"params.mu": {"start": 1, "stop": 200, "step": 1}},
}


def _warm(_: object = None) -> None:
    run_one(normalize(SWEEP["base"] | {"t_end": 0.01}))
    time.sleep(0.5)  # in a pool: each process takes one


def _sweep(sweep, root: Path, name: str, **kw) -> tuple[float, object]:
    t = time.perf_counter()
    res = run_sweep(sweep, root / name, progress=False, **kw)
    elapsed = time.perf_counter() - t
    if len(res.computed) != len(sweep.scenarios) or res.lost:
        raise RuntimeError(f"bench sweep {name}: not every scenario was computed")
    return elapsed, res


def _cpu_seconds(processes) -> float:
    total = 0.0
    for p in processes:
        t = p.cpu_times()
        total += t.user + t.system
    return total


def _idle_cpu(client) -> float:
    """CPU seconds per second that this process and the cluster's workers take idle."""
    import psutil

    procs = [psutil.Process(), *(psutil.Process(pid) for pid in client.run(os.getpid).values())]
    time.sleep(0.5)
    c, t = _cpu_seconds(procs), time.perf_counter()
    time.sleep(IDLE_S)
    return (_cpu_seconds(procs) - c) / (time.perf_counter() - t)


def run() -> list[dict]:
    load0 = os.getloadavg()[0]
    work = spec.parse(SWEEP, "bench")
    empty = spec.parse(EMPTY, "bench_empty")
    n, n_empty = len(work.scenarios), len(empty.scenarios)
    _warm()
    t_seq = t_dask = t_single = t_pool = 0.0
    same = True
    with (
        tempfile.TemporaryDirectory(prefix="fuzzy_hdc_sweep_bench_") as tmp,
        ProcessPoolExecutor(WORKERS, mp_context=get_context("spawn")) as pool,
    ):
        root = Path(tmp)
        list(pool.map(_warm, range(WORKERS)))
        t = time.perf_counter()
        with dask_client(workers=WORKERS, models=["dry_friction"]) as client:
            t_start = time.perf_counter() - t
            for i in range(ROUNDS):
                dt, seq = _sweep(work, root, f"seq{i}", sequential=True)
                t_seq += dt
                dt, par = _sweep(work, root, f"dask{i}", client=client)
                t_dask += dt
                same = same and same_table(seq.table, par.table)
                dt, one = _sweep(work, root, f"single{i}", client=client, max_batch=1)
                t_single += dt
                same = same and same_table(seq.table, one.table)
                t = time.perf_counter()
                list(pool.map(run_one, work.scenarios))
                t_pool += time.perf_counter() - t
            t_seq_empty, _ = _sweep(empty, root, "seq_empty", sequential=True)
            t_dask_empty, _ = _sweep(empty, root, "dask_empty", client=client)
            t_single_empty, _ = _sweep(empty, root, "single_empty", client=client, max_batch=1)
            idle = _idle_cpu(client)
        with dask_client(workers=WORKERS, models=["dry_friction"], local_config={}) as client:
            t_plain_empty, _ = _sweep(empty, root, "plain_empty", client=client, max_batch=1)
            idle_plain = _idle_cpu(client)
    load1 = os.getloadavg()[0]
    runs = n * ROUNDS
    rate_seq, rate_dask = runs / t_seq, runs / t_dask
    return [
        {
            "benchmark": f"{n} dry-friction scenarios (150k steps, K=11), sequential",
            "value": round(rate_seq, 2),
            "unit": "scenarios/s",
        },
        {
            "benchmark": f"same, local cluster, {WORKERS} workers",
            "value": round(rate_dask, 2),
            "unit": "scenarios/s",
            "ratio": f"{rate_dask / rate_seq:.2f} x sequential (target 1.7)",
        },
        {
            "benchmark": f"same, local cluster, {WORKERS} workers, one scenario per task",
            "value": round(runs / t_single, 2),
            "unit": "scenarios/s",
            "ratio": f"{t_seq / t_single:.2f} x sequential",
        },
        {
            "benchmark": f"same scenarios in {WORKERS} plain processes (no Dask, no store)",
            "value": round(runs / t_pool, 2),
            "unit": "scenarios/s",
            "ratio": f"{t_seq / t_pool:.2f} x sequential: the machine's ceiling meanwhile",
        },
        {
            "benchmark": "tables of the cluster runs equal the sequential one (wall time aside)",
            "value": "yes" if same else "NO",
        },
        {
            "benchmark": f"local cluster start-up ({WORKERS} workers, kernels loaded)",
            "value": round(t_start, 2),
            "unit": "s",
        },
        {
            "benchmark": f"cluster time per near-empty scenario ({n_empty} scenarios)",
            "value": round(1e3 * t_dask_empty / n_empty, 2),
            "unit": "ms",
            "ratio": f"in-process: {1e3 * t_seq_empty / n_empty:.2f} ms (target < 10 ms)",
        },
        {
            "benchmark": "same, one scenario per task",
            "value": round(1e3 * t_single_empty / n_empty, 2),
            "unit": "ms",
        },
        {
            "benchmark": f"idle cluster's CPU time (this process and {WORKERS} workers)",
            "value": round(1e3 * idle, 1),
            "unit": "ms/s",
        },
        {
            "benchmark": "Dask's default settings: near-empty scenario, one per task",
            "value": round(1e3 * t_plain_empty / n_empty, 2),
            "unit": "ms",
        },
        {
            "benchmark": "Dask's default settings: idle cluster's CPU time",
            "value": round(1e3 * idle_plain, 1),
            "unit": "ms/s",
        },
        {
            "benchmark": f"machine load (1-min load average, {os.cpu_count()} cores), start / end",
            "value": f"{load0:.1f} / {load1:.1f}",
        },
    ]
