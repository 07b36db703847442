"""Step-size study of the cylinder: core error and widths vs dt, both integrators.

``python -m fuzzy_hdc_ros.studies.hdc_steps`` (about 20 s). Scenario: default parameters,
K = 5, rule ``floor``, U = square wave 0.3 at 5 Hz (away from the stops), F_d = 0, 0.2 s.
Reference: semi-implicit Euler at dt = 1e-6 s. Errors are max over 1 ms samples of
|core midpoint - reference| relative to the state's range in the reference run.
"""

from __future__ import annotations

import numpy as np

from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import default_initial
from fuzzy_hdc_ros.signals import constant, parse
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.integrate import Stepper, initial_state, simulate

DTS = (2e-6, 5e-6, 1e-5, 2e-5, 2.5e-5, 4e-5, 5e-5, 1e-4, 2e-4, 2.5e-4, 5e-4, 1e-3)
T_END, SAMPLE = 0.2, 1e-3


def run(method: str, dt: float, k: int = 5, u: str = "square:0.3,5", rule: str = "floor"):
    model = registry.get("hdc")
    p = model.make_params({})
    x = initial_state(model, k, default_initial(p))
    cp = choice.pack_params(model.state_names, model.default_floors, model.default_v_small)
    st = Stepper(model, p, x, dt, choice.get(rule), cp, method)
    return simulate(st, T_END, [parse(u), constant(0.0)], round(SAMPLE / dt))


def table() -> list[dict]:
    ref = run("semi-implicit", 1e-6)
    names = ref.state_names
    span = {n: np.ptp(ref.core_mid(n)) for n in names}
    rows = []
    for method in ("explicit", "semi-implicit"):
        for dt in DTS:
            sol = run(method, dt)
            row = {"method": method, "dt": dt, "status": "ok"}
            if sol.failure is not None:
                row["status"] = f"diverged t={sol.failure.t:.3g}"
            n = len(sol.t)
            for name in names:
                err = np.abs(sol.core_mid(name) - ref.core_mid(name)[:n]).max() / span[name]
                row[f"err_{name}"] = err
            grew = max(sol.width(n_)[-1] / max(ref.width(n_)[-1], 1e-300) for n_ in names)
            row["w_v"] = sol.width("velocity")[-1]
            row["w_pa"] = sol.width("pressure_a")[-1]
            row["w_ratio"] = grew
            rows.append(row)
    ref_row = {"method": "reference", "dt": 1e-6, "status": "ok"}
    rows.append(ref_row | {
        "w_v": ref.width("velocity")[-1], "w_pa": ref.width("pressure_a")[-1]})  # fmt: skip
    return rows


def main() -> None:
    rows = table()
    head = "method         dt        status              err_y     err_v     err_pA    err_pB"
    print(head + "    w0(v) m/s  w0(pA) Pa  max w/w_ref")
    for r in rows:
        errs = "".join(f"{r.get('err_' + n, float('nan')):10.2e}" for n in
                       ("position", "velocity", "pressure_a", "pressure_b"))  # fmt: skip
        print(f"{r['method']:14s} {r['dt']:8.1e}  {r['status']:18s}{errs}  {r['w_v']:9.2e}"
              f"  {r['w_pa']:9.3g}  {r.get('w_ratio', 1.0):9.3g}")  # fmt: skip


if __name__ == "__main__":
    main()
