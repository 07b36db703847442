"""``joint_states`` effort: the force the actuator puts on the piston, per model.

A model module may define ``hydraulic_force(params, x) -> float`` (x: the (n, K, 2) state):
the cylinder's ``A_A p_A - A_B p_B`` at the core midpoints. A model without it (dry friction,
no pressures) reports the driving input u of its equation (unit mass), the analogue of the
hydraulic force.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device.spec import model_module
from fuzzy_hdc_ros.models.base import ModelSpec

#: effort(x, inputs) -> float
Effort = Callable[[np.ndarray, np.ndarray], float]


def effort_function(model: ModelSpec, params: Any) -> Effort:
    """The effort of ``model`` as a function of the state and the applied inputs."""
    fn = getattr(model_module(model.name), "hydraulic_force", None)
    if fn is not None:
        return lambda x, u: float(fn(params, x))
    return lambda x, u: float(u[0])
