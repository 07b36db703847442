"""The extension method (attainable set): crisp sample-steps per second, one core and all.

The uncertain cylinder (``config/hdc_uncertain.yaml``, five fuzzy parameters, so 2^7 box
vertices per level with the two signum picks) at K = 11 with N = 256 Sobol samples per
level; each figure is the best of several timed ``advance_held`` calls after a warm-up,
threads = 1 and threads = every core, in the same process. The real-time factor for a node
ticking at dt = 1e-5 s follows from the rate and the number of samples. Beside it, the gH
solution's node tick (K = 11, 100 steps of dt = 1e-5 s, the crisp cylinder) in CPU time of
its thread: what one 1 kHz cylinder costs a core.
"""

from __future__ import annotations

import time

from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.resources import share_file
from fuzzy_hdc_ros.solver.extension import default_threads
from fuzzy_hdc_ros.solver.factory import make_stepper
from tools.bench.registry import Row, Workload, at_least

K, N, DT = 11, 256, 1e-5


def _rate(threads: int, n: int, steps: int = 200, repeats: int = 10) -> tuple[float, int, float]:
    """(sample-steps per wall second, samples, sample-steps per CPU second of this thread):
    the CPU figure is the kernel's own speed when it runs in this thread (threads = 1) and
    is less sensitive to other processes on the machine."""
    params = read_params_file(share_file("config/hdc_uncertain.yaml")).params
    st = make_stepper("hdc", K, dt=DT, params=params, solution="extension", samples=n,
                      threads=threads)  # fmt: skip
    st.advance_held(20, [0.3, 0.0])
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        err = st.advance_held(steps, [0.3, 0.0])
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.thread_time() - c)
        if err is not None:
            raise RuntimeError(f"benchmark run diverged: {err}")
    st.close()
    work = st.design.size * steps
    return work / best, st.design.size, work / max(best_cpu, 1e-9)


def _gh_tick(ticks: int = 200, repeats: int = 5) -> float:
    """Seconds of thread CPU per gH node tick (best of ``repeats`` runs of ``ticks`` ticks)."""
    st = make_stepper("hdc", K, dt=DT)
    st.advance_held(100, [0.3, 0.0])
    best = float("inf")
    for _ in range(repeats):
        c = time.thread_time()
        for _ in range(ticks):
            st.advance_held(100, [0.3, 0.0])
        best = min(best, (time.thread_time() - c) / ticks)
    return best


def rows() -> list[Row]:
    cores = default_threads()
    one, size, one_cpu = _rate(1, N)
    many, _, _ = _rate(cores, N)
    tag = f"K = {K}, N = {N} ({size} samples)"
    out = [
        Row("extension.rate.1", f"{tag}, 1 thread", one / 1e6, "M sample-steps/s"),
        Row("extension.cpu.1", f"{tag}, 1 thread, per CPU second of its thread",
            one_cpu / 1e6, "M sample-steps/CPU s"),
        Row("extension.trajectory.1", f"{tag}, 1 thread: trajectory-seconds per CPU second "
            f"(sample-steps x dt = {DT:g} s)", one_cpu * DT, "traj s/CPU s",
            at_least(3000, 24)),
        Row("extension.rate.all", f"{tag}, {cores} threads", many / 1e6,
            "M sample-steps/s"),
        Row("extension.speedup", f"{cores} threads over 1 thread", many / one, "x",
            at_least(1.7, 24) if cores == 2 else None),
    ]  # fmt: skip
    for n in (0, 64, N):
        rate, s = _rate(cores, n)[:2] if n != N else (many, size)
        out.append(
            Row(
                f"extension.realtime.n{n}",
                f"real-time factor at dt = {DT:g} s, N = {n} ({s} samples), {cores} threads",
                rate / s * DT,
                "model s / wall s",
            )
        )
    out.append(
        Row(
            "extension.gh_tick",
            f"gH solution, K = {K}: one node tick (100 steps of dt = {DT:g} s), CPU of its thread",
            _gh_tick() * 1e6,
            "us per tick",
        )
    )
    return out


WORKLOAD = Workload(
    name="extension",
    title="The attainable set (`solution: extension`)",
    about="The uncertain cylinder (`config/hdc_uncertain.yaml`: five fuzzy parameters, so "
    "2^7 cut-box vertices per level with the two signum picks) at K = 11 with N = 256 Sobol "
    "samples per level: crisp sample-steps per second of `advance_held` (fastest of ten "
    "timed calls after a warm-up) with one thread and with every core, in the same process; "
    "the real-time factor a node ticking at dt = 1e-5 s would get; beside it the gH "
    "solution's node tick in CPU time of its thread.",
    rows=rows,
)
