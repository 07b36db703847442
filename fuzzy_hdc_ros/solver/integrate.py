"""Python driver of the kernel: problem set-up, chunked runs with progress, results."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid, trapezoid_cuts
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver.kernel import (
    EXPLICIT,
    FALLBACK_G,
    FALLBACK_I,
    OK,
    SEMI_IMPLICIT,
    kernel_for,
)
from fuzzy_hdc_ros.solver.problem import Drive, Problem, drive, problem
from fuzzy_hdc_ros.solver.signals import N_PARAMS, Signal, constant, pack

METHODS = {"explicit": EXPLICIT, "semi-implicit": SEMI_IMPLICIT}
FALLBACKS = {"hukuhara": FALLBACK_I, "g-difference": FALLBACK_G}

#: a fuzzy initial value: a crisp float or a trapezoid (a, b, c, d)
Initial = float | Sequence[float]


def check_step(dt: float) -> float:
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt must be a finite number > 0, got {dt}")
    return float(dt)


def method_code(method: str) -> int:
    if method not in METHODS:
        raise InvalidInputError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    return METHODS[method]


def initial_state(model: ModelSpec, k: int, values: Mapping[str, Initial]) -> np.ndarray:
    """(n, K, 2) state from crisp values, triangles or trapezoids per state name (missing: 0)."""
    unknown = set(values) - set(model.state_names)
    if unknown:
        raise InvalidInputError(
            f"unknown state(s) {sorted(unknown)}; model has {model.state_names}"
        )
    x = np.empty((model.n_states, k, 2))
    for i, name in enumerate(model.state_names):
        x[i] = trapezoid_cuts(*as_trapezoid(values.get(name, 0.0), f"initial {name}"), k)
    return x


@dataclass
class Solution:
    """Sampled trajectory: ``x[s, i, k] = [lower, upper]`` of state i at level k, time t[s]."""

    t: np.ndarray
    x: np.ndarray
    #: (S, n) branch of the step ending at t[s]: 0 (i), 1 (ii), 2 (ii) by the g-difference
    #: fallback; -1 for the initial row
    branches: np.ndarray
    #: (n, 3): steps on branch (i), on branch (ii) (g-difference included), (ii) chosen but
    #: not existing (fallbacks)
    counts: np.ndarray
    levels: np.ndarray
    state_names: tuple[str, ...]
    failure: DivergenceError | None = None

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.state_names.index(name)]

    def width(self, name: str, level: int = 0) -> np.ndarray:
        s = self.state(name)
        return s[:, level, 1] - s[:, level, 0]

    def core_mid(self, name: str) -> np.ndarray:
        s = self.state(name)
        return 0.5 * (s[:, -1, 0] + s[:, -1, 1])


@dataclass
class Stepper:
    """A model instance advanced on demand (the node's ticks, or chunks of a long run).

    ``aux`` holds the model's crisp auxiliary states (``model.aux_names``, e.g. a valve
    spool), zero at construction and left at zero while ``model.aux_on(params)`` is False;
    copy it over (``new.aux[:] = old.aux``) together with ``x`` when a stepper replaces
    another mid-run. On construction the model's constraints
    (``post``, comp = -1) are applied to ``x``, so that the first step starts from a state
    they accept (e.g. no velocity into an end stop). Each call is one call of the model's
    compiled kernel (:func:`~.kernel.kernel_for`) with the two structures of
    :mod:`.problem`; the arrays it advances (``x``, ``counts``, ``aux``, ``cparams``) may
    be replaced between calls by arrays of the same dtype, shape and C layout (another
    layout is a TypeError).
    """

    model: ModelSpec
    params: object
    x: np.ndarray
    dt: float
    rule: choices.ChoiceRule
    cparams: np.ndarray
    method: str = "explicit"
    fallback: str | None = None  # None: the model's default_fallback
    step_index: int = 0
    t0: float = 0.0
    counts: np.ndarray = field(init=False)
    aux: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.dt = check_step(self.dt)
        self._method = method_code(self.method)
        if self.fallback is None:
            self.fallback = self.model.default_fallback
        if self.fallback not in FALLBACKS:
            known = ", ".join(FALLBACKS)
            raise InvalidInputError(f"unknown fallback {self.fallback!r}; known: {known}")
        self._fallback = FALLBACKS[self.fallback]
        self.x = np.ascontiguousarray(self.x, dtype=np.float64)
        self.levels = alpha_levels(self.x.shape[1])
        self._packed = np.ascontiguousarray(self.params.pack(self.levels, self.dt), dtype=float)
        self.aux = np.zeros(len(self.model.aux_names))
        self._aux_on = self.model.aux_on(self.params)
        self.model.post(self.x, self._packed, -1)
        self.counts = np.zeros((self.model.n_states, 3), dtype=np.int64)
        m = self.model
        user = self.rule.func if self.rule.code == choices.USER else None
        self._kernel = kernel_for(m.rhs, m.post, m.input_dynamics, user)
        n, n_in = m.n_states, len(m.inputs)
        self._scratch = (
            np.array(m.update_order, dtype=np.int64),
            m.post_mask(),
            np.zeros(n_in),
            np.zeros((3, *self.x.shape)),  # increment, x at the start of the call, probes
            np.zeros((self.x.shape[1], 2)),
            np.zeros(n, dtype=np.int8),
            np.zeros(len(m.aux_names)),
            np.zeros((n, 3), dtype=np.int64),
        )
        self._no_aux = np.zeros(0)
        self._none_s = np.zeros((0, *self.x.shape))
        self._none_b = np.zeros((0, n), dtype=np.int8)
        #: the held inputs of advance_held, written into column 0 (kind CONST)
        self._held = np.zeros((n_in, N_PARAMS))
        self._held_drive = drive(
            Drive(np.zeros(n_in, dtype=np.int64), self._held, 0, self._none_s, self._none_b)
        )
        self._fields: Problem | None = None
        self._problem: Any = None

    def _bound(self) -> Any:
        """The kernel's Problem for the current arrays (rebuilt when one was replaced)."""
        f = self._fields
        if (
            f is None
            or f.x is not self.x
            or f.counts is not self.counts
            or f.cparams is not self.cparams
            or (self._aux_on and f.aux is not self.aux)
        ):
            order, mask, inputs, work, row, taken, aux0, counts0 = self._scratch
            aux = self.aux if self._aux_on else self._no_aux
            aux0 = aux0 if self._aux_on else self._no_aux
            cparams0 = np.empty_like(self.cparams)
            f = Problem(
                self.x, aux, self.counts, self._packed, self.cparams, order, mask, inputs,
                work, row, taken, aux0, counts0, cparams0, self.dt, self.rule.code,
                self._method, self._fallback,
            )  # fmt: skip
            self._problem = problem(f)
            self._fields = f
        return self._problem

    @property
    def t(self) -> float:
        return self.t0 + self.step_index * self.dt

    def advance(
        self,
        n_steps: int,
        signals: Sequence[Signal],
        sample_every: int = 0,
        samples: np.ndarray | None = None,
        branches: np.ndarray | None = None,
    ) -> DivergenceError | None:
        """Run n_steps with one input profile per model input (missing ones: 0, extra ones
        ignored); on divergence the state stays at the last finite value."""
        n_in = len(self.model.inputs)
        kinds, spar = pack(list(signals)[:n_in] + [constant(0.0)] * (n_in - len(signals)))
        d = Drive(
            kinds, spar, int(sample_every),
            self._none_s if samples is None else samples,
            self._none_b if branches is None else branches,
        )  # fmt: skip
        return self._run(n_steps, drive(d))

    def advance_held(self, n_steps: int, values: Sequence[float]) -> DivergenceError | None:
        """Run n_steps with the inputs held constant (zero-order hold, e.g. one node tick)."""
        self._held[:, 0] = values
        return self._run(n_steps, self._held_drive)

    def _run(self, n_steps: int, d: Any) -> DivergenceError | None:
        """One kernel call."""
        status, done, bad = self._kernel(self._bound(), d, self.t, n_steps)
        if status == OK:
            self.step_index += done
            return None
        return self._finish(done, bad)

    def _finish(self, done: int, bad: int) -> DivergenceError:
        t_fail = self.t + (done + 1) * self.dt  # the step that ends here went non-finite
        self.step_index += done
        return DivergenceError(t_fail, self.model.state_names[bad])


def simulate(
    stepper: Stepper,
    t_end: float,
    signals: Sequence[Signal],
    sample_every: int = 1,
    progress: bool = False,
    chunk_steps: int = 500_000,
) -> Solution:
    """Run a stepper from its current time to t_end, sampling every ``sample_every`` steps."""
    if not (math.isfinite(t_end) and t_end >= 0):
        raise InvalidInputError(f"end time must be finite and >= 0, got {t_end}")
    if sample_every < 1:
        raise InvalidInputError(f"sample_every must be >= 1, got {sample_every}")
    n_total = max(0, round((t_end - stepper.t) / stepper.dt))
    n_total -= n_total % sample_every
    n_samples = n_total // sample_every
    shape = stepper.x.shape
    xs = np.empty((n_samples + 1, *shape))
    br = np.full((n_samples + 1, shape[0]), -1, dtype=np.int8)
    xs[0] = stepper.x
    t_start, i0 = stepper.t, stepper.step_index
    chunk = max(sample_every, chunk_steps - chunk_steps % sample_every)
    bar = None
    if progress and n_total > 2 * chunk:
        from tqdm import tqdm

        bar = tqdm(total=n_total, unit="step", unit_scale=True, leave=False)
    done, failure = 0, None
    while done < n_total:
        n = min(chunk, n_total - done)
        s0 = done // sample_every + 1
        s1 = s0 + n // sample_every
        failure = stepper.advance(n, signals, sample_every, xs[s0:s1], br[s0:s1])
        if failure is not None:
            n_ok = (stepper.step_index - i0) // sample_every
            xs, br = xs[: n_ok + 1], br[: n_ok + 1]
            break
        done += n
        if bar is not None:
            bar.update(n)
    if bar is not None:
        bar.close()
    t = t_start + np.arange(xs.shape[0]) * (sample_every * stepper.dt)
    return Solution(
        t, xs, br, stepper.counts.copy(), stepper.levels, stepper.model.state_names, failure
    )
