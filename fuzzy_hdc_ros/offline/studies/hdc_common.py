"""Shared pieces of the cylinder studies and tests: one run, the analytic steady speed.

The analytic steady state is plain Python (no code shared with the model): the orifice
equations with the exact ``sqrt`` and the force balance at constant speed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams, default_initial
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Solution, Stepper, simulate
from fuzzy_hdc_ros.solver.signals import Signal, parse

MODEL = registry.get("hdc")


def run_hdc(
    params: HdcParams,
    x0: Mapping[str, object],
    u: str | Signal,
    fd: str | Signal = "const:0",
    t_end: float = 0.05,
    dt: float = 1e-5,
    method: str = "semi-implicit",
    k: int = 3,
    rule: str = "floor",
    every: int = 1,
    fallback: str | None = None,
) -> Solution:
    """One cylinder run with the model's default floors and v_small (x0 by state name)."""
    st = stepper(params, x0, dt, method, k, rule, fallback)
    signals = [parse(s) if isinstance(s, str) else s for s in (u, fd)]
    return simulate(st, t_end, signals, every)


def stepper(
    params: HdcParams,
    x0: Mapping[str, object],
    dt: float = 1e-5,
    method: str = "semi-implicit",
    k: int = 3,
    rule: str = "floor",
    fallback: str | None = None,
) -> Stepper:
    """A cylinder Stepper from :func:`fuzzy_hdc_ros.solver.factory.make_stepper`."""
    values = dataclasses.asdict(params)
    return make_stepper(MODEL, k, rule, dt, method, values, dict(x0), fallback=fallback)


def initial(params: HdcParams, position: float) -> dict[str, float]:
    """:func:`default_initial` at another (crisp) position."""
    return default_initial(params) | {"position": position}


def bisect(f, lo: float, hi: float, tol: float = 1e-14) -> float:
    """Root of f in [lo, hi] (f(lo), f(hi) of opposite signs)."""
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
        if abs(hi - lo) < tol:
            break
    return 0.5 * (lo + hi)


def friction_force(p: HdcParams, v: float) -> float:
    """Crisp friction ``mu v + sign(v) (F_c + F_s exp(-|v|/alpha))``."""
    return p.viscous_friction * v + math.copysign(1.0, v) * (
        p.coulomb_friction + p.stiction_friction * math.exp(-abs(v) / p.stribeck_velocity)
    )


def steady_pressures(p: HdcParams, u: float, v: float) -> tuple[float, float]:
    """Chamber pressures of the exact orifice equations at speed v and voltage u:
    extension ``p0 - pA = (A_A v / (G u))^2``, ``pB - pt = (A_B v / (G u))^2``;
    retraction ``pA - pt = (A_A v / (G u))^2``, ``p0 - pB = (A_B v / (G u))^2``."""
    aa, ab, g = p.piston_area_a, p.piston_area_b, p.valve_flow_gain
    p0, pt = p.supply_pressure, p.tank_pressure
    u = min(max(u, -1.0), 1.0)
    da, db = (aa * v / (g * u)) ** 2, (ab * v / (g * u)) ** 2
    return (p0 - da, pt + db) if u > 0 else (pt + da, p0 - db)


def steady_speed(p: HdcParams, u: float, load: float = 0.0) -> float:
    """Constant speed of the crisp cylinder with the exact sqrt (sqrt_regularization = 0)
    under the voltage u and the load ``F_d = load`` (N, opposing extension): the root of
    ``A_A pA - A_B pB - F_f(v) - load`` with the pressures of :func:`steady_pressures`."""
    aa, ab = p.piston_area_a, p.piston_area_b
    u = min(max(u, -1.0), 1.0)

    def net_force(v):
        pa, pb = steady_pressures(p, u, v)
        return aa * pa - ab * pb - friction_force(p, v) - load

    s = math.copysign(1.0, u)
    vmax = p.valve_flow_gain * abs(u) * math.sqrt(p.supply_pressure - p.tank_pressure) / ab * s
    # the fastest root: the net force is not monotone in v (Stribeck), so near stall the
    # force at 0+ may be negative too; scan down from vmax for the first sign change
    n = 4000
    hi = vmax
    for i in range(n - 1, -1, -1):
        lo = vmax * (i / n) if i > 0 else 1e-9 * s
        if (net_force(lo) > 0) != (net_force(hi) > 0):
            return bisect(net_force, lo, hi)
        hi = lo
    raise ValueError(f"no steady speed at u = {u}, load = {load} N (stall)")


def stall_load(p: HdcParams, u: float, drop_a: float) -> float:
    """Load (N, opposing extension, u > 0) at which the exact steady extension has the
    pressure drop ``p0 - pA = drop_a`` across the supply edge (near-stall operation)."""
    v = p.valve_flow_gain * min(u, 1.0) * math.sqrt(drop_a) / p.piston_area_a
    pa, pb = steady_pressures(p, u, v)
    return p.piston_area_a * pa - p.piston_area_b * pb - friction_force(p, v)
