"""What a model gives the solver: states, inputs, compiled rhs/post hooks, packed parameters."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError, unknown_names
from fuzzy_hdc_ros.models.params import param
from fuzzy_hdc_ros.models.signatures import no_input_dynamics

__all__ = ["ModelParams", "ModelSpec", "StateInfo", "param"]


@dataclass(frozen=True)
class StateInfo:
    """One state component: its name (as in topics and CSV columns) and SI unit."""

    name: str
    unit: str


class ModelParams(Protocol):
    """A model's parameter set: a frozen dataclass of :func:`param` fields derived from
    :class:`~fuzzy_hdc_ros.models.params.FuzzyParams` (validated on construction,
    InvalidInputError with the reason), packed for the kernel.

    ``pack(levels, dt)`` is the float64 vector the compiled hooks read: the model's crisp
    values (and whatever it derives from them, e.g. exact discretizations for the step dt),
    the K alpha levels and the per-level cuts of its fuzzy-capable parameters. The layout is
    the model's own, documented in its module.
    """

    def pack(self, levels: np.ndarray, dt: float) -> np.ndarray: ...


@dataclass(frozen=True)
class ModelSpec:
    """A fuzzy ODE model ``x' = f(t, x, u)`` as the solver kernel sees it.

    ``rhs``, ``post`` and ``input_dynamics`` are numba functions with the RHS, POST and
    INPUT_DYNAMICS signatures of :mod:`fuzzy_hdc_ros.models.signatures`. ``update_order`` is
    the component order of the semi-implicit method; ``post`` runs right after each component
    listed in ``post_after`` (None: after every one; the model's post must then apply, at
    the last of them, every constraint not applied before) and, in the explicit method, once
    after all components (comp = -1). ``aux_names`` names the crisp auxiliary states that
    ``input_dynamics`` advances (not published, start at 0); ``aux_active(params)`` says
    whether those dynamics run for a parameter set (None: whenever there are aux states;
    inactive dynamics cost no call). ``picks`` names the model's fuzzy signum terms: in the
    attainable set each crisp sample takes one point of each of their cuts. ``crisp`` is
    the model's crisp right-hand side for those samples (:mod:`.crisp`; None: the model has
    no attainable-set solution). By convention state 0 is the position and state 1 the
    velocity.
    ``check_initial(params, values)`` (optional) rejects an initial state outside the
    model's domain with InvalidInputError; ``values`` maps state names to a crisp value or
    a trapezoid [a, b, c, d].
    ``step_limits(params, integrator)`` (optional) lists the largest stable steps of the
    model's linearized modes for an integrator (explicit, semi-implicit, extension:
    :mod:`.step_limits`); ``physical_ranges(params, v_abs, inputs_abs)`` (optional) the
    (lo, hi) each state must stay within, given the largest |velocity| so far and the
    |inputs| (scalars, or arrays over samples: :mod:`.state_ranges`).
    """

    name: str
    states: tuple[StateInfo, ...]
    inputs: tuple[str, ...]
    rhs: Any
    post: Any
    params_type: type
    update_order: tuple[int, ...]
    default_floors: Mapping[str, float] = field(default_factory=dict)
    default_v_small: float = 0.0
    default_choice: str = "floor"
    default_dt: float = 1e-3
    default_method: str = "explicit"
    default_fallback: str = "hukuhara"
    check_initial: Callable[[Any, Mapping[str, Any]], None] | None = None
    input_dynamics: Any = no_input_dynamics
    aux_names: tuple[str, ...] = ()
    aux_active: Callable[[Any], bool] | None = None
    post_after: tuple[int, ...] | None = None
    picks: tuple[str, ...] = ()
    #: the crisp right-hand side for the attainable set (models/crisp.py); None: no
    #: ``solution: extension`` for this model
    crisp: Any = None
    step_limits: Callable[[Any, str], list[Any]] | None = None
    physical_ranges: Callable[[Any, Any, Any], list[tuple[Any, Any]]] | None = None
    #: ``range_memory(params)``: the rate (1/s) at which a past velocity's allowance in the
    #: ranges fades (the slowest decay of the motion's energy); None: it never fades
    range_memory: Callable[[Any], float] | None = None

    def post_mask(self) -> np.ndarray:
        """int64 (n,): 1 where the semi-implicit kernel calls ``post`` after a component."""
        after = range(self.n_states) if self.post_after is None else self.post_after
        return np.array([int(i in after) for i in range(self.n_states)], dtype=np.int64)

    def aux_on(self, params: Any) -> bool:
        """Whether ``input_dynamics`` runs for these parameters."""
        if not self.aux_names:
            return False
        return True if self.aux_active is None else bool(self.aux_active(params))

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def n_states(self) -> int:
        return len(self.states)

    def make_params(self, values: Mapping[str, Any] | None = None) -> Any:
        """Parameters from a mapping of field names (defaults for the rest); a value is a
        number, or a triangle or trapezoid (3 or 4 numbers, or that as text) where the field
        may be fuzzy."""
        values = dict(values or {})
        known = {f.name for f in dataclasses.fields(self.params_type)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InvalidInputError(
                f"unknown {self.name} parameter(s): {unknown_names(unknown, known)}; known: "
                + ", ".join(sorted(known))
            )
        try:
            return self.params_type(**values)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InvalidInputError):
                raise
            raise InvalidInputError(f"bad {self.name} parameter value: {exc}") from None
