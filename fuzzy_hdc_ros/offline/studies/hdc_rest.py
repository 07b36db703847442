"""Rest on an end stop: do the chamber pressures keep their physical values (issue 9)?

``python -m fuzzy_hdc_ros.offline.studies.hdc_rest`` (about 7 s). Default (fuzzy) model,
K = 11, rule ``floor``, dt = 1e-5 s, both integrators: from mid-stroke at rest, U = +1
(top stop) or -1 (bottom stop) drives the piston onto the stop; from t = 0.3 s U is
``u_rest`` (0, 0.05 or 1, towards the stop) for 2 s. Physically the piston stays on the
stop with the pushing chamber at the supply pressure p0 and the other at the tank pressure
pt (for U = 0: the values reached at 0.3 s, which are p0 and pt). Printed: the largest
deviation over t in [0.3, 2.3] s of the core midpoint of each pressure from that value,
relative to it, and the chamber oil content ``V exp(p / E)`` (per unit density, core
midpoints) at 2.3 s relative to 0.3 s minus 1 (0 when no oil moved, as at U = 0).
"""

from __future__ import annotations

import numpy as np

from fuzzy_hdc_ros.models.hdc import HdcParams, default_initial
from fuzzy_hdc_ros.offline.studies.hdc_common import stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import constant

T_REST, T_END, DT, K = 0.3, 2.3, 1e-5, 11
U_REST = (0.0, 0.05, 1.0)


def run(method: str, wall: str, u_rest: float) -> dict[str, float]:
    p = HdcParams()
    sign = 1.0 if wall == "top" else -1.0
    st = stepper(p, default_initial(p), DT, method, K)
    drive = simulate(st, T_REST, [constant(sign), constant(0.0)], 1000)
    rest = simulate(st, T_END, [constant(sign * u_rest), constant(0.0)], 1000)
    x = np.concatenate([drive.x[-1:], rest.x[1:]])
    c = x[:, :, -1, :].mean(axis=2)
    push, vent = (2, 3) if wall == "top" else (3, 2)
    out = {
        "push": float(np.abs(c[:, push] / p.supply_pressure - 1).max()),
        "vent": float(np.abs(c[:, vent] / p.tank_pressure - 1).max()),
    }
    y = c[:, 0]
    va = p.pipe_volume + p.piston_area_a * y
    vb = p.pipe_volume + p.piston_area_b * (p.stroke - y)
    for name, vol, pr in (("oil_a", va, c[:, 2]), ("oil_b", vb, c[:, 3])):
        m = vol * np.exp(pr / p.bulk_modulus)
        out[name] = float(m[-1] / m[0] - 1)
    out["on_stop"] = bool(
        np.all(x[:, 0, -1, 1] == p.stroke) if wall == "top" else np.all(x[:, 0, -1, 0] == 0)
    )
    return out


def main() -> None:
    print(f"dt = {DT:g} s, K = {K}, rest from {T_REST} s to {T_END} s; deviations relative to "
          "p0 (pushing chamber) and pt (venting chamber)")  # fmt: skip
    print(f"{'method':14s}{'stop':7s}{'U rest':>7s}{'on stop':>9s}{'|dp_push|/p0':>14s}"
          f"{'|dp_vent|/pt':>14s}{'oil A':>11s}{'oil B':>11s}")  # fmt: skip
    for method in ("explicit", "semi-implicit"):
        for wall in ("top", "bottom"):
            for u in U_REST:
                r = run(method, wall, u)
                u_signed = (u if wall == "top" else -u) + 0.0  # no -0
                devs = f"{r['push']:14.2e}{r['vent']:14.2e}{r['oil_a']:11.1e}{r['oil_b']:11.1e}"
                print(f"{method:14s}{wall:7s}{u_signed:7.2g}{r['on_stop']!s:>9s}{devs}")


if __name__ == "__main__":
    main()
