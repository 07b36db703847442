"""Dry friction, the seed paper's equation (2): ``y'' + a y' + mu Sgn(y') + y = u(t)``.

As a system: ``y' = v``, ``v' = u - a v - mu Sgn(v) - y`` with the fuzzy signum of
equation (1) evaluated at the core midpoint of v. Defaults are the paper's Section 4 values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.signum import check_signum, sgn_cut
from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo, param
from fuzzy_hdc_ros.models.signatures import RHS, no_post

#: packed parameter layout: [a, mu, eps, delta, r_0, ..., r_{K-1}]
_A, _MU, _EPS, _DELTA, _LEVELS = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class DryFrictionParams:
    """The paper's Section 4 values; eps = 0 gives the crisp sign (the conclusions' test)."""

    a: float = param(1.0, "1/s", "viscous damping coefficient a", 0.0)
    mu: float = param(0.4, "m/s^2", "dry friction level mu", 0.0)
    eps: float = param(1e-4, "m/s", "fuzzy signum: half-width of the transition in v", 0.0)
    delta: float = param(0.6, "1", "fuzzy signum: core shrink factor delta", 0.0, 1.0)

    def __post_init__(self) -> None:
        for name in ("a", "mu", "eps", "delta"):
            if not math.isfinite(getattr(self, name)):
                raise InvalidInputError(f"{name} must be finite, got {getattr(self, name)}")
        if self.a < 0 or self.mu < 0:
            raise InvalidInputError(f"a and mu must be >= 0, got a={self.a}, mu={self.mu}")
        check_signum(self.eps, self.delta, allow_crisp=True)

    def pack(self, levels: np.ndarray, dt: float) -> np.ndarray:
        """``[a, mu, eps, delta, r_0, ..., r_{K-1}]`` (nothing depends on dt)."""
        return np.concatenate([[self.a, self.mu, self.eps, self.delta], levels]).astype(float)


@njit(RHS, cache=True)
def rhs(t, x, inputs, params, comp, out):
    """y' = v; v' = u - a v - mu Sgn(v) - y, level-wise with x - y = x + (-1) y.

    Written with scalar indexing only (no array views): views cost reference-count
    atomics per step in a kernel that runs millions of steps per second.
    """
    k = x.shape[1]
    if comp != 1:
        for j in range(k):
            out[0, j, 0] = x[1, j, 0]
            out[0, j, 1] = x[1, j, 1]
    if comp != 0:
        a, mu, eps, delta = params[_A], params[_MU], params[_EPS], params[_DELTA]
        u = inputs[0]
        vbar = 0.5 * (x[1, k - 1, 0] + x[1, k - 1, 1])
        for j in range(k):
            s_lo, s_hi = sgn_cut(vbar, eps, delta, params[_LEVELS + j])
            # a, mu >= 0: -a v, -mu S and -y swap their endpoints
            out[1, j, 0] = u - mu * s_hi - a * x[1, j, 1] - x[0, j, 1]
            out[1, j, 1] = u - mu * s_lo - a * x[1, j, 0] - x[0, j, 0]


MODEL = ModelSpec(
    name="dry_friction",
    states=(StateInfo("position", "m"), StateInfo("velocity", "m/s")),
    inputs=("u",),
    rhs=rhs,
    post=no_post,
    params_type=DryFrictionParams,
    update_order=(1, 0),
    post_after=(),  # no constraints: the semi-implicit kernel never calls post
    default_floors={"position": 0.05, "velocity": 0.05},
    default_v_small=0.05,
    default_choice="friction",
    default_dt=1e-5,
)


def default_initial(params: DryFrictionParams) -> dict[str, float]:
    """The paper's crisp initial values y(0) = 0, v(0) = 1."""
    return {"position": 0.0, "velocity": 1.0}
