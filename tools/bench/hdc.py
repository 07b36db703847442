"""Cylinder kernel speed: steps per second vs K, real-time factor per integrator, call cost.

Each figure is the best of several short timed runs after a warm-up call (the machine may
be shared; the best run is the least disturbed one).
"""

from __future__ import annotations

import time

from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Stepper
from tools.bench.registry import Row, Workload

LEVELS = (3, 11, 21, 101)

#: documented step of each integrator (docs/HDC.md)
DOC_DT = {"explicit": 1e-5, "semi-implicit": 1e-5}


def _stepper(method: str, k: int, dt: float) -> Stepper:
    return make_stepper("hdc", k, "floor", dt, method)


def _call_overhead(fast: bool, calls: int = 2000, repeats: int = 5) -> float:
    """Seconds per ``advance_held(1)`` call (one step: the Python around the kernel)."""
    st = _stepper("semi-implicit", 11, 1e-5)
    if not fast:
        st._fast = None  # the public path: the numba dispatcher types every argument
    st.advance_held(1, [0.3, 0.0])
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            st.advance_held(1, [0.3, 0.0])
        best = min(best, (time.perf_counter() - t) / calls)
    return best


def _steps_per_second(st: Stepper, n: int, repeats: int) -> float:
    st.advance_held(1000, [0.3, 0.0])  # warm-up (compilation, caches)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        err = st.advance_held(n, [0.3, 0.0])
        best = min(best, time.perf_counter() - t)
        if err is not None:
            raise RuntimeError(f"benchmark run diverged: {err}")
    return n / best


def rows() -> list[Row]:
    out: list[Row] = []
    for method in ("explicit", "semi-implicit"):
        for k in LEVELS:
            n = max(2000, 400_000 // k)
            sps = _steps_per_second(_stepper(method, k, 1e-5), n, 10)
            out.append(Row(f"hdc.{method}.k{k}", f"{method}, K = {k}", sps / 1e6, "M steps/s"))
    for method, dt in DOC_DT.items():
        sps = _steps_per_second(_stepper(method, 11, dt), 40_000, 10)
        out.append(
            Row(
                f"hdc.{method}.k11.realtime",
                f"{method}, K = 11: real-time factor at dt = {dt:g} s",
                sps * dt,
                "model s / wall s",
            )
        )
    dispatcher, entry = _call_overhead(False), _call_overhead(True)
    out.append(
        Row(
            "hdc.call.dispatcher",
            "one-step call through the numba dispatcher",
            dispatcher * 1e6,
            "us per call",
        )
    )
    out.append(
        Row(
            "hdc.call.entry",
            "one-step call through the direct entry point (`solver/numba_internals.py`)",
            entry * 1e6,
            "us per call",
        )
    )
    return out


WORKLOAD = Workload(
    name="hdc",
    title="Cylinder: the fuzzy Euler kernel",
    about="The cylinder (`hdc`, default parameters, rule `floor`, mid-stroke start, U = 0.3 "
    "held): steps per second of `Stepper.advance_held` per integrator and K, the real-time "
    "factor at the documented step, and the cost of one call of one step (the Python around "
    "the kernel, as a node tick pays it), each the fastest of several runs after a warm-up.",
    rows=rows,
)
