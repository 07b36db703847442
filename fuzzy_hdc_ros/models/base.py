"""What a model gives the solver: states, inputs, compiled rhs/post hooks, packed parameters."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class StateInfo:
    """One state component: its name (as in topics and CSV columns) and SI unit."""

    name: str
    unit: str


class ModelParams(Protocol):
    """A model's parameter set: validated on construction, packed for the kernel."""

    def pack(self, levels: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ModelSpec:
    """A fuzzy ODE model ``x' = f(t, x, u)`` as the solver kernel sees it.

    ``rhs`` and ``post`` are numba functions with the RHS/POST signatures of
    :mod:`fuzzy_hdc_ros.solver.signatures`. ``update_order`` is the component order of the
    semi-implicit method. By convention state 0 is the position and state 1 the velocity.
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
    default_dt: float = 1e-3
    default_method: str = "explicit"

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def n_states(self) -> int:
        return len(self.states)
