"""The cylinder's crisp right-hand side, one trajectory per sample (the attainable set).

The equations of :mod:`.hdc` (docs/HDC.md) for crisp values: every parameter is the sample's
value, the friction sign is the point ``lo + pick (hi - lo)`` of the r-cut of the fuzzy
signum at the sample's own velocity (and likewise the valve sign at the crisp spool
position), the volumes at the position clamped to the stroke. Kick group: the velocity; drift
group: position and both pressures (:mod:`.crisp`). With every rate goes its diagonal
Jacobian (friction against velocity, each orifice and leak against its own pressure), which
the solver's step uses to stay stable where those terms are stiff.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy.signum import sgn_pick
from fuzzy_hdc_ros.fuzzy.vecmath import exp_neg
from fuzzy_hdc_ros.models.crisp import CrispModel, rows_from

Y, V, PA, PB = 0, 1, 2, 3
#: the per-sample rows: the cut names of the interval model, then the picks and the level
ROWS = (
    "piston_area_a", "piston_area_b", "inverse_mass", "bulk_modulus", "pipe_volume",
    "supply_pressure", "tank_pressure", "valve_flow_gain", "viscous_friction",
    "coulomb_friction", "stiction_friction", "inverse_stribeck_velocity", "valve_leakage",
    "piston_leakage", "disturbance_spread", "friction_sign", "valve_sign", "level",
)  # fmt: skip
(
    AA, AB, IM, E, VP, P0, PT, G, MU, FC, FS, INV_ALPHA, CV, CI, FD, PICK_V, PICK_U, LEVEL,
) = range(len(ROWS))  # fmt: skip
#: shared constants
C_H, C_DPLIN, C_INV_SQRT_DP, C_PMIN, C_EPS, C_INV_EPS, C_VEPS, C_INV_VEPS, C_DELTA, C_LEAKY = range(
    10
)


def pack(
    params, values: Mapping[str, np.ndarray], r: np.ndarray, picks: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample rows (len(ROWS), S) and the shared constants (see module docstring)."""
    s = len(r)
    derived = ("piston_area_b", "inverse_mass", "inverse_stribeck_velocity")
    direct = [n for n in ROWS[: FD + 1] if n not in derived]
    rows = rows_from(params, (*direct, "area_ratio", "mass", "stribeck_velocity"), values, s)
    rows["piston_area_b"] = rows["piston_area_a"] / rows["area_ratio"]
    rows["inverse_mass"] = 1.0 / rows["mass"]
    rows["inverse_stribeck_velocity"] = 1.0 / rows["stribeck_velocity"]
    rows["friction_sign"] = picks[:, 0]
    rows["valve_sign"] = picks[:, 1]
    rows["level"] = np.asarray(r, dtype=float)
    p = np.ascontiguousarray(np.stack([rows[n] for n in ROWS]), dtype=float)
    dp = params.sqrt_regularization
    # from the parameters, not the samples: every design of them shares the constants
    leaky = any(v != 0.0 for n in ROWS[CV : CI + 1] for v in params.trapezoid(n))
    c = np.array([
        params.stroke, dp, 1.0 / math.sqrt(dp) if dp > 0 else 0.0, params.cavitation_pressure,
        params.eps, _inverse(params.eps), params.valve_eps, _inverse(params.valve_eps),
        params.delta, 1.0 if leaky else 0.0,
    ])  # fmt: skip
    return p, c


def _inverse(v: float) -> float:
    return 1.0 / v if v > 0 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _orifice(x, dp, inv_sqrt_dp):
    """R(x) = sign(x) sqrt|x| (linear below dp) and its slope (finite also at 0 with dp = 0)."""
    ax = abs(x)
    lin = ax < dp
    root = math.sqrt(ax)
    val = x * inv_sqrt_dp if lin else (root if x >= 0.0 else -root)
    slope = inv_sqrt_dp if lin else 0.5 / max(root, 1e-150)
    return val, slope


@njit(cache=True, inline="always", error_model="numpy")
def accel(x, p, c, u, a, b, f, jac, work):
    """v' = (A_A pA - A_B pB - F_f(v) - F_d - spread) / m and d v'/d v (module docstring)."""
    eps, inv_eps, delta, fd = c[C_EPS], c[C_INV_EPS], c[C_DELTA], u[1]
    for s in range(a, b):
        v = x[V, s]
        e = exp_neg(-abs(v) * p[INV_ALPHA, s])
        sg, dsg = sgn_pick(v, eps, inv_eps, delta, p[LEVEL, s], p[PICK_V, s])
        g = p[FC, s] + p[FS, s] * e
        ff = p[MU, s] * v + sg * g
        de = -e * p[INV_ALPHA, s] if v > 0.0 else e * p[INV_ALPHA, s]
        dff = p[MU, s] + dsg * g + sg * p[FS, s] * de
        fh = p[AA, s] * x[PA, s] - p[AB, s] * x[PB, s]
        f[V, s - a] = (fh - ff - fd - p[FD, s]) * p[IM, s]
        jac[V, s - a] = -dff * p[IM, s]


@njit(cache=True, inline="always", error_model="numpy")
def rates(x, p, c, u, dt, a, b, f, jac, work):
    """y' = v and both chamber equations, the volumes at the drift's mid position."""
    h = c[C_H]
    dp, inv_sqrt_dp = c[C_DPLIN], c[C_INV_SQRT_DP]
    xv = min(max(u[0], -1.0), 1.0)
    leaky = c[C_LEAKY] != 0.0
    veps, inv_veps, delta = c[C_VEPS], c[C_INV_VEPS], c[C_DELTA]
    for s in range(a, b):
        v = x[V, s]
        ym = min(max(x[Y, s] + 0.5 * dt * v, 0.0), h)
        pa, pb = x[PA, s], x[PB, s]
        su, _ = sgn_pick(xv, veps, inv_veps, delta, p[LEVEL, s], p[PICK_U, s])
        p0, pt = p[P0, s], p[PT, s]
        mid, half = 0.5 * (p0 + pt), 0.5 * (p0 - pt)
        ra, dra = _orifice((mid - pa) * su + half, dp, inv_sqrt_dp)
        rb, drb = _orifice(-(mid - pb) * su + half, dp, inv_sqrt_dp)
        gx = p[G, s] * xv
        qa = gx * ra  # into A: G a(pA, x_v) x_v
        qb = -gx * rb  # into B: G a(pB, -x_v) (-x_v)
        ja = -gx * dra * su
        jb = -gx * drb * su
        if leaky:
            cv, ci = p[CV, s], p[CI, s]
            qi = ci * (pa - pb)
            qa += cv * (p0 + pt - 2.0 * pa) - qi
            qb += cv * (p0 + pt - 2.0 * pb) + qi
            ja -= 2.0 * cv + ci
            jb -= 2.0 * cv + ci
        va = p[VP, s] + p[AA, s] * ym
        vb = p[VP, s] + p[AB, s] * (h - ym)
        e_v = p[E, s] / (va * vb)  # one division for both chambers' E / V
        ka = e_v * vb
        kb = e_v * va
        f[Y, s - a] = v
        jac[Y, s - a] = 0.0
        f[PA, s - a] = ka * (qa - p[AA, s] * v)
        jac[PA, s - a] = ka * ja
        f[PB, s - a] = kb * (qb + p[AB, s] * v)
        jac[PB, s - a] = kb * jb


@njit(cache=True, inline="always", error_model="numpy")
def bound(x, c, dt, a, b):
    """The end stops as a velocity bound: the drift of dt lands on a stop, never beyond."""
    h = c[C_H]
    inv = 1.0 / dt
    for s in range(a, b):
        y = x[Y, s]
        x[V, s] = min(max(x[V, s], -y * inv), (h - y) * inv)


@njit(cache=True, inline="always", error_model="numpy")
def constrain(x, c, a, b):
    """Position inside the stroke, pressures on or above the cavitation floor."""
    h, pmin = c[C_H], c[C_PMIN]
    for s in range(a, b):
        x[Y, s] = min(max(x[Y, s], 0.0), h)
        x[PA, s] = max(x[PA, s], pmin)
        x[PB, s] = max(x[PB, s], pmin)


CRISP = CrispModel(
    rows=ROWS,
    kick=(V,),
    drift=(Y, PA, PB),
    accel=accel,
    rates=rates,
    bound=bound,
    constrain=constrain,
    pack=pack,
    n_work=1,
    plain=(Y,),
    default_dt=1e-4,
)
