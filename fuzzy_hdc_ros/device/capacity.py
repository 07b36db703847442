"""Whether this machine runs the attainable set in real time: what a configuration needs and
what a short calibration run gives, and the remedies when it falls short.

The attainable set costs ``samples x substeps`` crisp sample-steps per tick, so
``samples x substeps x rate_hz`` per second of real time. :func:`measure` runs a throwaway
stepper of the configuration for about :data:`CALIBRATION_S` and compares, at the median
call: a call the OS interrupted (another process at start, a page fault) says nothing about
what the machine does per tick. The device keeps
the result (its diagnostics carry it) and the node logs :meth:`Capacity.advice` once at
start when the need exceeds :data:`HEADROOM` of what was measured.

With ``extension_threads: 0`` (automatic) the calibration runs on one thread first and the
device keeps one thread when that keeps real time: the other cores stay free for the node's
own tick, the recorder's writer process and the live refinement's catch-up, which would
otherwise compete with the sample threads for the same cores. Only when one thread falls
short does it measure, and use, every core.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, replace
from typing import Any

from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.solver import sampling

#: the need may use at most this share of the measured rate (the rest: the node's own work
#: per tick, publishing, recording, the other processes)
HEADROOM = 0.7
#: the calibration run lasts about this long (s of wall time), in whole ticks
CALIBRATION_S = 0.15
#: and at most this many ticks
MAX_CALIBRATION_TICKS = 200


@dataclass(frozen=True)
class Capacity:
    """``needed``: sample-steps per second of real time for ``samples`` (the design and the
    most the live refinement adds); ``measured``: what the calibration run of the design
    achieved per second of wall time on ``threads`` threads (at its median call)."""

    samples: int
    substeps: int
    rate_hz: float
    threads: int
    measured: float
    alternatives: tuple[tuple[str, int], ...] = ()

    @property
    def needed(self) -> float:
        return self.samples * self.substeps * self.rate_hz

    @property
    def real_time(self) -> bool:
        return self.needed <= HEADROOM * self.measured

    def summary(self) -> str:
        m = 1e6
        return (
            f"the attainable set needs {self.needed / m:.3g} M sample-steps/s "
            f"({self.samples} samples x {self.substeps} steps x {self.rate_hz:g} Hz); "
            f"this machine ran {self.measured / m:.3g} M/s on {self.threads} thread(s)"
        )

    def advice(self) -> str:
        """One line: the summary and, when it cannot keep real time, the remedies."""
        if self.real_time:
            return self.summary() + ": real time"
        factor = max(0.01, round(HEADROOM * self.measured / self.needed, 2))
        fits = [f"{name} ({n} samples)" for name, n in self.alternatives
                if n * self.substeps * self.rate_hz <= HEADROOM * self.measured]  # fmt: skip
        smaller = f", or fewer samples: {'; '.join(fits)}" if fits else ""
        return (
            f"{self.summary()}: it cannot keep real time. Run on the device's own clock "
            f"(publish_clock:=true real_time_factor:={factor:g}){smaller}, or a lower rate_hz"
        )


def _alternatives(cfg: Any, stepper: Any) -> tuple[tuple[str, int], ...]:
    """Smaller designs of the same configuration: (parameter setting, samples)."""
    des = stepper.design
    m = des.picks.shape[1]
    out = []
    edge = int(cfg.values.get("extension_edge_points", 1))
    if edge > 0 or int(cfg.values.get("extension_samples", 0)) > 0:
        out.append(("extension_edge_points:=0 extension_samples:=0", des.count(sampling.VERTEX)))
    for k in (6, 3):
        if k < cfg.k:
            size = sampling.design(stepper.trapezoids, m, alpha_levels(k), 0, 0, edge).size
            out.append((f"alpha_levels:={k}", size))
    return tuple(out)


def default_threads() -> int:
    """The attainable set's thread count on every core (its engine imports here: a gH start
    loads none of it)."""
    from fuzzy_hdc_ros.solver.ensemble import default_threads as every_core

    return every_core()


def measure(cfg: Any) -> Capacity | None:
    """The capacity for ``cfg`` (a :class:`~.config.Config`); None for the gH solution.
    Its ``threads`` are those the device should run: ``extension_threads``, or with 0 one
    thread when that keeps real time, else every core."""
    if not cfg.extension:
        return None
    chosen = int(cfg.values.get("extension_threads", 0))
    if chosen > 0 or default_threads() == 1:
        return _calibrate(cfg, chosen or 1)
    one = _calibrate(cfg, 1)
    return one if one.real_time else _calibrate(cfg, default_threads())


def _calibrate(cfg: Any, threads: int) -> Capacity:
    """A short run of ``cfg``'s design on ``threads`` threads."""
    st = cfg.make_stepper(refine=False, threads=threads)
    grows = int(cfg.values.get("extension_refine_samples", 0))  # the live refinement's most
    try:
        held = [0.0] * len(cfg.model.inputs)
        st.advance_held(cfg.substeps, held)  # the first call: threads and caches warm up
        calls: list[float] = []
        t0 = time.perf_counter()
        while len(calls) < MAX_CALIBRATION_TICKS and time.perf_counter() - t0 < CALIBRATION_S:
            t = time.perf_counter()
            st.advance_held(cfg.substeps, held)
            calls.append(time.perf_counter() - t)
        per_call = max(statistics.median(calls), 1e-9)
        cap = Capacity(st.design.size + grows, cfg.substeps, 1.0 / cfg.period, st.n_threads,
                       st.design.size * cfg.substeps / per_call)  # fmt: skip
        return replace(cap, alternatives=_alternatives(cfg, st))
    finally:
        st.close()
