"""Independent expectations for the position loop, from the equations (docs/CONTROL.md): the
cylinder's steady speed per unit U and the settling time of a saturated first-order loop."""

from __future__ import annotations

import math

from fuzzy_hdc_ros.models.hdc import HdcParams


def steady_speeds(p: HdcParams) -> tuple[float, float]:
    """Steady no-load speed per unit U (m/s), extending and retracting, from the orifice
    equations: flows G sqrt(dp) |U| into one chamber and out of the other, A_A v and A_B v,
    and the force balance A_A pA = A_B pB (docs/CONTROL.md)."""
    phi, p0, pt, g, a = (
        p.area_ratio, p.supply_pressure, p.tank_pressure, p.valve_flow_gain, p.piston_area_a
    )  # fmt: skip
    pa_ext = (p0 + phi**2 * pt) / (1 + phi**3)
    pa_ret = (phi**2 * p0 + pt) / (1 + phi**3)
    return g * math.sqrt(p0 - pa_ext) / a, g * math.sqrt(pa_ret - pt) / a


def predicted_settling(step: float, kp: float, kv: float, band: float, u_max=1.0) -> float:
    """First-order loop y' = kv U, U = sat(kp e): saturated travel, then e^(-kv kp t)."""
    knee = u_max / kp
    if abs(step) <= knee:
        return math.log(abs(step) / band) / (kv * kp)
    return (abs(step) - knee) / (kv * u_max) + math.log(knee / band) / (kv * kp)
