"""Dry friction's crisp right-hand side, one trajectory per sample (the attainable set).

``y' = v``, ``v' = u + d - a v - mu S(v) - y`` with the sample's a, mu, d and S the point
``lo + pick (hi - lo)`` of the r-cut of the fuzzy signum at the sample's own velocity
(:mod:`.dry_friction`). Kick group: the velocity; drift group: the position
(:mod:`.crisp`). No constraints.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy.signum import sgn_pick
from fuzzy_hdc_ros.models.crisp import CrispModel, no_bound, no_constraint, rows_from

Y, V = 0, 1
ROWS = ("a", "mu", "disturbance_spread", "friction_sign", "level")
A, MU, D, PICK, LEVEL = range(len(ROWS))
C_EPS, C_INV_EPS, C_DELTA = 0, 1, 2


def pack(
    params, values: Mapping[str, np.ndarray], r: np.ndarray, picks: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample rows (len(ROWS), S) and the constants ``[eps, 1/eps, delta]``."""
    rows = rows_from(params, ROWS[:3], values, len(r))
    rows["friction_sign"] = picks[:, 0]
    rows["level"] = np.asarray(r, dtype=float)
    p = np.ascontiguousarray(np.stack([rows[n] for n in ROWS]), dtype=float)
    inv_eps = 1.0 / params.eps if params.eps > 0 else 0.0
    return p, np.array([params.eps, inv_eps, params.delta])


@njit(cache=True, inline="always", error_model="numpy")
def accel(x, p, c, u, a, b, f, jac, work):
    """v' and d v'/d v."""
    eps, inv_eps, delta, uu = c[C_EPS], c[C_INV_EPS], c[C_DELTA], u[0]
    for s in range(a, b):
        sg, dsg = sgn_pick(x[V, s], eps, inv_eps, delta, p[LEVEL, s], p[PICK, s])
        f[V, s - a] = uu + p[D, s] - p[A, s] * x[V, s] - p[MU, s] * sg - x[Y, s]
        jac[V, s - a] = -p[A, s] - p[MU, s] * dsg


@njit(cache=True, inline="always", error_model="numpy")
def rates(x, p, c, u, dt, a, b, f, jac, work):
    """y' = v."""
    for s in range(a, b):
        f[Y, s - a] = x[V, s]
        jac[Y, s - a] = 0.0


bound = no_bound
constrain = no_constraint

CRISP = CrispModel(
    rows=ROWS,
    kick=(V,),
    drift=(Y,),
    accel=accel,
    rates=rates,
    bound=bound,
    constrain=constrain,
    pack=pack,
    n_work=1,
    plain=(Y,),
)
