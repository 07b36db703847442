"""The hydraulic differential servo cylinder of the seed paper's Section 5, corrected.

States ``(position y, velocity v, pressure_a pA, pressure_b pB)``, inputs ``(U, F_d)``::

    y'  = v
    v'  = [A_A pA - A_B pB - F_f(v) - F_d] / m,      A_B = A_A / phi
    pA' = E / V_A(y) * (-A_A v + G a(pA,  x_v) x_v + C_v (p0 + pt - 2 pA) - C_i (pA - pB))
    pB' = E / V_B(y) * (+A_B v - G a(pB, -x_v) x_v + C_v (p0 + pt - 2 pB) + C_i (pA - pB))
    F_f = mu v + Sgn(v) (F_c + F_s exp(-|v| / alpha))
    a(p, U) = R((p0 + pt - 2 p) / 2 * Sgn(U) + (p0 - pt) / 2)
    V_A = V_pipe + A_A y,  V_B = V_pipe + A_B (H - y)

with the sign corrections of docs/HDC.md, every operation level-wise interval arithmetic
(``x - y = x + (-1) y``), ``Sgn`` the fuzzy signum of equation (1) at the core midpoint
(``eps`` for v, ``valve_eps`` for the crisp x_v), and the additions of docs/HDC.md: the
spool position x_v (= U saturated to [-1, 1] without valve dynamics, else the crisp output
of a first- or second-order lag, :func:`valve_spool`), laminar leakage across the valve
lands (C_v) and the piston (C_i), ``R`` linear below ``sqrt_regularization``, volumes
evaluated at y clamped to [0, H], inelastic end stops and a cavitation floor (:func:`post`).

The physical parameters may be fuzzy numbers (``fuzzy=True`` fields, evaluated level-wise
with the interval arithmetic of the state); ``disturbance_spread`` adds a fuzzy number of
force offsets to the commanded F_d (an unknown load). Stroke, valve dynamics and the
numerical settings stay crisp: the stops, the crisp spool state and the regularization need
one value.

Packed parameters (:meth:`HdcParams.pack`, one float64 vector): the head indexed by the
``_NAME`` constants below (crisp values, the exact zero-order-hold discretization of the
valve for the step dt, flags), the K levels from ``_LEVELS``, then one block of K cut pairs
per name in :data:`CUT_NAMES` (``A_B = A_A / phi`` and ``1/m`` derived cut by cut).
The crisp right-hand side of the same equations, for the attainable set's samples, is
:mod:`.hdc_crisp`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.fuzzy.signum import check_signum, sgn_parts
from fuzzy_hdc_ros.models import hdc_crisp, hdc_limits
from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo
from fuzzy_hdc_ros.models.params import (
    FuzzyParams,
    Value,
    check_positive_gap,
    cut_blocks,
    param,
)
from fuzzy_hdc_ros.models.signatures import INPUT_DYNAMICS, POST, RHS

Y, V, PA, PB = 0, 1, 2, 3
#: auxiliary (crisp, unpublished) states: spool position x_v and its rate (1/s)
SPOOL, SPOOL_RATE = 0, 1
VALVE_ORDERS = (0, 1, 2)
#: packed head: _INV_DT = 1/dt; _VORDER = valve_order; _F11.._F22, _G1, _G2: the valve's
#: exact ZOH step ``aux <- F aux + G u``; _LEAKY: a leakage term is nonzero; then the K
#: levels from _LEVELS
(
    _H, _DPLIN, _INV_SQRT_DP, _PMIN, _EPS, _VEPS, _DELTA, _INV_DT, _VORDER,
    _F11, _F12, _F21, _F22, _G1, _G2, _LEAKY, _LEVELS,
) = range(17)  # fmt: skip
#: the cut blocks after the levels: fields of HdcParams, and the derived A_B and 1/m
CUT_NAMES = (
    "piston_area_a", "piston_area_b", "inverse_mass", "bulk_modulus", "pipe_volume",
    "supply_pressure", "tank_pressure", "valve_flow_gain", "viscous_friction",
    "coulomb_friction", "stiction_friction", "stribeck_velocity", "valve_leakage",
    "piston_leakage", "disturbance_spread",
)  # fmt: skip
(
    _AA, _AB, _IM, _E, _VP, _P0, _PT, _G, _MU, _FC, _FS, _ALPHA, _CV, _CI, _FD,
) = range(len(CUT_NAMES))  # fmt: skip
_N_CUTS = len(CUT_NAMES)
#: the signum terms a crisp sample of the attainable set picks a point of
PICKS = ("friction_sign", "valve_sign")


@dataclass(frozen=True)
class HdcParams(FuzzyParams):
    """Physical parameters (SI units) of a 32/22 mm x 200 mm cylinder (sources: docs/HDC.md).

    Fields marked fuzzy take a number or a triangle/trapezoid (3 or 4 numbers)."""

    piston_area_a: Value = param(
        8.04e-4, "m^2", "piston area A_A (32 mm bore)", 0.0, lo_open=True, fuzzy=True
    )
    area_ratio: Value = param(1.90, "1", "phi = A_A / A_B (22 mm rod)", 1.0, fuzzy=True)
    stroke: float = param(0.2, "m", "stroke H; end stops at 0 and H", 0.0, lo_open=True)
    mass: Value = param(20.0, "kg", "moving mass m (piston, rod, load)", 1e-3, 1e6, fuzzy=True)
    bulk_modulus: Value = param(
        1.0e9, "Pa", "effective bulk modulus E (oil with hoses)", 1e6, 1e12, fuzzy=True
    )
    pipe_volume: Value = param(
        5e-5, "m^3", "dead volume per side V_pipe", 0.0, lo_open=True, fuzzy=True
    )
    supply_pressure: Value = param(10e6, "Pa", "supply pressure p0 (absolute)", 0.0, fuzzy=True)
    tank_pressure: Value = param(0.1e6, "Pa", "tank pressure pt (absolute)", 0.0, fuzzy=True)
    valve_flow_gain: Value = param(
        1.8e-7, "m^3/(s Pa^0.5)", "B_v K_v: flow per sqrt(Pa) at U = 1", 0.0, fuzzy=True
    )
    viscous_friction: Value = param(175.0, "N s/m", "viscous friction mu", 0.0, fuzzy=True)
    coulomb_friction: Value = param(120.0, "N", "Coulomb friction F_c", 0.0, fuzzy=True)
    stiction_friction: Value = param(65.0, "N", "static excess F_s (Stribeck)", 0.0, fuzzy=True)
    stribeck_velocity: Value = param(
        0.0174, "m/s", "Stribeck velocity alpha", 0.0, lo_open=True, fuzzy=True
    )
    sqrt_regularization: float = param(
        1e3, "Pa", "R(x) linear for |x| < this pressure drop (0: exact sqrt)", 0.0
    )
    cavitation_pressure: float = param(1e4, "Pa", "floor of the chamber pressures (absolute)", 0.0)
    eps: float = param(1e-3, "m/s", "fuzzy Sgn(v): half-width of the transition", 0.0)
    valve_eps: float = param(0.01, "1", "fuzzy Sgn(U): half-width of the transition", 0.0)
    delta: float = param(0.6, "1", "fuzzy signum: core shrink factor delta", 0.0, 1.0)
    valve_order: float = param(
        0.0, "1", "servo-valve dynamics: 0 none (spool = U), 1 first order, 2 second order", 0, 2
    )
    valve_bandwidth: float = param(
        100.0, "Hz", "valve bandwidth: corner (order 1) or natural (order 2) frequency", 0.0,
        lo_open=True,
    )  # fmt: skip
    valve_damping: float = param(0.7, "1", "valve damping ratio (order 2)", 0.0)
    valve_leakage: Value = param(
        0.0,
        "m^3/(s Pa)",
        "laminar leakage conductance C_v of each valve land at null",
        0.0,
        fuzzy=True,
    )
    piston_leakage: Value = param(
        0.0, "m^3/(s Pa)", "internal leakage conductance C_i across the piston", 0.0, fuzzy=True
    )
    disturbance_spread: Value = param(
        0.0, "N", "unknown load: a fuzzy number of offsets added to the commanded F_d", fuzzy=True
    )

    def _check(self) -> None:
        check_positive_gap(self, "supply_pressure", "tank_pressure")
        pt_lo, _ = self.support("tank_pressure")
        if self.cavitation_pressure > pt_lo:
            raise InvalidInputError(
                f"cavitation_pressure ({self.cavitation_pressure:g} Pa) must be <= "
                f"tank_pressure ({pt_lo:g} Pa)"
            )
        check_signum(self.eps, self.delta, allow_crisp=True)
        check_signum(self.valve_eps, self.delta, allow_crisp=True)
        if self.valve_order not in VALVE_ORDERS:
            raise InvalidInputError(f"valve_order must be 0, 1 or 2, got {self.valve_order:g}")

    @functools.cached_property
    def piston_area_b(self) -> float:
        """A_B = A_A / phi at the nominal values."""
        return self.nominal("piston_area_a") / self.nominal("area_ratio")

    @functools.cached_property
    def nominal_areas(self) -> tuple[float, float]:
        """``(A_A, A_B)`` at the nominal values, worked out once (every tick's effort)."""
        return self.nominal("piston_area_a"), self.piston_area_b

    def _derived_cuts(self, levels: np.ndarray) -> dict[str, np.ndarray]:
        """Cuts of A_B = A_A / phi and 1/m (positive intervals: ends divide crosswise)."""
        aa, phi, m = (self.cut(n, levels) for n in ("piston_area_a", "area_ratio", "mass"))
        return {
            "piston_area_b": np.stack([aa[:, 0] / phi[:, 1], aa[:, 1] / phi[:, 0]], axis=1),
            "inverse_mass": np.stack([1.0 / m[:, 1], 1.0 / m[:, 0]], axis=1),
        }

    def pack(self, levels: np.ndarray, dt: float) -> np.ndarray:
        """The kernel's vector for the levels and the step dt (layout: module docstring)."""
        levels = np.asarray(levels, dtype=float)
        dp = self.sqrt_regularization
        zoh = valve_step(self, dt)
        leaky = any(v != 0.0 for n in ("valve_leakage", "piston_leakage") for v in self.support(n))
        head = [
            self.stroke, dp, 1.0 / math.sqrt(dp) if dp > 0 else 0.0, self.cavitation_pressure,
            self.eps, self.valve_eps, self.delta, 1.0 / dt, self.valve_order, *zoh,
            1.0 if leaky else 0.0,
        ]  # fmt: skip
        assert len(head) == _LEVELS
        derived = self._derived_cuts(levels)
        blocks = []
        for name in CUT_NAMES:
            if name in derived:
                blocks.append(derived[name].ravel())
            else:
                blocks.append(cut_blocks(self, (name,), levels))
        return np.concatenate([head, levels, *blocks]).astype(float)


def hydraulic_force(params: HdcParams, x: np.ndarray) -> float:
    """``A_A pA - A_B pB`` at the core midpoints and the nominal areas (joint_states effort)."""
    pa, pb = x[PA, -1].tolist(), x[PB, -1].tolist()
    aa, ab = params.nominal_areas
    return 0.5 * aa * (pa[0] + pa[1]) - 0.5 * ab * (pb[0] + pb[1])


def valve_step(params: HdcParams, dt: float) -> tuple[float, ...]:
    """Exact zero-order-hold step of the valve over dt: ``(F11, F12, F21, F22, G1, G2)`` with
    ``[x_v, x_v'] <- F [x_v, x_v'] + G u`` for the command u held over the step.

    Order 1, ``x_v' = w (u - x_v)`` (w = 2 pi valve_bandwidth): ``F11 = exp(-w dt)``,
    ``G1 = 1 - F11``. Order 2, ``x_v'' = w^2 (u - x_v) - 2 zeta w x_v'``:
    ``F = expm(A dt) = exp(s dt) (C I + S (A - s I))`` with ``s = -zeta w``,
    ``q^2 = w^2 (zeta^2 - 1)``, C, S = cosh(q dt), sinh(q dt)/q (cos, sin/w_d for an
    underdamped valve); ``G = (I - F) [1, 0]^T`` (the step response: u = 1 is the fixed
    point [1, 0]). Order 0: zeros (the hook does nothing).
    """
    order = params.valve_order
    if order == 0:
        return (0.0,) * 6
    w = 2.0 * math.pi * params.valve_bandwidth
    if order == 1:
        f11 = math.exp(-w * dt)
        return (f11, 0.0, 0.0, 0.0, 1.0 - f11, 0.0)
    zeta = params.valve_damping
    z = (w * dt) ** 2 * (zeta * zeta - 1.0)  # (q dt)^2, either sign
    if abs(z) < 1e-6:  # series of cosh and sinh(x)/x in x^2 (exact to round-off here)
        c = 1.0 + z / 2.0 + z * z / 24.0
        s_dt = 1.0 + z / 6.0 + z * z / 120.0
    elif z > 0.0:
        c = math.cosh(math.sqrt(z))
        s_dt = math.sinh(math.sqrt(z)) / math.sqrt(z)
    else:
        c = math.cos(math.sqrt(-z))
        s_dt = math.sin(math.sqrt(-z)) / math.sqrt(-z)
    e = math.exp(-zeta * w * dt)
    sd = s_dt * dt  # S
    f11 = e * (c + sd * zeta * w)
    f12 = e * sd
    f21 = -e * sd * w * w
    f22 = e * (c - sd * zeta * w)
    return (f11, f12, f21, f22, 1.0 - f11, -f21)


def balance_pressures(params: HdcParams) -> tuple[float, float]:
    """Chamber pressures of zero hydraulic force (``pA A_A = pB A_B``) on the extension
    orifice characteristic (``pB - pt = (p0 - pA) / phi^2``, the flow ratio of a slowly
    extending piston): ``pA = (p0 + phi^2 pt) / (phi^3 + 1)``, ``pB = phi pA`` (nominal
    values of fuzzy parameters)."""
    phi, p0, pt = (params.nominal(n) for n in ("area_ratio", "supply_pressure", "tank_pressure"))
    pa = (p0 + phi * phi * pt) / (phi**3 + 1.0)
    return pa, phi * pa


def default_initial(params: HdcParams) -> dict[str, float]:
    """Crisp initial state: mid-stroke, at rest, pressures at :func:`balance_pressures`."""
    pa, pb = balance_pressures(params)
    return {"position": 0.5 * params.stroke, "velocity": 0.0, "pressure_a": pa, "pressure_b": pb}


def check_initial(params: HdcParams, values: Mapping[str, float | Sequence[float]]) -> None:
    """Reject initial values outside the physical domain: position in [0, H], pressures
    >= cavitation_pressure, everything finite (every point of a trapezoid)."""
    for name, v in values.items():
        pts = [float(v)] if np.isscalar(v) else [float(p) for p in v]
        if not all(math.isfinite(p) for p in pts):
            raise InvalidInputError(f"initial {name} must be finite, got {v!r}")
        if name == "position" and not all(0.0 <= p <= params.stroke for p in pts):
            raise InvalidInputError(
                f"initial position {v!r} m is outside the stroke [0, {params.stroke:g}] m"
            )
        if name.startswith("pressure") and min(pts) < params.cavitation_pressure:
            raise InvalidInputError(
                f"initial {name} {v!r} Pa is below cavitation_pressure "
                f"({params.cavitation_pressure:g} Pa)"
            )


@njit(cache=True, inline="always")
def _cut(params, block, j, k):
    """The (lo, hi) cut of the parameter block ``block`` (index in CUT_NAMES) at level j.

    The index is unsigned: numba compiles a signed index with a negative-index wrap-around
    per read (likewise :func:`_level`).
    """
    i = np.uint64(_LEVELS + k + 2 * (block * k + j))
    return params[i], params[i + np.uint64(1)]


@njit(cache=True, inline="always")
def _ends(x, i, j):
    """The cut of state i at level j."""
    return x[i, j, 0], x[i, j, 1]


@njit(cache=True, inline="always")
def _level(params, j):
    """The alpha level of level j."""
    return params[np.uint64(_LEVELS + j)]


@njit(cache=True, inline="always")
def _exp_new(arg, last_arg, last_e):
    """``(exp(arg), arg, exp(arg))`` with exp run only when it must: 1 for an exponent of 0
    and ``last_e`` for ``last_arg`` again (the bits that exp returns); the last two are
    the (exponent, result) to remember."""
    if arg == 0.0:
        return 1.0, last_arg, last_e
    if arg != last_arg:
        e = math.exp(arg)
        return e, arg, e
    return last_e, last_arg, last_e


@njit(cache=True, inline="always")
def _stribeck(x, params, out, k, sv, sa, sb, sc):
    """``exp(-|v| / alpha)`` of every level into out[V] (as :func:`~.interval.exp_neg`),
    for the signum of v given as :func:`~.signum.sgn_parts`.

    exp runs only for new exponents (:func:`_exp_new`: the other end of the level, or an
    end of the level before), so a crisp or stopped velocity costs one or none per level.
    The low end is not evaluated where it cannot reach the result: where the fuzzy signum's
    cut has 0 strictly inside, ``Sgn (F_c + F_s e)`` is the cut times its upper end (both
    products nonzero), and any factor in ``[0, e_hi]`` gives the same bits; it is stored
    as e_hi there.
    """
    delta = params[_DELTA]
    last_arg, last_e = 0.0, 1.0
    for j in range(k):
        vlo, vhi = _ends(x, V, j)
        m_lo, m_hi = iv.iabs(vlo, vhi)
        al_lo, al_hi = _cut(params, _ALPHA, j, k)
        arg_hi = -m_lo / al_hi  # the high end exp(-lo / s_hi)
        arg_lo = -m_hi / al_lo
        e_hi, last_arg, last_e = _exp_new(arg_hi, last_arg, last_e)
        lo_needed = arg_lo != arg_hi
        if lo_needed and sv == 0:
            w = delta * _level(params, j) * sc
            g_hi = _cut(params, _FC, j, k)[1] + _cut(params, _FS, j, k)[1] * e_hi
            lo_needed = not ((sa + w) * g_hi < 0.0 and (sb - w) * g_hi > 0.0)
        e_lo = e_hi
        if lo_needed:
            e_lo, last_arg, last_e = _exp_new(arg_lo, last_arg, last_e)
        out[V, j, 0] = e_lo
        out[V, j, 1] = e_hi


@njit(cache=True, inline="always")
def _acceleration(x, inputs, params, out, k, sv, sa, sb, sc):
    """out[V]: ``[A_A pA - A_B pB - F_f(v) - F_d] / m`` of every level, for the signum of v
    given as :func:`~.signum.sgn_parts`; out[V] holds the Stribeck factors on entry
    (:func:`_stribeck`)."""
    delta, fd = params[_DELTA], inputs[1]
    for j in range(k):
        vlo, vhi = _ends(x, V, j)
        e_lo, e_hi = _ends(out, V, j)
        fc_lo, fc_hi = _cut(params, _FC, j, k)
        fs_lo, fs_hi = _cut(params, _FS, j, k)
        g_lo = fc_lo + fs_lo * e_lo  # F_c, F_s >= 0 and 0 < e <= 1
        g_hi = fc_hi + fs_hi * e_hi
        if sv > 0:
            f_lo, f_hi = g_lo, g_hi
        elif sv < 0:
            f_lo, f_hi = -g_hi, -g_lo
        else:
            w = delta * _level(params, j) * sc
            f_lo, f_hi = iv.mul(sa + w, sb - w, g_lo, g_hi)
        # F_f = mu v + Sgn(v) (F_c + F_s e); hydraulic force A_A pA - A_B pB
        mu_lo, mu_hi = _cut(params, _MU, j, k)
        mv_lo, mv_hi = iv.mul(mu_lo, mu_hi, vlo, vhi)
        ff_lo = mv_lo + f_lo
        ff_hi = mv_hi + f_hi
        aa_lo, aa_hi = _cut(params, _AA, j, k)
        ab_lo, ab_hi = _cut(params, _AB, j, k)
        pa_lo, pa_hi = _ends(x, PA, j)
        pb_lo, pb_hi = _ends(x, PB, j)
        fh_lo = aa_lo * pa_lo - ab_hi * pb_hi  # areas and pressures >= 0
        fh_hi = aa_hi * pa_hi - ab_lo * pb_lo
        d_lo, d_hi = _cut(params, _FD, j, k)
        # F_d plus the fuzzy spread; skipped when exactly 0 (bit for bit the crisp load)
        fd_lo = fd if d_lo == 0.0 else fd + d_lo
        fd_hi = fd if d_hi == 0.0 else fd + d_hi
        im_lo, im_hi = _cut(params, _IM, j, k)
        out[V, j, 0], out[V, j, 1] = iv.mul(
            fh_lo - ff_hi - fd_hi, fh_hi - ff_lo - fd_lo, im_lo, im_hi
        )


@njit(cache=True, inline="always")
def _valve_flow(plo, phi, u, sign, s_lo, s_hi, j, k, params):
    """Cut of ``G a(p, u) u`` for the crisp (saturated) voltage u: interval arithmetic.

    ``sign`` is Sgn(u) when it is crisp (+1 or -1), 0 when it is fuzzy (|u| < valve_eps);
    then ``[s_lo, s_hi]`` is its cut at this level.
    """
    p0_lo, p0_hi = _cut(params, _P0, j, k)
    pt_lo, pt_hi = _cut(params, _PT, j, k)
    if sign > 0:  # (p0 + pt - 2p)/2 + (p0 - pt)/2 = p0 - p, decreasing in p
        x_lo, x_hi = p0_lo - phi, p0_hi - plo
    elif sign < 0:  # -(p0 + pt - 2p)/2 + (p0 - pt)/2 = p - pt
        x_lo, x_hi = plo - pt_hi, phi - pt_lo
    else:
        mid_lo = 0.5 * (p0_lo + pt_lo)
        mid_hi = 0.5 * (p0_hi + pt_hi)
        x_lo, x_hi = iv.mul(mid_lo - phi, mid_hi - plo, s_lo, s_hi)
        x_lo += 0.5 * (p0_lo - pt_hi)
        x_hi += 0.5 * (p0_hi - pt_lo)
    dp, inv_sqrt_dp = params[_DPLIN], params[_INV_SQRT_DP]
    a_lo = iv.signed_sqrt(x_lo, dp, inv_sqrt_dp)
    a_hi = a_lo if x_hi == x_lo else iv.signed_sqrt(x_hi, dp, inv_sqrt_dp)
    g_lo, g_hi = _cut(params, _G, j, k)
    c_lo, c_hi = iv.scale(u, g_lo, g_hi)  # G u, G >= 0
    return iv.mul(c_lo, c_hi, a_lo, a_hi)


@njit(cache=True, inline="always")
def _pressure_rate(x, inputs, params, side, out, k):
    """out[side] (PA or PB): ``E / V(y) * (flow into the chamber)`` of every level."""
    u = min(max(inputs[0], -1.0), 1.0)
    h, delta = params[_H], params[_DELTA]
    leaky = params[_LEAKY] != 0.0  # the leak-free model skips those terms
    su, sa, sb, sc = sgn_parts(u, params[_VEPS])
    a = _AA if side == PA else _AB
    l_lo = l_hi = 0.0
    sg_lo = sg_hi = 0.0
    # a closed valve of the leak-free model passes no oil: the flow's products are zeros
    # whose sign the sum loses (it adds 0.0), the same bits for finite pressures
    closed = u == 0.0 and not leaky
    for j in range(k):
        if su == 0:
            w = delta * _level(params, j) * sc
            sg_lo, sg_hi = sa + w, sb - w
        vlo, vhi = _ends(x, V, j)
        y_lo, y_hi = _ends(x, Y, j)
        # volumes at y clamped to the stroke: always >= V_pipe > 0
        ylo = min(max(y_lo, 0.0), h)
        yhi = min(max(y_hi, 0.0), h)
        palo, pahi = _ends(x, PA, j)
        pblo, pbhi = _ends(x, PB, j)
        e_lo, e_hi = _cut(params, _E, j, k)
        vp_lo, vp_hi = _cut(params, _VP, j, k)
        ar_lo, ar_hi = _cut(params, a, j, k)
        av_lo, av_hi = iv.mul(ar_lo, ar_hi, vlo, vhi)
        # the chamber's pressure, and the valve seen from it (B: -U, the sign's cut negated);
        # each side is one choice here, so that the helpers below compile once per side
        if side == PA:
            p_lo, p_hi, ui, si, s_lo, s_hi = palo, pahi, u, su, sg_lo, sg_hi
        else:
            p_lo, p_hi, ui, si, s_lo, s_hi = pblo, pbhi, -u, -su, -sg_hi, -sg_lo
        q_lo = q_hi = 0.0
        if not closed:
            q_lo, q_hi = _valve_flow(p_lo, p_hi, ui, si, s_lo, s_hi, j, k, params)
        if leaky:
            cv_lo, cv_hi = _cut(params, _CV, j, k)
            ci_lo, ci_hi = _cut(params, _CI, j, k)
            p0_lo, p0_hi = _cut(params, _P0, j, k)
            pt_lo, pt_hi = _cut(params, _PT, j, k)
            ps_lo, ps_hi = p0_lo + pt_lo, p0_hi + pt_hi
            # C_v (p0 + pt - 2 p) into the chamber; C_i (pA - pB), the leak from A to B
            c_lo, c_hi = iv.mul(cv_lo, cv_hi, ps_lo - 2.0 * p_hi, ps_hi - 2.0 * p_lo)
            i_lo, i_hi = iv.mul(ci_lo, ci_hi, palo - pbhi, pahi - pblo)
            l_lo = c_lo - i_hi if side == PA else c_lo + i_lo
            l_hi = c_hi - i_lo if side == PA else c_hi + i_hi
        if side == PA:  # flow into A: G a(pA, U) U + leakage - A_A v; V_A = V_p + A_A y
            n_lo, n_hi = q_lo + l_lo - av_hi, q_hi + l_hi - av_lo
            z_lo, z_hi = ylo, yhi
        else:  # flow into B: A_B v + G a(pB, -U) (-U) + leakage; V_B = V_p + A_B (H - y)
            n_lo, n_hi = av_lo + q_lo + l_lo, av_hi + q_hi + l_hi
            z_lo, z_hi = h - yhi, h - ylo
        d_lo, d_hi = iv.div_pos(n_lo, n_hi, vp_lo + ar_lo * z_lo, vp_hi + ar_hi * z_hi)
        out[side, j, 0], out[side, j, 1] = iv.mul(e_lo, e_hi, d_lo, d_hi)


@njit(RHS, cache=True, error_model="numpy")
def rhs(t, x, inputs, params, comp, out):
    """Level-wise right-hand side of the cylinder (all components if comp < 0).

    Every parameter is its cut at the level (crisp: a degenerate cut). Scalar indexing
    only: no array views or temporaries (reference-count atomics per step). The body is
    here, not in an inlined helper: numba's inliner copies a callee's IR at a cost that grows
    with its blocks times its variables, the largest part of this function's first compile.
    """
    k = x.shape[1]
    if comp < 0 or comp == Y:
        for j in range(k):
            out[Y, j, 0], out[Y, j, 1] = _ends(x, V, j)
    if comp < 0 or comp == V:
        # the Stribeck factors first, into out[V]: the loop of the acceleration then has no
        # function call (around which every live float would be spilled)
        vbar = 0.5 * (x[V, k - 1, 0] + x[V, k - 1, 1])
        sv, sa, sb, sc = sgn_parts(vbar, params[_EPS])
        _stribeck(x, params, out, k, sv, sa, sb, sc)
        _acceleration(x, inputs, params, out, k, sv, sa, sb, sc)
    if comp < 0 or comp == PA:
        _pressure_rate(x, inputs, params, PA, out, k)
    if comp < 0 or comp == PB:
        _pressure_rate(x, inputs, params, PB, out, k)


@njit(POST, cache=True)
def post(x, params, comp):
    """End stops and cavitation floor; returns the number of corrected cut endpoints.

    ``comp`` is the component just updated: V (the velocity bound, before the pressures use
    the velocity), Y (the last component of the step: everything) or -1 (everything, after
    an explicit step); PA or PB floor that pressure alone (unused by the kernel, see
    ``post_after``). The constraints:

    - position: cuts clamped into [0, H];
    - velocity: the stop as a velocity bound. The next position update ``y + dt v`` must keep
      the core inside the stroke, so every velocity cut is clamped into
      ``[-y_c- / dt, (H - y_c+) / dt]`` with ``[y_c-, y_c+]`` the core position cut. At a
      stop the bound into the wall is 0 (inelastic stop: the velocity into the wall is
      removed); on the way to a stop the last step lands exactly on it. The pressures are
      updated with this velocity, so ``A dt v`` is exactly the volume swept in the step, at
      rest and in the impact step (oil is conserved);
    - pressures: cuts below the cavitation pressure are raised to it.

    All maps are monotone and applied to every level with bounds taken from the core, so
    ordered nested cuts stay ordered and nested. Cuts are nested (the solver's invariant), so
    when the support (level 0) satisfies a bound every cut does, and the levels are skipped.
    """
    k = x.shape[1]
    h = params[_H]
    n = 0
    end = comp <= Y  # -1 (all) or the position, the last component of a step
    if end and (x[Y, 0, 0] < 0.0 or x[Y, 0, 1] > h):
        for j in range(k):
            for b in range(2):
                y = x[Y, j, b]
                if y < 0.0:
                    x[Y, j, b] = 0.0
                    n += 1
                elif y > h:
                    x[Y, j, b] = h
                    n += 1
    v_min = -x[Y, k - 1, 0] * params[_INV_DT]
    v_max = (h - x[Y, k - 1, 1]) * params[_INV_DT]
    if (end or comp == V) and (x[V, 0, 0] < v_min or x[V, 0, 1] > v_max):
        for j in range(k):
            for b in range(2):
                v = x[V, j, b]
                if v < v_min:
                    x[V, j, b] = v_min
                    n += 1
                elif v > v_max:
                    x[V, j, b] = v_max
                    n += 1
    if end or comp >= PA:
        pmin = params[_PMIN]
        for i in range(PA, PB + 1):
            if (end or comp == i) and x[i, 0, 0] < pmin:
                for j in range(k):
                    for b in range(2):
                        if x[i, j, b] < pmin:
                            x[i, j, b] = pmin
                            n += 1
    return n


def _valve_dynamics_on(params: HdcParams) -> bool:
    return params.valve_order != 0


@njit(INPUT_DYNAMICS, cache=True)
def valve_spool(inputs, aux, params):
    """Servo-valve dynamics: the rhs sees the spool position x_v instead of the command U.

    The command is saturated to [-1, 1] and held over the step; ``aux = [x_v, x_v']`` is
    advanced by the exact zero-order-hold step of :func:`valve_step`, so sampled step
    responses are the analytic ones to round-off. The step's flows use x_v at its start.
    ``valve_order = 0``: nothing happens (x_v = U). A non-finite command is passed on
    unchanged (the rhs and the divergence check handle it).
    """
    if params[_VORDER] == 0.0:
        return
    u = inputs[0]
    if not math.isfinite(u):
        return
    u = min(max(u, -1.0), 1.0)
    xs = aux[SPOOL]
    xr = aux[SPOOL_RATE]
    inputs[0] = xs
    aux[SPOOL] = params[_F11] * xs + params[_F12] * xr + params[_G1] * u
    aux[SPOOL_RATE] = params[_F21] * xs + params[_F22] * xr + params[_G2] * u


MODEL = ModelSpec(
    name="hdc",
    states=(
        StateInfo("position", "m"),
        StateInfo("velocity", "m/s"),
        StateInfo("pressure_a", "Pa"),
        StateInfo("pressure_b", "Pa"),
    ),
    inputs=("U", "F_d"),
    rhs=rhs,
    post=post,
    params_type=HdcParams,
    # velocity first, then the pressures with the new (bounded) velocity at the old
    # position, then the position: symplectic in (v, p), and A dt v is the swept volume
    update_order=(V, PA, PB, Y),
    # the velocity bound before the pressures use v; everything else at the end of the step
    post_after=(V, Y),
    default_floors={"position": 1e-4, "velocity": 1e-3, "pressure_a": 1e4, "pressure_b": 1e4},
    default_v_small=5e-3,
    default_dt=1e-5,
    default_method="semi-implicit",
    # the clamps of post() make cuts degenerate (equal across levels); branch (ii) then fails
    # the nesting test and branch (i) would grow the widths without bound (docs/HDC.md)
    default_fallback="g-difference",
    check_initial=check_initial,
    input_dynamics=valve_spool,
    aux_names=("spool_position", "spool_rate"),
    aux_active=_valve_dynamics_on,
    picks=PICKS,
    crisp=hdc_crisp.CRISP,
    step_limits=hdc_limits.step_limits,
    physical_ranges=hdc_limits.physical_ranges,
    range_memory=hdc_limits.range_memory,
)
