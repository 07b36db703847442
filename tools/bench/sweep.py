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
settings instead of the sweep's (``LOCAL_CLUSTER_CONFIG``), for comparison.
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
from tools.bench.registry import Row, Target, Workload, at_least, at_most

WORKERS = 2
#: rounds of the whole sweep, each run four ways one after the other (one sweep of all
#: scenarios per way: the fixed cost of a sweep, its store checks and table, is paid once)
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


def rows() -> list[Row]:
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
    runs = n * ROUNDS
    rate_seq, rate_dask = runs / t_seq, runs / t_dask
    what = f"{n} dry-friction scenarios (150k steps, K = 11)"
    return [
        Row("sweep.sequential", f"{what}, sequential", rate_seq, "scenarios/s"),
        Row(
            "sweep.cluster",
            f"the same on a local cluster of {WORKERS} workers",
            rate_dask,
            "scenarios/s",
        ),
        Row(
            "sweep.cluster.speedup",
            "the cluster over sequential",
            rate_dask / rate_seq,
            "x",
            at_least(1.7, 15),
        ),
        Row(
            "sweep.cluster.single",
            "the cluster, one scenario per task",
            runs / t_single,
            "scenarios/s",
        ),
        Row(
            "sweep.pool",
            f"the same scenarios in {WORKERS} plain processes (no Dask, no "
            "store): the machine's ceiling meanwhile",
            runs / t_pool,
            "scenarios/s",
        ),
        Row(
            "sweep.same_tables",
            "tables of the cluster runs equal the sequential one (wall time aside)",
            "yes" if same else "no",
            "",
            Target("==", "yes", 15),
        ),
        Row(
            "sweep.cluster.start",
            f"local cluster start-up ({WORKERS} workers, kernels loaded)",
            t_start,
            "s",
        ),
        Row(
            "sweep.overhead",
            f"cluster time per near-empty scenario ({n_empty} scenarios)",
            1e3 * t_dask_empty / n_empty,
            "ms",
            at_most(10.0, 15),
        ),
        Row(
            "sweep.overhead.single",
            "the same, one scenario per task",
            1e3 * t_single_empty / n_empty,
            "ms",
        ),
        Row(
            "sweep.overhead.sequential",
            "the same in this process",
            1e3 * t_seq_empty / n_empty,
            "ms",
        ),
        Row(
            "sweep.idle_cpu",
            f"idle cluster's CPU time (this process and {WORKERS} workers)",
            1e3 * idle,
            "ms/s",
        ),
        Row(
            "sweep.dask_defaults.overhead",
            "with Dask's default settings: near-empty scenario, one per task",
            1e3 * t_plain_empty / n_empty,
            "ms",
        ),
        Row(
            "sweep.dask_defaults.idle_cpu",
            "with Dask's default settings: idle cluster's CPU time",
            1e3 * idle_plain,
            "ms/s",
        ),
    ]


WORKLOAD = Workload(
    name="sweep",
    title="Sweeps on Dask",
    about="A 200-scenario dry-friction sweep (5 rules x 5 eps x 8 delta, T = 15 s at "
    "dt = 1e-4 s, K = 11) run "
    f"{ROUNDS} times four ways one after the other: in this process, on a local Dask "
    f"cluster of {WORKERS} workers (scenarios batched, and one per task) and in "
    f"{WORKERS} plain processes (the machine's own ceiling at that moment); ratios are of "
    "the summed times. Then the cluster's cost per scenario (200 scenarios that build a "
    "stepper and integrate nothing), its idle CPU, and the same two with Dask's default "
    "settings instead of the sweep's.",
    rows=rows,
)
