"""A validated device configuration, and the stepper it builds (pure Python, no rclpy).

:func:`build` is the one validation path of a complete parameter set: every value against
its declaration (:meth:`ParamSpec.check`), the model's parameters by the model itself
(``ModelSpec.make_params``), the initial state by the magnitudes of its units
(:mod:`.limits`), ``ModelSpec.check_initial`` and the physical ranges
(:mod:`fuzzy_hdc_ros.models.state_ranges`), the step against the model's stable
steps (:func:`check_stable`), and the substeps per tick (at most MAX_SUBSTEPS). Whether
the configuration runs is the trial tick's question (:func:`.limits.trial`, called by the
device). Steppers come from
:func:`fuzzy_hdc_ros.solver.factory.make_stepper`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzy_hdc_ros.device import control_loop
from fuzzy_hdc_ros.device.limits import check_magnitudes
from fuzzy_hdc_ros.device.spec import ParamSpec
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import check_levels
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.models.state_ranges import range_fault
from fuzzy_hdc_ros.models.step_limits import check_step
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import factory
from fuzzy_hdc_ros.solver.integrate import Initial, Stepper, initial_state, method_code

if TYPE_CHECKING:  # the extension engine imports only with solution: extension
    from fuzzy_hdc_ros.solver.extension import ExtensionStepper

#: relative tolerance for 1/(rate_hz*dt) being an integer
SUBSTEP_TOL = 1e-6
#: the most substeps per tick: a tick holds the device for its whole computation
MAX_SUBSTEPS = 100_000


@dataclass(frozen=True)
class Config:
    """Everything a tick needs, checked. ``values`` holds all parameter values by name."""

    model: ModelSpec
    values: Mapping[str, Any]
    params: Any
    k: int
    rule: choices.ChoiceRule
    cparams: np.ndarray
    substeps: int
    x0: np.ndarray
    #: the model parameters, the initial value per state, the choice floors per state
    param_values: Mapping[str, float]
    initial: Mapping[str, Initial]
    floors: Mapping[str, float]

    @property
    def extension(self) -> bool:
        """The solution is the attainable set (its samples take ``extension_dt``)."""
        return str(self.values.get("solution", "gh")) == "extension"

    @property
    def dt(self) -> float:
        """The step of the running solution: ``extension_dt`` or the gH ``dt``."""
        return float(self.values["extension_dt" if self.extension else "dt"])

    @property
    def period(self) -> float:
        """Model time per tick, s (= substeps * dt, exactly as the stepper advances)."""
        return self.substeps * self.dt

    def make_stepper(
        self, x: np.ndarray | None = None, refine: bool = True, threads: int | None = None
    ) -> Stepper | ExtensionStepper:
        """A stepper at t = 0 from the initial state (or from ``x``; gH only): a
        :class:`Stepper`, or an :class:`ExtensionStepper` with ``solution: extension``
        (``refine``: with its live refinement; ``threads``: instead of
        ``extension_threads``, as the device's capacity chose them)."""
        v = self.values
        threads = int(v.get("extension_threads", 0)) if threads is None else int(threads)
        st = factory.make_stepper(
            self.model,
            self.k,
            self.rule.name,
            float(v["dt"]),
            str(v["method"]),
            params=self.param_values,
            initial=self.initial,
            floors=self.floors,
            v_small=float(v["small_velocity"]),
            solution=str(v.get("solution", "gh")),
            samples=int(v.get("extension_samples", 0)),
            seed=int(v.get("extension_seed", 0)),
            threads=threads if threads > 0 else None,
            extension_dt=float(v["extension_dt"]) if self.extension else None,
            edge_points=int(v.get("extension_edge_points", 1)),
            refine_live=int(v.get("extension_refine_samples", 0)) if refine else 0,
        )
        if x is not None:
            np.copyto(st.x, x)
        return st

    def continue_stepper(self, old: Stepper | ExtensionStepper) -> Stepper | ExtensionStepper:
        """A stepper with this configuration that goes on from ``old``: same state, model
        time and branch counts (a live parameter change). InvalidInputError when the kind of
        solution changed, or (extension) which parameters are fuzzy."""
        if not isinstance(old, Stepper):  # the attainable set's, on the threads it had
            st = self.make_stepper(threads=old.n_threads)
            if isinstance(st, Stepper):
                raise InvalidInputError("solution changes at the next ~/reset")
            st.continue_from(old)
            return st
        st = self.make_stepper(old.x)
        if not isinstance(st, Stepper):
            raise InvalidInputError("solution changes at the next ~/reset")
        st.step_index = old.step_index
        st.counts[:] = old.counts
        st.aux[:] = old.aux  # the model's crisp auxiliary states (e.g. a valve spool)
        return st


def substeps(rate_hz: float, dt: float, name: str = "dt") -> int:
    """Integer substeps per tick, or InvalidInputError when 1/(rate_hz*dt) is not one
    (``name``: the step parameter, ``dt`` or ``extension_dt``)."""
    if not (math.isfinite(rate_hz) and rate_hz > 0 and math.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"rate_hz and {name} must be finite and > 0, got {rate_hz}, {dt}")
    n = 1.0 / (rate_hz * dt)
    m = round(n)
    if m < 1 or abs(n - m) > SUBSTEP_TOL * n:
        raise InvalidInputError(
            f"1/(rate_hz*{name}) = {n:.6g} substeps per tick: must be an integer >= 1 "
            f"(rate_hz={rate_hz}, {name}={dt})"
        )
    if m > MAX_SUBSTEPS:
        raise InvalidInputError(
            f"1/(rate_hz*{name}) = {n:.6g} substeps per tick: more than {MAX_SUBSTEPS} "
            f"(rate_hz={rate_hz}, {name}={dt}); raise {name} or rate_hz"
        )
    return int(m)


def check_stable(model: ModelSpec, params: Any, name: str, dt: float, integrator: str) -> None:
    """InvalidInputError (one line: the mode, its formula and parameters, the largest stable
    step) when the step ``name`` = ``dt`` is unstable for a mode of the model's
    linearization (``ModelSpec.step_limits``, :mod:`fuzzy_hdc_ros.models.step_limits`)."""
    if model.step_limits is not None:
        check_step(model.step_limits(params, integrator), float(dt), name)


def _initial(name: str, v: Any) -> float | list[float]:
    abcd = as_trapezoid(v, f"initial_{name}")
    return abcd[0] if abcd[0] == abcd[3] else list(abcd)


def build(model: ModelSpec, specs: list[ParamSpec], values: Mapping[str, Any]) -> Config:
    """Check a complete set of parameter values; InvalidInputError with the reason."""
    vals = dict(values)
    for s in specs:
        vals[s.name] = s.check(vals.get(s.name, s.default))
    if vals["model"] != model.name:
        raise InvalidInputError("model cannot change at run time: restart the node")
    k = check_levels(int(vals["alpha_levels"]))
    rule = choices.get(str(vals["choice"]))
    method_code(vals["method"])
    name = "extension_dt" if vals.get("solution", "gh") == "extension" else "dt"
    n_sub = substeps(vals["rate_hz"], vals[name], name)
    param_values = {s.name: vals[s.name] for s in specs if s.group == "model"}
    params = model.make_params(param_values)
    check_stable(model, params, name, vals[name], "extension" if name != "dt" else vals["method"])
    floors = {n: vals[f"uncertainty_floor_{n}"] for n in model.state_names}
    cparams = choices.pack_params(model.state_names, floors, vals["small_velocity"])
    init = {n: _initial(n, vals[f"initial_{n}"]) for n in model.state_names}
    check_magnitudes(model, init)
    if model.check_initial is not None:
        try:
            model.check_initial(params, init)
        except InvalidInputError as exc:
            raise InvalidInputError(f"initial state rejected: {exc}") from None
    x0 = initial_state(model, k, init)
    why, _ = range_fault(model, params, x0, np.zeros(len(model.inputs)), 0.0)
    if why is not None:
        raise InvalidInputError(f"initial state rejected: {why}")
    control_loop.check_device(vals)
    return Config(model, vals, params, k, rule, cparams, n_sub, x0, param_values, init, floors)
