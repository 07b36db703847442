"""Step-size study of the cylinder: core error and widths vs dt, both integrators.

``python -m fuzzy_hdc_ros.offline.studies.hdc_steps [--fallback F] [--scenario S ...]`` (about 6 s
for everything). Default parameters, K = 11, rule ``floor``, fallback: the model's default
(``g-difference``) unless given. Scenarios (0.2 s each, from a crisp state at rest on the
balance pressures):

- ``free``: U = square 0.3 at 5 Hz from mid-stroke (never reaches a stop or the floor);
- ``stop``: U = 1 from y = 0.17 m, the piston hits the stop at H at 0.65 m/s (t = 0.047 s),
  rests there with pA -> p0, pB -> pt, and U = -1 from t = 0.1 s pulls it off;
- ``cavitation``: U = 1 with an assisting load F_d = -3000 N from y = 0.02 m: the valve cannot
  fill chamber A, pA sits on the cavitation floor (t = 3 ms to 0.105 s); U = -0.3 from
  t = 0.1 s.

Reference: semi-implicit Euler at dt = 1e-6 s with the same fallback. Errors are max over
0.1 ms samples of |core midpoint - reference| relative to the state's range in the
reference; widths are the max over the run of the support (0-level) width, ``ratio`` the
largest of max width / max reference width over the states; ``fb`` counts the chosen
branches (ii) that did not exist (the fallback was used), all states.
"""

from __future__ import annotations

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.models.hdc import HdcParams
from fuzzy_hdc_ros.offline.studies.hdc_common import initial, run_hdc

DTS = (2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3)
T_END, SAMPLE, K, DT_REF = 0.2, 1e-4, 11, 1e-6
#: name: (U, F_d, initial position)
SCENARIOS = {
    "free": ("square:0.3,5", "const:0", 0.1),
    "stop": ("step:0.1,-1,1", "const:0", 0.17),
    "cavitation": ("step:0.1,-0.3,1", "const:-3000", 0.02),
}
NAMES = ("position", "velocity", "pressure_a", "pressure_b")


def run(scenario: str, method: str, dt: float, fallback: str | None = None):
    u, fd, y0 = SCENARIOS[scenario]
    p = HdcParams()
    every = max(1, round(SAMPLE / dt))
    return run_hdc(p, initial(p, y0), u, fd, T_END, dt, method, K, "floor", every, fallback)


def _widths(sol) -> dict[str, float]:
    return {n: float(sol.width(n).max()) for n in NAMES}


def table(scenario: str, fallback: str | None = None) -> list[dict]:
    ref = run(scenario, "semi-implicit", DT_REF, fallback)
    span = {n: np.ptp(ref.core_mid(n)) for n in NAMES}
    t_ref = ref.t
    w_ref = _widths(ref)
    rows = []
    for method in ("explicit", "semi-implicit"):
        for dt in DTS:
            sol = run(scenario, method, dt, fallback)
            row = {"method": method, "dt": dt, "status": "ok", "fb": int(sol.counts[:, 2].sum())}
            if sol.failure is not None:
                row["status"] = f"diverged t={sol.failure.t:.3g}"
            # samples at the same times (the coarse grids are multiples of 1e-4 s or coarser)
            idx = np.clip(np.rint(sol.t / DT_REF).astype(int) // round(SAMPLE / DT_REF), 0,
                          len(t_ref) - 1)  # fmt: skip
            for n in NAMES:
                err = np.abs(sol.core_mid(n) - ref.core_mid(n)[idx]).max() / span[n]
                row[f"err_{n}"] = float(err)
            w = _widths(sol)
            row |= {f"w_{n}": w[n] for n in NAMES}
            row["ratio"] = max(w[n] / max(w_ref[n], 1e-300) for n in NAMES)
            rows.append(row)
    rows.append({"method": "reference", "dt": DT_REF, "status": "ok",
                 "fb": int(ref.counts[:, 2].sum()), "ratio": 1.0}
                | {f"w_{n}": w_ref[n] for n in NAMES})  # fmt: skip
    return rows


def format_rows(rows: list[dict]) -> str:
    head = (
        "method         dt       status             err_y     err_v    err_pA    err_pB"
        "    w(v) m/s  w(pA) Pa  w(pB) Pa     ratio        fb"
    )
    lines = [head]
    for r in rows:
        errs = "".join(f"{r.get('err_' + n, float('nan')):10.2e}" for n in NAMES)
        lines.append(
            f"{r['method']:14s} {r['dt']:7.1e}  {r['status']:17s}{errs}  {r['w_velocity']:9.2e}"
            f" {r['w_pressure_a']:9.3g} {r['w_pressure_b']:9.3g} {r['ratio']:9.3g} {r['fb']:9d}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fallback", choices=("g-difference", "hukuhara"), action="append",
                    help="default: both, the model's default first")  # fmt: skip
    ap.add_argument("--scenario", choices=tuple(SCENARIOS), action="append")
    args = ap.parse_args(argv)
    for fallback in args.fallback or ("g-difference", "hukuhara"):
        for scenario in args.scenario or tuple(SCENARIOS):
            u, fd, y0 = SCENARIOS[scenario]
            print(f"\n## {scenario} (U = {u}, F_d = {fd}, y0 = {y0} m), fallback {fallback}")
            print(format_rows(table(scenario, fallback)))


if __name__ == "__main__":
    main()
