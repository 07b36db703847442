"""Dry-friction kernel speed: steps/s for several K beside a crisp Euler baseline."""

from __future__ import annotations

import math
import time

from numba import njit

from tools.bench.registry import Row, Workload, at_least

STEPS = 2_000_000
LEVELS = (3, 11, 21, 101)
#: fuzzy a and mu (the rows above run the paper's crisp values, which the model's rhs
#: takes a shorter loop for)
FUZZY = {"a": [0.9, 1.0, 1.0, 1.1], "mu": [0.36, 0.4, 0.4, 0.44]}


@njit(cache=True)
def crisp_euler(n: int, h: float) -> float:
    """Baseline: crisp explicit Euler of the same equation (sign of v, u = sin t)."""
    y, v = 0.0, 1.0
    for k in range(n):
        s = 1.0 if v > 0 else -1.0
        acc = math.sin(k * h) - v - 0.4 * s - y
        y, v = y + h * v, v + h * acc
    return y


def best_of(make, repeat: int = 3) -> float:
    """Seconds of the fastest of ``repeat`` runs made by ``make`` (the least disturbed)."""
    return best_alternating((make,), repeat)[0]


def best_alternating(makes, repeat: int = 5) -> list[float]:
    """Seconds of the fastest run of each of ``makes``, run in turn ``repeat`` times: a
    ratio of two of them is taken over the same stretch of the machine's varying speed.
    Each ``make()`` returns a fresh run (untimed), so that every repetition does the same
    work: a stepper that went on would time later stretches of the trajectory."""
    best = [math.inf] * len(makes)
    for _ in range(repeat):
        for i, make in enumerate(makes):
            run = make()
            t = time.perf_counter()
            run()
            best[i] = min(best[i], time.perf_counter() - t)
    return best


def rows() -> list[Row]:
    from fuzzy_hdc_ros.solver.factory import make_stepper
    from fuzzy_hdc_ros.solver.signals import parse

    u = [parse("sin")]

    def fuzzy(k: int, params: dict | None = None):
        def make():
            st = make_stepper("dry_friction", k, "friction", 1e-5, params=params)
            st.advance(10, u)  # loads the kernel
            return lambda: st.advance(STEPS, u)

        return make

    def crisp():
        return lambda: crisp_euler(STEPS, 1e-5)

    crisp_euler(10, 1e-5)
    # the baseline and K = 11 (the ratio's two runs) alternate
    t_base, t_k11 = best_alternating((crisp, fuzzy(11)), repeat=9)
    out = [
        Row(
            "dry_friction.crisp",
            "crisp Euler of the same equation (baseline)",
            STEPS / t_base / 1e6,
            "M steps/s",
        )
    ]
    for k in LEVELS:
        t = t_k11 if k == 11 else best_of(fuzzy(k))
        out.append(
            Row(
                f"dry_friction.k{k}",
                f"fuzzy Euler, K = {k}, rule friction",
                STEPS / t / 1e6,
                "M steps/s",
            )
        )
        if k == 11:
            out.append(
                Row(
                    "dry_friction.k11.ratio",
                    "K = 11 over the crisp baseline",
                    t_base / t_k11,
                    "",
                    at_least(0.15, 29),
                )
            )
    t_fuzzy, t_crisp = best_alternating((fuzzy(11, FUZZY), crisp), repeat=5)
    out.append(
        Row(
            "dry_friction.k11.fuzzy_params.ratio",
            "K = 11 with fuzzy a and mu (+-10 %) over the crisp baseline",
            t_crisp / t_fuzzy,
            "",
        )
    )
    return out


WORKLOAD = Workload(
    name="dry_friction",
    title="Dry friction: the fuzzy Euler kernel",
    about="The paper's equation (2) at dt = 1e-5 s, u = sin t, rule `friction`, the paper's "
    "crisp a and mu and crisp initial values (the model's defaults): steps per second of "
    "`Stepper.advance` for several K (the fastest of three runs of 2 million steps, each "
    "from the initial state after a warm-up), beside a crisp explicit Euler of the same "
    "equation compiled by numba in the same process; and K = 11 with fuzzy a and mu, for "
    "which the model's rhs runs its general loop. Each ratio's two runs alternate (nine "
    "times for the paper's model, five with fuzzy a and mu) and the fastest of each is "
    "taken.",
    rows=rows,
)
