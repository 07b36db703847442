"""An ensemble of crisp trajectories of one model, advanced together (the attainable set).

Holds the samples of a :class:`~.sampling.Design` as a structure of arrays (states ``(n, S)``,
per-sample parameter rows, the model's shared constants), turns the inputs of a run into the
per-step crisp inputs (the command through the model's input dynamics, such as the valve
spool, which every sample shares), and runs the compiled step of
:mod:`.ensemble_kernels` over the samples, split into contiguous ranges on ``threads``
threads where the call is large enough to pay for them. Returns per output time the nested
envelope of all samples, that of the half design, and which sample holds each bound.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit, types

from fuzzy_hdc_ros.host import usable_cores
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.models.signatures import (
    INPUT_DYNAMICS_T,
    MATRIX,
    VECTOR,
    no_input_dynamics,
)
from fuzzy_hdc_ros.solver import ensemble_kernels as kernels
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.signals import Signal, pack, value

#: a call of fewer sample-steps than this runs on one thread (a thread hand-off costs about
#: as much as this many sample-steps)
MIN_THREADED = 200_000


def default_threads() -> int:
    """One range of samples per core this process may use."""
    return usable_cores()


_INPUTS_SIG = types.void(
    INPUT_DYNAMICS_T,
    types.int64[::1],
    MATRIX,
    MATRIX,
    types.float64,
    types.float64,
    VECTOR,
    VECTOR,
    MATRIX,
)


def _crisp_inputs_py(dyn, kinds, spar, held, t0, dt, aux, packed, out):
    """out[step] = the inputs of each step (signals at the step's start, or where ``kinds``
    is empty the held values: ``held[step]``, or ``held[0]`` for every step when it has one
    row) after the model's input dynamics, which advance ``aux``."""
    n_in = out.shape[1]
    per_step = held.shape[0] > 1
    tmp = np.empty(n_in)
    for step in range(out.shape[0]):
        row = step if per_step else 0
        for m in range(n_in):
            tmp[m] = (
                held[row, m] if kinds.shape[0] == 0 else value(kinds[m], spar, m, t0 + step * dt)
            )
        dyn(tmp, aux, packed)
        out[step] = tmp


@functools.cache
def _crisp_inputs() -> Any:
    """:func:`_crisp_inputs_py` compiled (or loaded from numba's cache) at its first use, not
    at import: a start that runs no ensemble (the gH solution) does not pay for it."""
    return njit(_INPUTS_SIG, cache=True)(_crisp_inputs_py)


def _split(size: int, threads: int) -> list[tuple[int, int]]:
    """Contiguous ranges of the samples, one per thread (at most one per sample)."""
    edges = np.linspace(0, size, max(1, min(threads, size)) + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges)]


@dataclass
class Result:
    """Envelopes ``(n_out, n, K, 2)`` (nested) of the whole design and of the half design,
    the holder sample of each bound (``(n_out, n, K, 2)`` int64, or None), and the first
    sample whose state became non-finite (-1: none)."""

    full: np.ndarray
    half: np.ndarray
    hold: np.ndarray | None
    bad: int


class Ensemble:
    """The samples of ``design`` for ``model`` with ``params``, started at ``x0`` (n, S)."""

    def __init__(
        self,
        model: ModelSpec,
        params: object,
        design: sampling.Design,
        values: dict[str, np.ndarray],
        x0: np.ndarray,
        dt: float,
        threads: int | None = None,
    ) -> None:
        if model.crisp is None:
            raise ValueError(f"model {model.name} has no crisp right-hand side")
        self.model, self.params, self.design, self.dt = model, params, design, float(dt)
        self.k = len(design.levels)
        p, c = model.crisp.pack(params, values, design.r(), design.picks, self.dt)
        x = np.ascontiguousarray(x0, dtype=float)
        half = (design.tier == 0).astype(np.uint8)
        self.problem = kernels.Problem(x, p, c, design.level.astype(np.int64), half)
        self._run = kernels.entry(model.crisp)
        self.aux = np.zeros(len(model.aux_names))
        self._aux_on = model.aux_on(params)
        self._packed = np.ascontiguousarray(params.pack(design.levels, self.dt), dtype=float)
        self._n_threads = int(threads) if threads is not None else default_threads()
        self._ranges = _split(design.size, self._n_threads)
        self._pool = ThreadPoolExecutor(len(self._ranges)) if len(self._ranges) > 1 else None
        self._envs: dict[tuple[int, bool], list[kernels.Envelope]] = {}

    @property
    def x(self) -> np.ndarray:
        """(n, S) the crisp state of every sample."""
        return self.problem.x

    @property
    def threads(self) -> int:
        return len(self._ranges)

    def inputs(
        self, n_steps: int, t0: float, held: Sequence[float] | None = None,
        signals: Sequence[Signal] | None = None,
    ) -> np.ndarray:  # fmt: skip
        """(n_steps, n_in) crisp inputs of the next steps, from signals or held values
        (``held``: (n_in,) for every step or (n_steps, n_in), one row per step), through the
        model's input dynamics (advancing ``aux``)."""
        n_in = len(self.model.inputs)
        out = np.empty((int(n_steps), n_in))
        if signals is not None:
            kinds, spar = pack(list(signals))
            hv = np.zeros((1, n_in))
        else:
            kinds, spar = np.zeros(0, np.int64), np.zeros((0, 1))
            hv = np.ascontiguousarray(np.atleast_2d(np.asarray(held, dtype=float)))
            if hv.shape[1] != n_in or hv.shape[0] not in (1, int(n_steps)):
                raise ValueError(f"held must be ({n_in},) or ({int(n_steps)}, {n_in})")
        if not self._aux_on and kinds.shape[0] == 0:
            out[:] = hv
            return out
        dyn = self.model.input_dynamics if self._aux_on else no_input_dynamics
        _crisp_inputs()(dyn, kinds, np.ascontiguousarray(spar, dtype=float), hv,
                           float(t0), self.dt, self.aux, self._packed, out)  # fmt: skip
        return out

    def run(self, inputs: np.ndarray, every: int, track: bool = False) -> Result:
        """Advance every sample by len(inputs) steps; envelopes every ``every`` steps. The
        result's arrays are buffers of this ensemble, valid until the next call."""
        n_out = inputs.shape[0] // every if every > 0 else 0
        inputs = np.ascontiguousarray(inputs, dtype=float)
        envs = self._buffers(n_out, track)
        for e in envs:
            kernels.reset(e)
        threaded = self._pool is not None and self.design.size * len(inputs) >= MIN_THREADED
        if threaded:
            futures = [
                self._pool.submit(self._run, self.problem, inputs, self.dt, a, b, every, e)
                for (a, b), e in zip(self._ranges, envs, strict=True)
            ]
            bads = [f.result() for f in futures]
        else:
            bads = [self._run(self.problem, inputs, self.dt, a, b, every, e)
                    for (a, b), e in zip(self._ranges, envs, strict=True)]  # fmt: skip
        for e in envs[1:]:
            kernels.merge(envs[0], e)
        kernels.nest(envs[0])
        bad = next((b for b in bads if b >= 0), -1)
        env = envs[0]
        return Result(env.lo_hi, env.half, env.hold if track else None, bad)

    def absorb(self, other: Ensemble, kept: np.ndarray, design: sampling.Design) -> np.ndarray:
        """Take the samples ``kept`` of ``other`` (an ensemble of the same model, parameters
        and step, at the same time) into this one, whose design becomes ``design`` (this
        design extended by them: :meth:`.sampling.Design.extended`). Their parameter rows
        are moved, not packed again (packing is per sample, so the rows are the same numbers).
        Returns the order that sorted the combined samples (this ensemble's, then the kept)."""
        pr, po = self.problem, other.problem
        if not np.array_equal(pr.c, po.c):
            raise ValueError("the ensembles' shared constants differ")
        order = np.argsort(np.concatenate([pr.level, po.level[kept]]), kind="stable")

        def join(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(np.concatenate([a, b], axis=-1)[..., order])

        level = join(pr.level, po.level[kept])
        if not np.array_equal(level, design.level):
            raise ValueError("the design does not list the combined samples")
        half = (design.tier == 0).astype(np.uint8)
        self.problem = kernels.Problem(join(pr.x, po.x[:, kept]), join(pr.p, po.p[:, kept]),
                                       pr.c, level, half)  # fmt: skip
        self.design = design
        ranges = _split(design.size, self._n_threads)
        if len(ranges) != len(self._ranges):
            if self._pool is not None:
                self._pool.shutdown(wait=True)
            self._pool = ThreadPoolExecutor(len(ranges)) if len(ranges) > 1 else None
            self._envs.clear()  # one envelope per range
        self._ranges = ranges
        return order

    def _buffers(self, n_out: int, track: bool) -> list[kernels.Envelope]:
        """One envelope per range of samples, allocated once per shape."""
        key = (n_out, track)
        if key not in self._envs:
            n, k = self.problem.x.shape[0], self.k
            self._envs[key] = [
                kernels.Envelope(np.empty((n_out, n, k, 2)), np.empty((n_out, n, k, 2)),
                                 np.empty((n_out if track else 0, n, k, 2), dtype=np.int64))
                for _ in self._ranges
            ]  # fmt: skip
            if len(self._envs) > 8:  # a bounded cache: the shapes a caller uses
                self._envs.pop(next(iter(self._envs)))
        return self._envs[key]

    def envelope(self) -> tuple[np.ndarray, np.ndarray]:
        """The nested envelopes (n, K, 2) of the current states: all samples, half design."""
        x, level, tier = self.problem.x, self.design.level, self.design.tier
        full = sampling.envelope(x, level, self.k)
        keep = tier == 0
        half = sampling.envelope(x[:, keep], level[keep], self.k)
        return full, half

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self) -> None:  # the pool's threads end with the ensemble
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)
