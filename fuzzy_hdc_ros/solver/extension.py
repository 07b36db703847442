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
from fuzzy_hdc_ros.solver.live_refinement import (
    MAX_HISTORY_STEPS,
    STEPS,
    History,
    LiveRefinement,
    Round,
)
from fuzzy_hdc_ros.solver.signals import Signal

#: largest number of crisp samples one stepper runs (memory and time bound)
MAX_SAMPLES = 1_000_000
#: steps per compiled call of a long run
CHUNK = 2000
#: live refinement keeps a candidate within this share of the band's width from a bound
NEAR = 0.1


def _by_count(counts: np.ndarray) -> list[int]:
    """The samples that held a bound, the most frequent first."""
    held = np.flatnonzero(counts)
    return held[np.argsort(-counts[held], kind="stable")].tolist()


def _merge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The envelope of two envelopes (..., 2)."""
    return np.stack([np.minimum(a[..., 0], b[..., 0]), np.maximum(a[..., 1], b[..., 1])], -1)


@dataclass
class ExtensionStepper:
    """The attainable-set counterpart of :class:`~.integrate.Stepper` (same calls).

    ``x`` is the nested envelope ``(n, K, 2)`` after the last advance, ``x_half`` that of the
    half design; ``error`` (n,) their distance (``ensemble_kernels.growth``) now, ``error_max`` the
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
    #: live refinement (:mod:`.live_refinement`): at most this many samples added while it
    #: runs (0: none); rounds of ``refine_batch`` candidates
    refine_live: int = 0
    refine_batch: int = 128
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
        self._half_rows: list[np.ndarray] = []
        self.live: LiveRefinement | None = None
        if self.refine_live > 0:
            self.track = True
            self.live = LiveRefinement(int(self.refine_live), int(self.refine_batch))
            self._history = History(len(self.model.inputs))

    def _ensemble(
        self, des: sampling.Design, x0: np.ndarray | None = None, threads: int | None = None
    ) -> Ensemble:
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
        ens = Ensemble(self.model, self.params, des, values, x0, self.dt,
                       self.threads if threads is None else threads)  # fmt: skip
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
        """(n,) the largest error estimate relative to the largest support width so far;
        nan while the design has no sample outside its half design (nothing to compare)."""
        if not np.any(self.design.tier != 0):
            return np.full(self.model.n_states, np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.width_max > 0, self.error_max / self.width_max, 0.0)

    def error_estimate(self) -> dict[str, dict[str, float]]:
        """Per state: ``error`` (the estimate now), ``error_max`` (the largest so far) and
        ``error_share`` (:meth:`error_share`: nan without a half design)."""
        share = self.error_share()
        return {
            s: {
                "error": float(self.error[i]),
                "error_max": float(self.error_max[i]),
                "error_share": float(share[i]),
            }
            for i, s in enumerate(self.model.state_names)
        }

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
        """n_steps with the inputs held; on divergence every sample stays where it was. With
        live refinement, a round starts or is adopted first when its step has come."""
        if n_steps <= 0:
            return None
        live = self.live
        if live is not None and live.running:
            self._live_round()
        _, err = self._step(self._ens.inputs(n_steps, self.t, held=values), 0)
        if live is not None and live.running and err is None:
            self._history.append(n_steps, values)
            if live.active is not None:
                live.active.wake()
            if self._history.total > MAX_HISTORY_STEPS:
                live.stop(f"the history reached {MAX_HISTORY_STEPS} steps")
        return err

    def _live_round(self) -> None:
        """Start the round that is due, or adopt the one whose step has come."""
        live = self.live
        assert live is not None
        if live.active is None and self.step_index >= live.next_start:
            step = STEPS[live.rounds % len(STEPS)]
            limit = min(live.batch, live.budget - live.added)
            seeds = np.array(_by_count(self.holds), dtype=np.int64)
            self.holds[:] = 0  # the next round's seeds: the holders from now on
            design = self.design

            def build() -> tuple[sampling.Design, Ensemble] | None:
                lv, unit = sampling.neighbours(design, seeds, step, limit)
                if not len(lv):
                    return None
                cand = self._candidates(lv, unit)
                return cand, self._ensemble(cand, threads=1)

            delay = max(live.min_delay, int(live.delay_share * self.step_index))
            assert live.worker is not None  # a running refinement has its worker
            live.active = Round(build, self._history, self.step_index + delay, live.worker)
        elif live.active is not None and self.step_index >= live.active.adopt_at:
            rnd, live.active = live.active, None
            tier = live.rounds % 2  # odd rounds: tier 1, whose reach is the error estimate
            live.rounds += 1
            live.next_start = self.step_index
            if not rnd.finish():
                if rnd.error is not None:
                    live.stop(f"a round failed: {rnd.error!r}")
                return
            assert rnd.ens is not None and rnd.design is not None
            x = rnd.ens.x
            lo, hi = self.x[:, rnd.design.level, 0], self.x[:, rnd.design.level, 1]
            near = NEAR * (hi - lo)  # a candidate inside the band by less: kept
            kept = np.flatnonzero(np.any((x <= lo + near) | (x >= hi - near), axis=0))
            self._absorb(rnd.design, rnd.ens, kept, tier)
            rnd.ens.close()
            live.added += len(kept)
            if not live.running:
                live.stop("the budget is reached")  # ends the worker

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
                if self.track:  # the half design's envelopes too, for refine's estimate
                    self._half_rows.append(res.half.copy())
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
        this stepper and seeds of the next round, those that extend it. Even rounds join the
        half design, odd ones are tier 1: the error estimate becomes how far the whole
        envelope reaches beyond the half design's, over the run. Returns the number of kept
        samples per round."""
        if not self.track:
            raise InvalidInputError("refine needs a stepper built with track=True")
        n_steps = self.step_index
        half = out.copy()  # the half design's envelopes, as the run stored them
        rows = np.concatenate(self._half_rows) if self._half_rows else out[1:1]
        half[1 : 1 + len(rows)] = rows[: len(out) - 1]
        step = 0.5 / (self.edge_points + 1)
        seeds = _by_count(self.holds)
        kept_per_round: list[int] = []
        for r in range(int(rounds)):
            lv, unit = sampling.neighbours(self.design, np.array(seeds, np.int64), step, limit)
            if not len(lv):
                break
            cand = self._candidates(lv, unit)
            ens = self._ensemble(cand)
            tier = r % 2  # even rounds join the half design, odd ones are its doubling
            hold = self._replay(
                ens, signals, sample_every, n_steps, out, half if tier == 0 else None
            )
            ens.close()
            counts = np.bincount(hold[hold >= 0], minlength=cand.size)
            kept = np.flatnonzero(counts)
            kept_per_round.append(len(kept))
            if not len(kept):
                break
            new = self._absorb(cand, ens, kept, tier)
            seeds = new[np.argsort(-counts[kept], kind="stable")].tolist()
            step *= 0.5
        g, w = np.empty(out.shape[:2]), np.empty(out.shape[:2])
        kernels.growth(out, half, g, w)
        self.error_max, self.width_max = g.max(axis=0), w.max(axis=0)
        self.x, self.x_half = self._ens.envelope()
        return kept_per_round

    def _candidates(self, level: np.ndarray, unit: np.ndarray) -> sampling.Design:
        """Refinement candidates as a design of their own (ordered by level)."""
        order = np.argsort(level, kind="stable")
        d = self.design
        return sampling.Design(d.levels, d.lo, d.hi, d.n_inputs, level[order], unit[order],
                               np.zeros(len(level), np.int8),
                               np.full(len(level), sampling.REFINED, np.int8))  # fmt: skip

    def _absorb(
        self, cand: sampling.Design, ens: Ensemble, kept: np.ndarray, tier: int
    ) -> np.ndarray:
        """Add the candidates ``kept`` of ``ens`` (the ensemble of ``cand``, at this
        stepper's time) to the running samples in ``tier``; returns their indices in the new
        order. The envelopes grow by those of the kept samples (min and max: the same
        numbers as the envelope of all samples)."""
        if not len(kept):
            return np.zeros(0, np.int64)
        old = self.design
        self.design = old.extended(cand.level[kept], cand.unit[kept], sampling.REFINED, tier)
        order = self._ens.absorb(ens, kept, self.design)
        self.holds = np.zeros(self.design.size, dtype=np.int64)
        self._backup = np.empty_like(self._ens.x)
        new = sampling.envelope(ens.x[:, kept], cand.level[kept], len(self.levels))
        self.x = _merge(self.x, new)
        if tier == 0:
            self.x_half = _merge(self.x_half, new)
        where = np.argsort(order)  # the position of each combined index in the new order
        return where[old.size + np.arange(len(kept))]

    def _replay(
        self,
        ens: Ensemble,
        signals,
        sample_every: int,
        n_steps: int,
        out: np.ndarray,
        half: np.ndarray | None = None,
    ):
        """Run ``ens`` from t0 over ``n_steps`` with ``signals``, merging its envelope into
        ``out`` (and ``half``, if given; rows after 0, row 0 the initial states). Returns,
        per output, the sample of ``ens`` that now holds each bound of ``out`` (-1 where
        ``out`` already reached further)."""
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
            if half is not None:
                half[o : o + m] = _merge(half[o : o + m], res.full[:m])
            done += n
            t += n * self.dt
        return np.concatenate(holds) if holds else np.zeros((0,), np.int64)

    def continue_from(self, old: ExtensionStepper) -> None:
        """Go on from ``old`` (a live parameter change): the same samples (refined ones
        included), states and time. The same parameters and initial values must be fuzzy.
        Live refinement ends for both: the recorded inputs ran under the old parameters."""
        if old.uncertain != self.uncertain or old.design.unit.shape[1] != self.design.unit.shape[1]:
            raise InvalidInputError(
                "with solution extension, changing which parameters are fuzzy applies at the "
                "next ~/reset"
            )
        for st in (old, self):
            if st.live is not None:
                st.live.stop("a live parameter change")
        if old.design.size != self.design.size:
            self.design = sampling.Design(
                self.design.levels, self.design.lo, self.design.hi, self.design.n_inputs,
                old.design.level, old.design.unit, old.design.tier, old.design.kind,
            )  # fmt: skip
            self._ens.close()
            self._ens = self._ensemble(self.design, old._ens.x.copy())
            self.holds = np.zeros(self.design.size, dtype=np.int64)
            self._backup = np.empty_like(self._ens.x)
        np.copyto(self._ens.x, old._ens.x)
        np.copyto(self._ens.aux, old._ens.aux)
        self.step_index, self.t0 = old.step_index, old.t0
        self.error_max, self.width_max = old.error_max.copy(), old.width_max.copy()
        self.x, self.x_half = self._ens.envelope()

    def close(self) -> None:
        if self.live is not None:
            self.live.stop("closed")
        self._ens.close()
