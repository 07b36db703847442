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
from fuzzy_hdc_ros.models.signatures import INPUT_DYNAMICS, POST, RHS
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import numba_internals
from fuzzy_hdc_ros.solver.kernel import (
    DIVERGED,
    EXPLICIT,
    FALLBACK_G,
    FALLBACK_I,
    SEMI_IMPLICIT,
    integrate,
)
from fuzzy_hdc_ros.solver.signals import N_PARAMS, Signal, pack
from fuzzy_hdc_ros.solver.signatures import CHOOSE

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
    they accept (e.g. no velocity into an end stop).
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
        self._order = np.array(self.model.update_order, dtype=np.int64)
        self.aux = np.zeros(len(self.model.aux_names))
        self._aux_on = self.model.aux_on(self.params)
        self._no_aux = np.zeros(0)
        self._post_mask = self.model.post_mask()
        self.model.post(self.x, self._packed, -1)
        self.counts = np.zeros((self.model.n_states, 3), dtype=np.int64)
        self._none_s = np.zeros((0, *self.x.shape))
        self._none_b = np.zeros((0, self.model.n_states), dtype=np.int8)
        self._work = np.zeros((3, *self.x.shape))  # f, step backup, probes
        n_in = len(self.model.inputs)
        self._inputs = np.zeros(n_in)
        self._held_kinds = np.zeros(n_in, dtype=np.int64)  # all CONST
        self._held = np.zeros((n_in, N_PARAMS))
        #: (entry point, rhs, choose, post, input_dynamics): advance_held's fast call
        self._fast: Any = None
        self._fast_checked: tuple = ()
        entry = numba_internals.entry_point(integrate)
        if entry is not None:
            try:
                self._fast = (
                    entry,
                    numba_internals.FunctionAddress(self.model.rhs, RHS),
                    numba_internals.FunctionAddress(self.rule.func, CHOOSE),
                    numba_internals.FunctionAddress(self.model.post, POST),
                    numba_internals.FunctionAddress(self.model.input_dynamics, INPUT_DYNAMICS),
                )
            except Exception:  # an unusual function object: the dispatcher handles it
                self._fast = None

    def _fast_ok(self) -> bool:
        """The arrays the caller may replace still have the kernel's exact types.

        The checked arrays themselves are kept (compared with ``is``, so a freed array's
        reused id cannot pass); shape and dtype, which can be reassigned in place, are
        compared on every call.
        """
        arrays = (self.x, self.counts, self.cparams, self._packed, self.aux)
        checked = self._fast_checked
        if len(checked) != 5 or any(a is not b for a, b in zip(arrays, checked, strict=True)):
            ok = (
                numba_internals.is_array(self.x, np.float64, 3)
                and numba_internals.is_array(self.counts, np.int64, 2)
                and numba_internals.is_array(self.cparams, np.float64, 1)
                and numba_internals.is_array(self._packed, np.float64, 1)
                and numba_internals.is_array(self.aux, np.float64, 1)
            )
            if not ok:
                return False
            self._fast_checked = arrays
        x, c, a = self.x, self.counts, self.aux
        return (
            x.shape == self._work.shape[1:]
            and c.shape == (x.shape[0], 3)
            and x.dtype == np.float64
            and c.dtype == np.int64
            and a.shape == (len(self.model.aux_names),)
            and a.dtype == np.float64
        )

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
        """Run n_steps; on divergence the state stays at the last finite value."""
        kinds, spar = pack(list(signals))
        return self._run(
            n_steps, kinds, spar, sample_every, samples, branches, np.zeros(len(kinds))
        )

    def advance_held(self, n_steps: int, values: Sequence[float]) -> DivergenceError | None:
        """Run n_steps with the inputs held constant (zero-order hold, e.g. one node tick)."""
        self._held[:, 0] = values
        return self._run(
            n_steps, self._held_kinds, self._held, 0, None, None, self._inputs, fast=True
        )

    def _run(self, n_steps, kinds, spar, sample_every, samples, branches, inputs, fast=False):
        """One kernel call; ``fast``: through the compiled entry point when the arrays allow."""
        m = self.model
        call, rhs, choose, post, dyn = integrate, m.rhs, self.rule.func, m.post, m.input_dynamics
        if fast and self._fast is not None and self._fast_ok():
            call, rhs, choose, post, dyn = self._fast
        status, done, bad = call(
            rhs, self.rule.code, choose, post, dyn,
            self.x, float(self.t), self.dt, int(n_steps), kinds, spar, self._packed, self.cparams,
            self._method, self._fallback, self._order, self._post_mask,
            int(sample_every),
            self._none_s if samples is None else samples,
            self._none_b if branches is None else branches,
            self.counts, self._work, inputs, self.aux if self._aux_on else self._no_aux,
        )  # fmt: skip
        return self._finish(status, done, bad)

    def _finish(self, status: int, done: int, bad: int) -> DivergenceError | None:
        t_fail = self.t + (done + 1) * self.dt  # the step that ends here went non-finite
        self.step_index += done
        if status == DIVERGED:
            return DivergenceError(t_fail, self.model.state_names[bad])
        return None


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
