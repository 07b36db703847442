"""The attainable set of a fuzzy model: the envelope of its crisp trajectories, per level.

For each alpha level r, the attainable set is the set of crisp trajectories whose
parameters, initial values and disturbance lie in their r-cuts and whose friction (and
valve) sign lies, at every instant, in the r-cut of the fuzzy signum at the trajectory's own
velocity (and voltage). :class:`ExtensionStepper` approximates it from inside with the
deterministic design of :mod:`.sampling` (cut box vertices plus a scrambled Sobol set, the
same unit points at every level, each sample keeping one point of every signum cut), and
publishes at level k the envelope over the samples of levels >= k, so the cuts nest by
construction.

The samples run in the same compiled kernel and model right-hand side as the gH method:
they are the "levels" of a state array whose cuts are degenerate (``[x_s, x_s]``), with the
model in sample mode (``Samples`` in its packed vector). Branches (i) and (ii) coincide on
degenerate cuts, so the rule is irrelevant (branch (i) is taken). The samples are split into
``threads`` blocks advanced concurrently (the kernel releases the GIL).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.models.params import Samples
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.integrate import Initial, Stepper
from fuzzy_hdc_ros.solver.signals import Signal

#: largest number of crisp samples one stepper runs (memory and time bound)
MAX_SAMPLES = 1_000_000


def default_threads() -> int:
    """One block of samples per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass
class ExtensionStepper:
    """The attainable-set counterpart of :class:`~.integrate.Stepper` (same calls).

    ``x`` is the nested envelope ``(n, K, 2)`` after the last advance; ``design`` the
    samples (``design.size`` crisp trajectories).
    """

    model: ModelSpec
    params: object
    initial: Mapping[str, Initial]
    dt: float
    k: int = 11
    method: str = "explicit"
    samples: int = 64
    seed: int = 0
    threads: int | None = None
    step_index: int = 0
    t0: float = 0.0
    design: sampling.Design = field(init=False)

    def __post_init__(self) -> None:
        self.levels = alpha_levels(self.k)
        names = self.params.fuzzy_names()  # type: ignore[attr-defined]
        init = {
            n: as_trapezoid(self.initial.get(n, 0.0), f"initial {n}")
            for n in self.model.state_names
        }
        fuzzy_init = [n for n in self.model.state_names if init[n][0] < init[n][3]]
        traps = [self.params.trapezoid(n) for n in names]  # type: ignore[attr-defined]
        traps += [init[n] for n in fuzzy_init]
        self.design = sampling.design(
            traps, len(self.model.picks), self.levels, self.samples, self.seed
        )
        s = self.design.size
        if s > MAX_SAMPLES:
            raise InvalidInputError(f"{s} crisp samples exceed the limit of {MAX_SAMPLES}")
        self.uncertain = (*names, *(f"initial {n}" for n in fuzzy_init))
        threads = default_threads() if self.threads is None else int(self.threads)
        if threads < 1:
            raise InvalidInputError(f"threads must be >= 1, got {threads}")
        bounds = np.linspace(0, s, min(threads, s) + 1).round().astype(int)
        self._blocks: list[Stepper] = []
        r = self.design.r()
        col = {n: j for j, n in enumerate(names)}
        icol = {n: len(names) + j for j, n in enumerate(fuzzy_init)}
        rule = choices.get("hukuhara")
        cparams = choices.pack_params(self.model.state_names)
        for a, b in itertools.pairwise(bounds):
            vals = {n: self.design.values[a:b, j] for n, j in col.items()}
            smp = Samples(r[a:b], vals, self.design.picks[a:b])
            x = np.empty((self.model.n_states, b - a, 2))
            for i, n in enumerate(self.model.state_names):
                v = self.design.values[a:b, icol[n]] if n in icol else np.full(b - a, init[n][0])
                x[i, :, 0] = v
                x[i, :, 1] = v
            packed = self.params.pack(r[a:b], self.dt, smp)  # type: ignore[attr-defined]
            st = Stepper(self.model, self.params, x, self.dt, rule, cparams.copy(), self.method,
                         step_index=self.step_index, t0=self.t0, packed=packed,
                         crisp=True)  # fmt: skip
            self._blocks.append(st)
        self._pool = ThreadPoolExecutor(len(self._blocks)) if len(self._blocks) > 1 else None
        self._refresh()

    # ------------------------------------------------------------------ views
    @property
    def t(self) -> float:
        return self.t0 + self.step_index * self.dt

    @property
    def counts(self) -> np.ndarray:
        """No branch choice: zeros (the Stepper's (n, 3) counters)."""
        return np.zeros((self.model.n_states, 3), dtype=np.int64)

    @property
    def aux(self) -> np.ndarray:
        """The crisp auxiliary states (the same in every block: they follow the command)."""
        return self._blocks[0].aux

    def sample_states(self) -> np.ndarray:
        """(n, S) the crisp state of every sample, in design order."""
        return np.concatenate([b.x[:, :, 0] for b in self._blocks], axis=1)

    def _refresh(self) -> None:
        self.x = sampling.envelope(self.sample_states(), self.design.level, self.k)

    # ------------------------------------------------------------------ stepping
    def _run(self, fn) -> DivergenceError | None:
        backup = [(b.x.copy(), b.aux.copy(), b.step_index) for b in self._blocks]
        if self._pool is None:
            errs = [fn(self._blocks[0])]
        else:
            errs = list(self._pool.map(fn, self._blocks))
        err = next((e for e in errs if e is not None), None)
        if err is not None:  # every block back to the start of the call: one model time
            for b, (x, aux, idx) in zip(self._blocks, backup, strict=True):
                np.copyto(b.x, x)
                np.copyto(b.aux, aux)
                b.step_index = idx
            self._refresh()
            return err
        self.step_index = self._blocks[0].step_index
        self._refresh()
        return None

    def advance_held(self, n_steps: int, values: Sequence[float]) -> DivergenceError | None:
        """n_steps with the inputs held; on divergence every sample stays where it was."""
        vals = list(values)
        return self._run(lambda b: b.advance_held(n_steps, vals))

    def advance(
        self,
        n_steps: int,
        signals: Sequence[Signal],
        sample_every: int = 0,
        samples: np.ndarray | None = None,
        branches: np.ndarray | None = None,
    ) -> DivergenceError | None:
        """Run n_steps; every ``sample_every`` steps store the envelope in ``samples``."""
        sigs = list(signals)
        if sample_every <= 0 or samples is None:
            return self._run(lambda b: b.advance(n_steps, sigs))
        for s in range(n_steps // sample_every):
            err = self._run(lambda b: b.advance(sample_every, sigs))
            if err is not None:
                return err
            samples[s] = self.x
            if branches is not None:
                branches[s] = -1
        rest = n_steps % sample_every
        return self._run(lambda b: b.advance(rest, sigs)) if rest else None

    def continue_from(self, old: ExtensionStepper) -> None:
        """Go on from ``old`` (a live parameter change): same samples, states and time. The
        design must be the same shape (the same parameters and initial values fuzzy)."""
        if old.design.size != self.design.size or old.uncertain != self.uncertain:
            raise InvalidInputError(
                "with solution extension, changing which parameters are fuzzy applies at the "
                "next ~/reset"
            )
        for new, prev in zip(self._blocks, old._blocks, strict=True):
            np.copyto(new.x, prev.x)
            np.copyto(new.aux, prev.aux)
            new.step_index = prev.step_index
        self.step_index = old.step_index
        self._refresh()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self) -> None:  # the pool's threads end with the stepper
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)
