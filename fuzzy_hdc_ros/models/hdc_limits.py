"""The cylinder's stable steps and physical state ranges (docs/HDC.md, "Step and range guard").

Step limits (:func:`step_limits`), from the linearizations of docs/HDC.md's stability
section, each at the end of a fuzzy parameter's support that binds:

- stop relaxation (gH methods: each pressure update is explicit in its own pressure): at a
  stop with the valve open the venting chamber at its dead volume relaxes at
  ``lambda = E / V_pipe (G / sqrt(dp_lin) + 2 C_v + C_i)``: ``dt < 2 / lambda``. With the
  exact square root (``dp_lin = 0``) the step ends in a 2-cycle of amplitude
  ``(dt E G / V_pipe)^2 / 4``, bounded by RELAX_CYCLE of ``p0 - pt``:
  ``dt < 2 sqrt(RELAX_CYCLE (p0 - pt)) V_pipe / (E G)``;
- closed-valve oscillation: the hydraulic spring ``k = E (A_A^2 / V_A + A_B^2 / V_B)``,
  largest at a stop, against the mass, damped by the viscous friction alone (the weakest
  damping: F_c = F_s = 0), with :func:`~.step_limits.oscillator_dt` of the integrator;
- viscous damping (gH methods): ``v' = -mu/m v`` stepped with fuzzy widths keeps branch (ii)
  of the gH difference (the widths contract) only while the step does not overshoot:
  ``dt mu / m < 1`` (:func:`~.step_limits.damping_dt`; beyond it the supports grow to the
  whole stroke within milliseconds). The friction transition ``|v| < eps`` (a damper
  ``(F_c + F_s) / eps`` by its linearization, ``2 m eps / (F_c + F_s)`` = 2.2e-4 s for the
  defaults) is no limit of the runs: the core leaves the band within a step, and runs at a
  hundred times that linear limit stay bounded (test/unit/test_step_guard.py).

The attainable set's samples (``solution: extension``) take the friction, the orifices and
the leaks by the linearized trapezoidal rule (A-stable): only the oscillation bounds their
step (the kick-drift-kick limit of :mod:`.step_limits`).

Physical ranges (:func:`physical_ranges`): the position within the stroke, each pressure on
or above the cavitation floor and below what the forces on the piston can hold: the supply,
or the other chamber at supply plus the load and the friction (``F_c + F_s``) through the
area ratio, plus the kinetic overshoot ``|v| sqrt(m E / V_pipe)`` (the piston's energy stored in the
dead volume; |v| the largest so far, fading at the oscillation's slowest decay
``mu / (2 m)``, :func:`range_memory`: the energy stays in the oil's oscillation after the
piston stopped) and RANGE_MARGIN of the supply.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from fuzzy_hdc_ros.models.step_limits import (
    EXTENSION,
    StepLimit,
    damping_dt,
    oscillator_dt,
    relaxation_dt,
)

#: the largest 2-cycle of a stop pressure with the exact square root, relative to p0 - pt
RELAX_CYCLE = 0.01
#: the pressures' allowance above the force balance, relative to the supply pressure
RANGE_MARGIN = 0.1


def _lo(p, name: str) -> float:
    return float(p.support(name)[0])


def _hi(p, name: str) -> float:
    return float(p.support(name)[1])


def _spring(p) -> tuple[float, dict[str, float]]:
    """Largest ``k / m`` over the stroke (at a stop: each term is convex in y), 1/s^2."""
    aa, e, vp = _hi(p, "piston_area_a"), _hi(p, "bulk_modulus"), _lo(p, "pipe_volume")
    ab = aa / _lo(p, "area_ratio")
    m = _lo(p, "mass")
    h = p.stroke
    k = max(e * (aa * aa / (vp + aa * y) + ab * ab / (vp + ab * (h - y))) for y in (0.0, h))
    used = {"bulk_modulus": e, "pipe_volume": vp, "mass": m, "piston_area_a": aa}
    return k / m, used


def step_limits(p, method: str) -> list[StepLimit]:
    """The limits of ``method`` (explicit, semi-implicit or extension) for parameters ``p``
    (:class:`~.hdc.HdcParams`); module docstring."""
    out = []
    w2, used = _spring(p)
    m_hi = _hi(p, "mass")
    mu_lo = _lo(p, "viscous_friction")
    out.append(
        StepLimit(
            "closed-valve oscillation",
            f"{method} limit of w^2 = E (A_A^2/V_A + A_B^2/V_B)/m at a stop, damping mu/m",
            oscillator_dt(method, w2, mu_lo / m_hi),
            {**used, "viscous_friction": mu_lo},
        )
    )
    if method != EXTENSION:
        mu_hi, m_lo = _hi(p, "viscous_friction"), used["mass"]
        out.append(
            StepLimit(
                "viscous damping",
                "gH widths: dt mu/m < 1",
                damping_dt(mu_hi / m_lo),
                {"viscous_friction": mu_hi, "mass": m_lo},
            )
        )
    if method == EXTENSION:
        return out
    e, vp, g = _hi(p, "bulk_modulus"), _lo(p, "pipe_volume"), _hi(p, "valve_flow_gain")
    leak = 2.0 * _hi(p, "valve_leakage") + _hi(p, "piston_leakage")
    dp = p.sqrt_regularization
    named = {"bulk_modulus": e, "pipe_volume": vp, "valve_flow_gain": g}
    if leak > 0:
        named |= {n: _hi(p, n) for n in ("valve_leakage", "piston_leakage")}
    if dp > 0:
        out.append(
            StepLimit(
                "stop relaxation",
                "dt < 2 / lambda, lambda = E/V_pipe (G/sqrt(dp_lin) + 2 C_v + C_i)",
                relaxation_dt(e / vp * (g / math.sqrt(dp) + leak)),
                {**named, "sqrt_regularization": dp},
            )
        )
    else:
        gap = _lo(p, "supply_pressure") - _hi(p, "tank_pressure")
        cycle = 2.0 * math.sqrt(RELAX_CYCLE * gap) * vp / (e * g) if g > 0 else math.inf
        out.append(
            StepLimit(
                "stop relaxation",
                f"2-cycle (dt E G/V_pipe)^2/4 < {RELAX_CYCLE:g} (p0 - pt) (sqrt_regularization 0)",
                min(cycle, relaxation_dt(e / vp * leak)),
                named,
            )
        )
    return out


def range_memory(p) -> float:
    """The slowest decay (1/s) of the oscillation's amplitude, and so of the kinetic
    overshoot's allowance: ``mu / (2 m)`` (friction, orifices and leaks only dissipate more)."""
    return _lo(p, "viscous_friction") / (2.0 * _hi(p, "mass"))


@functools.lru_cache(maxsize=16)
def _range_terms(p) -> tuple[float, ...]:
    """The parameters' part of :func:`physical_ranges` (once per parameter set)."""
    s_lo, s_hi = p.support("disturbance_spread")
    friction = _hi(p, "coulomb_friction") + _hi(p, "stiction_friction")
    p0 = _hi(p, "supply_pressure")
    aa_lo, aa_hi = p.support("piston_area_a")
    ab_lo, ab_hi = aa_lo / _hi(p, "area_ratio"), aa_hi / _lo(p, "area_ratio")
    kinetic = math.sqrt(_hi(p, "mass") * _hi(p, "bulk_modulus") / _lo(p, "pipe_volume"))
    return (p0, aa_lo, aa_hi, ab_lo, ab_hi, max(s_hi, 0.0) + friction,
            max(-s_lo, 0.0) + friction, kinetic)  # fmt: skip


def physical_ranges(p, v_abs, inputs_abs) -> list[tuple[Any, Any]]:
    """(lo, hi) per state for parameters ``p``, the largest |velocity| so far ``v_abs``
    and the largest |input| (U, F_d) ``inputs_abs`` (floats, or arrays over samples: the
    bounds are then arrays; a force input's |F_d| in the last place of each); module
    docstring. The velocity is unbounded here (its range is the trial's magnitude)."""
    p0, aa_lo, aa_hi, ab_lo, ab_hi, push, pull, kinetic = _range_terms(p)
    if isinstance(v_abs, float):  # one state: plain floats (the device's running check)
        fd = float(inputs_abs[1]) if len(inputs_abs) > 1 else 0.0
        extra = v_abs * kinetic + RANGE_MARGIN * p0
        pa_hi = max(p0, (ab_hi * p0 + fd + push) / aa_lo) + extra
        pb_hi = max(p0, (aa_hi * p0 + fd + pull) / ab_lo) + extra
    else:
        v_abs = np.asarray(v_abs, dtype=float)
        inputs_abs = np.asarray(inputs_abs, dtype=float)
        shape = inputs_abs.shape[:-1]
        fd = inputs_abs[..., 1] if inputs_abs.shape[-1] > 1 else np.zeros(shape)
        extra = v_abs * kinetic + RANGE_MARGIN * p0
        pa_hi = np.maximum(p0, (ab_hi * p0 + fd + push) / aa_lo) + extra
        pb_hi = np.maximum(p0, (aa_hi * p0 + fd + pull) / ab_lo) + extra
    floor = p.cavitation_pressure
    return [(0.0, p.stroke), (-math.inf, math.inf), (floor, pa_hi), (floor, pb_hi)]
