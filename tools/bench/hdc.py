"""Cylinder kernel speed: steps per second vs K, real-time factor per integrator, call cost.

The steps run under :data:`DRIVE`, the node workload's U(t), so that the piston moves over
most of its stroke as in the node runs (a held U drives it into an end stop within 0.1 s,
where a step is cheaper). Each figure is the best of several short timed runs after a
warm-up call (the machine may be shared; the best run is the least disturbed one).
"""

from __future__ import annotations

import time

from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Stepper
from fuzzy_hdc_ros.solver.signals import parse
from tools.bench.registry import Row, Workload, at_most

LEVELS = (3, 11, 21, 101)

#: documented step of each integrator (docs/HDC.md)
DOC_DT = {"explicit": 1e-5, "semi-implicit": 1e-5}
#: U(t) = 0.4 sin(pi t), :func:`tools.bench.node.drive` as an input profile
DRIVE = "sine:0.4,0.5"


def _stepper(method: str, k: int, dt: float) -> Stepper:
    return make_stepper("hdc", k, "floor", dt, method)


def _call_time(n_steps: int, calls: int = 2000, repeats: int = 7) -> float:
    """Seconds per ``advance_held(n_steps)`` call, the fastest of ``repeats`` timings."""
    st = _stepper("semi-implicit", 11, 1e-5)
    st.advance_held(n_steps, [0.3, 0.0])
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            st.advance_held(n_steps, [0.3, 0.0])
        best = min(best, (time.perf_counter() - t) / calls)
    return best


def _steps_per_second(st: Stepper, n: int, repeats: int) -> float:
    drive = [parse(DRIVE)]
    st.advance(1000, drive)  # warm-up (compilation, caches)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        err = st.advance(n, drive)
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
    one, two = _call_time(1), _call_time(2)
    out.append(
        Row(
            "hdc.call.fixed",
            "fixed cost of one kernel call (`advance_held`: one-step call minus one step, "
            "semi-implicit, K = 11)",
            max(2.0 * one - two, 0.0) * 1e6,
            "us per call",
            at_most(5.0, 29),
        )
    )
    return out


WORKLOAD = Workload(
    name="hdc",
    title="Cylinder: the fuzzy Euler kernel",
    about="The cylinder (`hdc`, default parameters, rule `floor`, mid-stroke start): steps "
    f"per second of `Stepper.advance` under U(t) = 0.4 sin(pi t) (`{DRIVE}`, the node "
    "workload's input: the piston moves over most of its stroke) per integrator and K, the "
    "real-time factor at the documented step, and the fixed cost of one kernel call "
    "(`advance_held`, U = 0.3: the Python around the kernel and its entry, as a node tick "
    "pays it: a one-step call less one step), each the fastest of several runs after a "
    "warm-up.",
    rows=rows,
)
