"""Stability study of the cylinder: growth rate of its two stiff modes vs position, method, dt.

``python -m fuzzy_hdc_ros.offline.studies.hdc_stability [--bulk-modulus E ...]`` (about 25 s
of CPU).
Crisp model (eps = valve_eps = 0), default parameters otherwise, no valve dynamics.

- ``oscillation``: the valve closed (U = 0), only viscous friction damping (F_c = F_s = 0:
  the weakest damping the model allows at mu = 175 N s/m), the piston at rest at y with the
  balance pressures, kicked with v0 = 1e-4 m/s. The hydraulic spring
  ``k = E (A_A^2 / V_A + A_B^2 / V_B)`` against the mass m oscillates at
  ``w = sqrt(k/m)``, fastest near the bottom stop (V_A = V_pipe). Measured: the growth rate
  sigma (1/s, < 0: decays) of the energy ``W = m v^2 / 2 + F^2 / (2 k)`` (F the net
  hydraulic force; ``W' = -mu v^2`` for the linear oscillator), from a least-squares fit of
  ``log W = 2 sigma t``, over 0.5 s or until W grew 1e4 times. Predicted (linear theory):
  continuous ``-mu / (2 m)``; explicit Euler ``ln|1 + dt lambda| / dt`` with
  ``lambda = -mu/(2m) + i sqrt(w^2 - (mu/2m)^2)``, unstable for ``dt w^2 > mu / m``;
  semi-implicit (v, then the pressures with the new v) ``ln(1 - dt mu / m) / (2 dt)``, stable
  for ``dt w < 2``.
- ``relaxation``: at rest on a stop with the valve open (U = +1 at H, U = -1 at 0), a chamber
  pressure 10 Pa off its fixed point (supply or tank): in the linear range of R it relaxes
  at ``lambda = E G / (V sqrt(dp_lin))``, fastest in the venting chamber at its dead volume
  V_pipe. Euler multiplies the offset by ``1 - dt lambda`` per step (both methods: the
  pressure update is explicit in its own pressure): decays for ``dt lambda < 2`` (with
  alternating sign above 1). Measured: ``ln|offset_1 / offset_0| / dt`` over one step (the
  offset stays in the linear range), for the pushing and the venting chamber at both stops;
  the largest of the four is printed (-inf: the step lands exactly on the fixed point).

Printed per E: the table of measured rates (the linear-theory value below each row), and
per method the largest dt of the grid at which every mode decays.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.models.hdc import HdcParams, balance_pressures
from fuzzy_hdc_ros.offline.studies.hdc_common import run_hdc

DTS = (2e-6, 5e-6, 8e-6, 1e-5, 1.2e-5, 1.5e-5, 2e-5, 5e-5, 1e-4)
POSITIONS = (0.001, 0.005, 0.02, 0.05, 0.1, 0.15, 0.195)
METHODS = ("explicit", "semi-implicit")
T_OSC, V0, GROWTH_CAP = 0.5, 1e-4, 1e4
OFFSET = 10.0


def closed_valve(e: float) -> HdcParams:
    """The crisp cylinder with only viscous friction, effective bulk modulus e."""
    return HdcParams(eps=0.0, valve_eps=0.0, coulomb_friction=0.0, stiction_friction=0.0,
                     bulk_modulus=e)  # fmt: skip


def stiffness(p: HdcParams, y: float) -> float:
    """Hydraulic spring k = E (A_A^2 / V_A + A_B^2 / V_B) at position y (N/m)."""
    aa, ab = p.piston_area_a, p.piston_area_b
    va = p.pipe_volume + aa * y
    vb = p.pipe_volume + ab * (p.stroke - y)
    return p.bulk_modulus * (aa * aa / va + ab * ab / vb)


def predicted_oscillation(p: HdcParams, y: float, method: str | None, dt: float) -> float:
    """Linear-theory growth rate (1/s) of the closed-valve oscillation (method None: exact)."""
    w2 = stiffness(p, y) / p.mass
    d = p.viscous_friction / p.mass
    if method is None:
        return -d / 2
    if method == "semi-implicit":
        return math.log(1.0 - dt * d) / (2 * dt) if dt * math.sqrt(w2) < 2 else math.inf
    lam = complex(-d / 2, math.sqrt(w2 - d * d / 4))
    return math.log(abs(1 + dt * lam)) / dt


def measured_oscillation(p: HdcParams, y: float, method: str, dt: float) -> float:
    pa, pb = balance_pressures(p)
    x0 = {"position": y, "velocity": V0, "pressure_a": pa, "pressure_b": pb}
    every = max(1, round(2e-5 / dt))
    sol = run_hdc(p, x0, "const:0", "const:0", T_OSC, dt, method, 2, "floor", every)
    s = sol.x[:, :, 0, 0]
    f = p.piston_area_a * s[:, 2] - p.piston_area_b * s[:, 3]
    k = np.array([stiffness(p, yy) for yy in s[:, 0]])
    w = 0.5 * p.mass * s[:, 1] ** 2 + f * f / (2 * k)
    big = np.nonzero(w > GROWTH_CAP * w[0])[0]
    n = big[0] if len(big) else len(w)
    if n < 20:
        return math.inf
    slope = np.polyfit(sol.t[:n], np.log(w[:n]), 1)[0]
    return float(slope / 2)


def relaxation_rates(p: HdcParams, dt: float, method: str) -> tuple[float, float]:
    """(measured, predicted) largest relaxation rate over both stops and both chambers."""
    dp = p.sqrt_regularization
    measured, predicted = -math.inf, -math.inf
    for wall, u in ((p.stroke, 1.0), (0.0, -1.0)):
        push, vent = (2, 3) if u > 0 else (3, 2)
        for chamber in (push, vent):
            fixed = p.supply_pressure if chamber == push else p.tank_pressure
            x0 = {"position": wall, "velocity": 0.0,
                  "pressure_a": p.supply_pressure if push == 2 else p.tank_pressure,
                  "pressure_b": p.tank_pressure if push == 2 else p.supply_pressure}  # fmt: skip
            name = "pressure_a" if chamber == 2 else "pressure_b"
            x0[name] = fixed + (-OFFSET if chamber == push else OFFSET)
            sol = run_hdc(p, x0, f"const:{u}", "const:0", dt, dt, method, 2, "floor", 1)
            dev = np.abs(sol.state(name)[:, 0, 0] - fixed)
            assert dev[1] < 0.5 * dp  # still in the linear range of R
            rate = math.log(dev[1] / dev[0]) / dt if dev[1] > 0 else -math.inf
            measured = max(measured, rate)
            area = p.piston_area_a if chamber == 2 else p.piston_area_b
            y_room = wall if chamber == 2 else p.stroke - wall
            vol = p.pipe_volume + area * y_room
            lam = p.bulk_modulus * p.valve_flow_gain / (vol * math.sqrt(dp))
            factor = abs(1 - dt * lam)
            predicted = max(predicted, math.log(factor) / dt if factor > 0 else -math.inf)
    return measured, predicted


def table(e: float) -> tuple[str, dict[str, float]]:
    """The printed table for bulk modulus e, and per method the largest stable dt."""
    p = closed_valve(e)
    pos = "".join(f"{f'y={y:g}':>11s}" for y in POSITIONS)
    lines = [f"{'method':14s}{'dt s':>8s}{pos}{'relax':>11s}   (rates in 1/s; below: theory)"]
    exact = "".join(f"{predicted_oscillation(p, y, None, 0):11.3g}" for y in POSITIONS)
    lines.append(f"{'continuous':14s}{'':8s}{exact}")
    stable: dict[str, float] = {}
    for method in METHODS:
        stable[method], broken = 0.0, False
        for dt in DTS:
            got = [measured_oscillation(p, y, method, dt) for y in POSITIONS]
            theory = [predicted_oscillation(p, y, method, dt) for y in POSITIONS]
            r_meas, r_pred = relaxation_rates(p, dt, method)
            lines.append(f"{method:14s}{dt:8.1e}" + "".join(f"{g:11.3g}" for g in got)
                         + f"{r_meas:11.3g}")  # fmt: skip
            lines.append(f"{'':22s}" + "".join(f"{g:11.3g}" for g in theory) + f"{r_pred:11.3g}")
            broken = broken or max(*got, r_meas) >= 0
            if not broken:
                stable[method] = dt
    w_max = math.sqrt(max(stiffness(p, y) for y in (0.0, p.stroke)) / p.mass)
    lam = p.bulk_modulus * p.valve_flow_gain / (p.pipe_volume * math.sqrt(p.sqrt_regularization))
    lines.append(
        f"linear limits: explicit oscillation dt < mu/(m w_max^2) = "
        f"{p.viscous_friction / (p.mass * w_max**2):.3g} s (w_max = {w_max:.4g} rad/s at a "
        f"stop), semi-implicit dt < 2/w_max = {2 / w_max:.3g} s; relaxation (both) "
        f"dt < 2/lambda_max = {2 / lam:.3g} s"
    )
    return "\n".join(lines), stable


def main(argv: list[str] | None = None) -> None:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--bulk-modulus",
        type=float,
        action="append",
        help="E in Pa (repeatable; default: the model's 1e9 and pure oil 1.4e9)",
    )
    args = ap.parse_args(argv)
    default_e = HdcParams().bulk_modulus
    for e in args.bulk_modulus or (default_e, 1.4e9):
        text, stable = table(e)
        print(f"\n## E = {e:g} Pa, mu = {closed_valve(e).viscous_friction:g} N s/m, F_c = F_s = 0")
        print(text)
        for method, dt in stable.items():
            print(f"{method}: every mode decays for dt <= {dt:g} s (largest such grid step)")


if __name__ == "__main__":
    main()
