"""The crisp side of a model: its right-hand side for one crisp trajectory per sample.

The attainable set (``solution: extension``) runs many crisp trajectories of a model at once
(:mod:`fuzzy_hdc_ros.solver.ensemble`). A model gives them its equations as a
:class:`CrispModel`: the states split into a *kick* group (the velocity: its rate depends on
the forces) and a *drift* group (the position and everything the motion carries, such as the
chamber pressures), compiled per-block functions that evaluate the rates and their diagonal
Jacobian for a range of samples, and the constraints (end stops, floors). The solver composes
them into its step; the model says nothing about the method.

Data layout (structure of arrays, the sample index innermost): states ``x[i, s]``, per-sample
parameters ``p[row, s]`` (the rows the model names), shared constants ``c[j]``, the inputs of
the step ``u[m]`` (crisp, the same for every sample). The compiled functions, all
``inline="always"`` so that the solver's loops over samples specialize and vectorize:

- ``accel(x, p, c, u, a, b, f, jac, work)``: for every sample s in [a, b) and every state i
  of the kick group, the rate ``f[i, s - a]`` and ``jac[i, s - a] = d f_i / d x_i``;
- ``rates(x, p, c, u, dt, a, b, f, jac, work)``: the same for the drift group, over a drift
  of ``dt`` with the kick group frozen (a model may evaluate where that drift is second-order
  accurate, such as a volume at the drift's mid position);
- ``bound(x, c, dt, a, b)``: constraints on the kick group before a drift of dt (a velocity
  that would carry the position through an end stop);
- ``constrain(x, c, a, b)``: the constraints after a drift (stops, floors).

``work`` is scratch of ``n_work`` rows of the block's length.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CrispModel:
    """A model's crisp right-hand side for the ensemble of samples (module docstring)."""

    #: the per-sample parameter rows, in the order of ``p``'s rows
    rows: tuple[str, ...]
    kick: tuple[int, ...]
    drift: tuple[int, ...]
    accel: Any
    rates: Any
    bound: Any
    constrain: Any
    #: ``pack(params, values, r, picks, dt) -> (p, c)``: per-sample rows from the sampled
    #: values (name -> (S,) array; parameters not sampled take their nominal value), the
    #: samples' alpha levels r (S,) and signum picks (S, m) (each row per sample: the rows
    #: of a sample do not depend on the others); the shared constants, from the parameters
    #: alone (designs of the same parameters share them, so samples move between ensembles)
    pack: Callable[[Any, Mapping[str, np.ndarray], np.ndarray, np.ndarray, float], tuple]
    n_work: int = 1
    #: states whose diagonal Jacobian is 0 (the position): updated as ``x + h f``
    plain: tuple[int, ...] = ()
    #: the samples' step (s) unless one is given: the largest at which the solver's step
    #: stays within 1 % of each state's range of an independent stiff reference
    default_dt: float = 1e-3


def rows_from(
    params: Any, names: tuple[str, ...], values: Mapping[str, np.ndarray], size: int
) -> dict[str, np.ndarray]:
    """One (S,) row per name: the sampled values, or the parameter's nominal value."""
    return {
        n: np.asarray(values[n], dtype=float)
        if n in values
        else np.full(size, params.nominal(n), dtype=float)
        for n in names
    }


@njit(cache=True, inline="always", error_model="numpy")
def no_bound(x, c, dt, a, b):
    """A ``bound`` that changes nothing."""
    return


@njit(cache=True, inline="always", error_model="numpy")
def no_constraint(x, c, a, b):
    """A ``constrain`` that changes nothing."""
    return
