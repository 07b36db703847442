"""Physical sense of a configuration: bounds on state magnitudes, and the trial tick.

A value can pass its range and still make no physical sense (``initial_velocity`` 1e308 m/s),
and some parameters have no upper bound that can be known in advance (a ``mass`` or a
``bulk_modulus`` is only too small or too large for a given step ``dt``). Two checks keep the
device alive:

- :func:`check_magnitudes`: every state value (the initial trapezoids, and the state after
  a trial) within :data:`MAGNITUDE` of its unit;
- :func:`trial`: the configuration is run on a copy of the state for one tick (at most
  TRIAL_STEPS steps) with the inputs held, once with the current inputs and once with each
  extreme valve voltage, before it is accepted; a divergence or a state beyond
  :data:`MAGNITUDE` rejects it with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.models.base import ModelSpec

#: the largest magnitude of a state of this SI unit in a run that makes physical sense:
#: a 1 km stroke, 1 km/s (hydraulic pistons move at metres per second), 10 GPa (fourteen
#: times the 700 MPa of the strongest industrial hydraulics); units not listed are unbounded
MAGNITUDE: Mapping[str, float] = {"m": 1e3, "m/s": 1e3, "Pa": 1e10}
#: the most steps of one trial run (a tick with more substeps is tried for this many)
TRIAL_STEPS = 1000


def check_magnitudes(model: ModelSpec, initial: Mapping[str, Any]) -> None:
    """InvalidInputError when a point of an initial value is beyond its unit's magnitude."""
    for info in model.states:
        bound = MAGNITUDE.get(info.unit)
        v = initial.get(info.name)
        if bound is None or v is None:
            continue
        pts = np.atleast_1d(np.asarray(v, dtype=float))
        if np.any(np.abs(pts) > bound):
            raise InvalidInputError(
                f"initial_{info.name} = {v!r} {info.unit} makes no physical sense: "
                f"|value| must be <= {bound:g} {info.unit}"
            )


def _beyond(model: ModelSpec, x: np.ndarray) -> str | None:
    for i, info in enumerate(model.states):
        bound = MAGNITUDE.get(info.unit)
        if bound is None:
            continue
        peak = float(np.max(np.abs(x[i])))
        if peak > bound:
            return f"{info.name} reaches {peak:.3g} {info.unit} (more than {bound:g})"
    return None


def input_cases(inputs: Sequence[float], u_max: float) -> list[np.ndarray]:
    """The inputs to try: as given, then the valve voltage at +u_max and -u_max."""
    base = np.asarray(inputs, dtype=float)
    cases = [base.copy()]
    for u in (u_max, -u_max):
        c = base.copy()
        c[0] = u
        cases.append(c)
    return cases


def trial(cfg: Any, start: Any, inputs: Sequence[float], what: str) -> None:
    """Run ``cfg`` (a :class:`~.config.Config`) for one tick with each of
    :func:`input_cases`, on copies: from the state of the Stepper ``start`` (a live change)
    or from the initial state (``start`` None: a start or a reset). InvalidInputError
    naming ``what`` when a run diverges or leaves :data:`MAGNITUDE`; nothing is changed."""
    n = min(cfg.substeps, TRIAL_STEPS)
    for case in input_cases(inputs, float(cfg.values["max_valve_voltage"])):
        st = cfg.make_stepper() if start is None else cfg.continue_stepper(start)
        first = st.step_index
        u = f"U = {case[0]:g}"
        try:
            err = st.advance_held(n, case)
        except Exception as exc:  # a model hook that raises: the configuration cannot run
            raise InvalidInputError(
                f"{what}: the model fails within one tick ({u}): {exc}"
            ) from None
        if err is not None:
            raise InvalidInputError(
                f"{what}: the model diverges within one tick ({u}: {err.state} is not finite "
                f"after {st.step_index - first + 1} of {n} steps)"
            )
        beyond = _beyond(cfg.model, st.x)
        if beyond is not None:
            raise InvalidInputError(f"{what}: within one tick ({u}) {beyond}")
