"""The attainable set of a fuzzy model: the envelope of its crisp trajectories, per level.

For each alpha level r, the attainable set is the set of crisp trajectories whose
parameters, initial values and disturbance lie in their r-cuts and whose friction (and
valve) sign lies, at every instant, at one fixed position inside the r-cut of the fuzzy
signum at the trajectory's own velocity (and voltage). :class:`ExtensionStepper`
approximates it from inside with the design of :mod:`.sampling` (vertices, edge points,
Sobol points, refinement) run as an :class:`~.ensemble.Ensemble` of crisp trajectories with
the model's crisp right-hand side, and publishes at level k the envelope over the samples of
levels >= k, so the cuts nest by construction.

With every envelope goes its error estimate: how far the envelope of the whole design reaches
beyond that of its half design (:mod:`.sampling`: tiers), per state. The enclosure is from
inside (every sample is attainable), so the true set is at least as wide as the envelope; the
estimate says how much a larger design still adds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.solver import ensemble_kernels as kernels
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble, Result
from fuzzy_hdc_ros.solver.signals import Signal

#: largest number of crisp samples one stepper runs (memory and time bound)
MAX_SAMPLES = 1_000_000
#: steps per compiled call of a long run
CHUNK = 2000


def _by_count(counts: np.ndarray) -> list[int]:
    """The samples that held a bound, the most frequent first."""
    held = np.flatnonzero(counts)
    return held[np.argsort(-counts[held], kind="stable")].tolist()


def _merge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The envelope of two envelopes (..., 2)."""
    return np.stack([np.minimum(a[..., 0], b[..., 0]), np.maximum(a[..., 1], b[..., 1])], -1)


def growth(full: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(..., n) how far the envelope ``full`` (..., n, K, 2) reaches beyond ``half``, the
    largest over levels and both bounds (>= 0)."""
    g = np.maximum(half[..., 0] - full[..., 0], full[..., 1] - half[..., 1])
    return np.maximum(g.max(axis=-1), 0.0)


@dataclass
class ExtensionStepper:
    """The attainable-set counterpart of :class:`~.integrate.Stepper` (same calls).

    ``x`` is the nested envelope ``(n, K, 2)`` after the last advance, ``x_half`` that of the
    half design; ``error`` (n,) their distance (:func:`growth`) now, ``error_max`` the
    largest since the start and ``width_max`` the largest support width since the start
    (so ``error_max / width_max`` is the estimate relative to the band). ``design`` holds
    the samples (``design.size`` crisp trajectories). ``method`` is accepted for the
    Stepper's signature; the samples always take the ensemble's step (:mod:`.ensemble_kernels`).
    """

    model: ModelSpec
    params: object
    initial: Mapping[str, object]
    dt: float | None = None  # None: the model's CrispModel.default_dt
    k: int = 11
    method: str = ""
    samples: int = 0
    seed: int = 0
    threads: int | None = None
    edge_points: int = 1
    step_index: int = 0
    t0: float = 0.0
    #: collect the samples that hold a bound at an output (the seeds of :meth:`refine`)
    track: bool = False
    design: sampling.Design = field(init=False)

    def __post_init__(self) -> None:
        if self.model.crisp is None:
            raise InvalidInputError(f"model {self.model.name} has no attainable-set solution")
        if self.dt is None:
            self.dt = self.model.crisp.default_dt
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InvalidInputError(f"dt must be a finite number > 0, got {self.dt}")
        self.levels = alpha_levels(self.k)
        names = self.params.fuzzy_names()  # type: ignore[attr-defined]
        init = {
            n: as_trapezoid(self.initial.get(n, 0.0), f"initial {n}")
            for n in self.model.state_names
        }
        self._init = init
        fuzzy_init = [n for n in self.model.state_names if init[n][0] < init[n][3]]
        traps = [self.params.trapezoid(n) for n in names]  # type: ignore[attr-defined]
        traps += [init[n] for n in fuzzy_init]
        self._names, self._fuzzy_init = names, fuzzy_init
        self.trapezoids = traps  # the uncertain inputs' trapezoids, in design order
        self.uncertain = (*names, *(f"initial {n}" for n in fuzzy_init))
        self.design = sampling.design(
            traps, len(self.model.picks), self.levels, self.samples, self.seed, self.edge_points
        )
        if self.design.size > MAX_SAMPLES:
            raise InvalidInputError(
                f"{self.design.size} crisp samples exceed the limit of {MAX_SAMPLES}"
            )
        if self.threads is not None and int(self.threads) < 1:
            raise InvalidInputError(f"threads must be >= 1, got {self.threads}")
        self._ens = self._ensemble(self.design)
        n = self.model.n_states
        self.error = np.zeros(n)
        self.error_max = np.zeros(n)
        self.width_max = np.zeros(n)
        #: per sample, at how many outputs it held a bound (counted with ``track``)
        self.holds = np.zeros(self.design.size, dtype=np.int64)
        self.x, self.x_half = self._ens.envelope()
        self._backup = np.empty_like(self._ens.x)
        self._growth = self._width = np.empty((0, n))

    def _ensemble(self, des: sampling.Design, x0: np.ndarray | None = None) -> Ensemble:
        d = len(self._names)
        vals = des.values
        values = {n: vals[:, j] for j, n in enumerate(self._names)}
        if x0 is None:
            x0 = np.empty((self.model.n_states, des.size))
            for i, n in enumerate(self.model.state_names):
                if n in self._fuzzy_init:
                    x0[i] = vals[:, d + self._fuzzy_init.index(n)]
                else:
                    x0[i] = self._init[n][0]
        ens = Ensemble(self.model, self.params, des, values, x0, self.dt, self.threads)
        return ens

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
        """The crisp auxiliary states (shared by every sample: they follow the command)."""
        return self._ens.aux

    @property
    def n_threads(self) -> int:
        return self._ens.threads

    def sample_states(self) -> np.ndarray:
        """(n, S) the crisp state of every sample, in design order."""
        return self._ens.x

    def error_share(self) -> np.ndarray:
        """(n,) the largest error estimate relative to the largest support width so far."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.width_max > 0, self.error_max / self.width_max, 0.0)

    # ------------------------------------------------------------------ stepping
    def _step(self, inputs: np.ndarray, every: int) -> tuple[Result | None, DivergenceError | None]:
        if len(inputs) == 0:
            return None, None
        ens = self._ens
        if self._backup.shape != ens.x.shape:
            self._backup = np.empty_like(ens.x)
        np.copyto(self._backup, ens.x)
        aux = ens.aux.copy()
        res = ens.run(inputs, every if every > 0 else len(inputs), track=self.track)
        if res.bad >= 0:
            np.copyto(ens.x, self._backup)
            np.copyto(ens.aux, aux)
            bad = ens.x[:, res.bad]
            state = self.model.state_names[int(np.argmax(~np.isfinite(bad)))] if bad.size else ""
            return None, DivergenceError(self.t + len(inputs) * self.dt, state or "a state")
        self.step_index += len(inputs)
        n_out = res.full.shape[0]
        if self._growth.shape[0] != n_out:
            self._growth = np.empty((n_out, self.model.n_states))
            self._width = np.empty((n_out, self.model.n_states))
        kernels.growth(res.full, res.half, self._growth, self._width)
        self.x, self.x_half = res.full[-1].copy(), res.half[-1].copy()
        self.error = self._growth[-1].copy()
        np.maximum(self.error_max, self._growth.max(axis=0), out=self.error_max)
        np.maximum(self.width_max, self._width.max(axis=0), out=self.width_max)
        if res.hold is not None:
            h = res.hold[res.hold >= 0]
            self.holds += np.bincount(h, minlength=self.design.size)[: self.design.size]
        return res, None

    def advance_held(self, n_steps: int, values: Sequence[float]) -> DivergenceError | None:
        """n_steps with the inputs held; on divergence every sample stays where it was."""
        if n_steps <= 0:
            return None
        _, err = self._step(self._ens.inputs(n_steps, self.t, held=values), 0)
        return err

    def advance(
        self,
        n_steps: int,
        signals: Sequence[Signal],
        sample_every: int = 0,
        samples: np.ndarray | None = None,
        branches: np.ndarray | None = None,
    ) -> DivergenceError | None:
        """Run n_steps; every ``sample_every`` steps store the envelope in ``samples``."""
        if n_steps <= 0:
            return None
        if sample_every <= 0 or samples is None:
            sample_every, samples = n_steps, None
        # calls of about CHUNK steps: the envelopes of a call stay in the cache
        per_call = max(1, CHUNK // sample_every) * sample_every
        done = 0
        while done < n_steps:
            n = min(per_call, n_steps - done)
            inputs = self._ens.inputs(n, self.t, signals=signals)
            n_out = n // sample_every
            res, err = self._step(inputs[: n_out * sample_every], sample_every)
            if err is not None:
                return err
            if samples is not None and n_out:
                o = done // sample_every
                samples[o : o + n_out] = res.full
                if branches is not None:
                    branches[o : o + n_out] = -1
            if n > n_out * sample_every:
                err = self._step(inputs[n_out * sample_every :], 0)[1]
                if err is not None:
                    return err
            done += n
        return None

    def refine(
        self,
        signals: Sequence[Signal],
        sample_every: int,
        out: np.ndarray,
        rounds: int = 2,
        limit: int = 4096,
    ) -> list[int]:
        """Local refinement of a finished run (from t0, ``out`` (n_out + 1, n, K, 2) the
        envelopes :func:`~.integrate.simulate` stored every ``sample_every`` steps, row 0 at
        t0; needs ``track=True``). Each round takes the samples that hold a bound at some
        output (the most frequent first), tries the points ``step`` away from them along every
        uncertain dimension of their box (:func:`.sampling.neighbours`, at most ``limit`` a
        round; the step halves every round), runs those
        candidates over the same inputs, merges them into ``out`` and keeps, as samples of
        this stepper and seeds of the next round, those that extend it. The error estimate
        becomes the growth of the last round. Returns the number of kept samples per round."""
        if not self.track:
            raise InvalidInputError("refine needs a stepper built with track=True")
        n_steps = self.step_index
        step = 0.5 / (self.edge_points + 1)
        seeds = _by_count(self.holds)
        kept_per_round: list[int] = []
        for _ in range(int(rounds)):
            lv, unit = sampling.neighbours(self.design, np.array(seeds, np.int64), step, limit)
            if not len(lv):
                break
            order = np.argsort(lv, kind="stable")
            cand = sampling.Design(
                self.design.levels, self.design.lo, self.design.hi, self.design.n_inputs,
                lv[order], unit[order], np.zeros(len(lv), np.int8),
                np.full(len(lv), sampling.REFINED, np.int8),
            )  # fmt: skip
            ens = self._ensemble(cand)
            before = out.copy()
            hold = self._replay(ens, signals, sample_every, n_steps, out)
            ens.close()
            counts = np.bincount(hold[hold >= 0], minlength=cand.size)
            kept = np.flatnonzero(counts)
            kept_per_round.append(len(kept))
            # the estimate: how far this round (the doubling of the refinement) reached
            self.error_max = growth(out, before).max(axis=0)
            self.width_max = (out[..., 0, 1] - out[..., 0, 0]).max(axis=0)
            if not len(kept):
                break
            old = self.design
            self.design = old.extended(cand.level[kept], cand.unit[kept], sampling.REFINED)
            order = np.argsort(np.concatenate([old.level, cand.level[kept]]), kind="stable")
            x = np.concatenate([self._ens.x, ens.x[:, kept]], axis=1)[:, order]
            aux = self._ens.aux.copy()
            self._ens.close()
            self._ens = self._ensemble(self.design, x)
            self._ens.aux[:] = aux
            where = np.argsort(order)  # position of each combined index in the new order
            new = where[old.size + np.arange(len(kept))]
            seeds = new[np.argsort(-counts[kept], kind="stable")].tolist()
            self.holds = np.zeros(self.design.size, dtype=np.int64)
            step *= 0.5
        self.x, self.x_half = self._ens.envelope()
        return kept_per_round

    def _replay(self, ens: Ensemble, signals, sample_every: int, n_steps: int, out: np.ndarray):
        """Run ``ens`` from t0 over ``n_steps`` with ``signals``, merging its envelope into
        ``out`` (rows after 0; row 0 the initial states). Returns, per output, the sample of
        ``ens`` that now holds each bound (-1 where ``out`` already reached further)."""
        full0, _ = ens.envelope()
        out[0] = _merge(out[0], full0)
        holds = []
        done = 0
        t = self.t0
        per_call = max(1, CHUNK // sample_every) * sample_every
        while done < n_steps:
            n = min(per_call, n_steps - done)
            res = ens.run(ens.inputs(n, t, signals=signals), sample_every, track=True)
            o = done // sample_every + 1
            m = n // sample_every
            seg = out[o : o + m]
            lower = res.full[:m, ..., 0] < seg[..., 0]
            upper = res.full[:m, ..., 1] > seg[..., 1]
            hold = np.where(np.stack([lower, upper], axis=-1), res.hold[:m], -1)
            holds.append(hold)
            out[o : o + m] = _merge(seg, res.full[:m])
            done += n
            t += n * self.dt
        return np.concatenate(holds) if holds else np.zeros((0,), np.int64)

    def continue_from(self, old: ExtensionStepper) -> None:
        """Go on from ``old`` (a live parameter change): same samples, states and time. The
        design must be the same shape (the same parameters and initial values fuzzy)."""
        if old.design.size != self.design.size or old.uncertain != self.uncertain:
            raise InvalidInputError(
                "with solution extension, changing which parameters are fuzzy applies at the "
                "next ~/reset"
            )
        np.copyto(self._ens.x, old._ens.x)
        np.copyto(self._ens.aux, old._ens.aux)
        self.step_index, self.t0 = old.step_index, old.t0
        self.error_max, self.width_max = old.error_max.copy(), old.width_max.copy()
        self.x, self.x_half = self._ens.envelope()

    def close(self) -> None:
        self._ens.close()
