"""The attainable set's samples against the stiff reference, per step size.

``python -m fuzzy_hdc_ros.offline.studies.ensemble_steps`` (about a minute): the scenarios of
docs/HDC.md's step study, 0.2 s each from a crisp state at rest on the balance pressures,
``free`` (U = square 0.3 at 5 Hz from mid-stroke: reversals through the friction band),
``stop`` (U = 1 onto the top stop, U = -1 from 0.1 s) and ``cavitation`` (U = 1 with an
assisting 3 kN load from 0.02 m, chamber A on the floor; U = -0.3 from 0.1 s), for samples
at the ends of the uncertain cylinder's ranges (bulk modulus, friction, load), at extreme
picks of both signums and at levels 0 and 1 (:data:`CASES`). The samples run in one
:class:`~fuzzy_hdc_ros.solver.ensemble.Ensemble`; the reference is
:mod:`.sample_reference` (Radau, the stops and the floor as events). Printed: the largest
error of every state relative to its range over the cases, per scenario and step (velocity
samples within 0.25 ms of an impact left out: the impact instants differ by up to a step).
"""

from __future__ import annotations

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.models.hdc import MODEL, HdcParams, default_initial
from fuzzy_hdc_ros.offline.studies.sample_reference import SampleReference
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble

SCENARIOS = {
    "free": (lambda t: 0.3 if (5 * t) % 1 < 0.5 else -0.3, 0.0, 0.1, [0.1]),
    "stop": (lambda t: 1.0 if t < 0.1 else -1.0, 0.0, 0.17, [0.1]),
    "cavitation": (lambda t: 1.0 if t < 0.1 else -0.3, -3000.0, 0.02, [0.1]),
}
T_END, SAMPLE = 0.2, 1e-4
#: (bulk modulus, friction scale, load spread, friction pick, valve pick, level), by level
CASES = (
    (0.8e9, 0.67, -400.0, 0.0, 1.0, 0.0),
    (1.2e9, 0.67, 400.0, 0.0, 0.0, 0.0),
    (1.2e9, 1.58, 400.0, 1.0, 0.0, 1.0),
    (0.8e9, 1.58, -400.0, 1.0, 1.0, 1.0),
)
STEPS = (5e-5, 1e-4, 2e-4, 5e-4)


def ensemble_run(name: str, dt: float, threads: int = 1) -> np.ndarray:
    """(n_out, 4, cases) the ensemble's states every max(SAMPLE, dt)."""
    u, load, y0, _ = SCENARIOS[name]
    p = HdcParams()
    cases = np.array(CASES)
    s = len(cases)
    des = sampling.Design(
        np.array([0.0, 1.0]), np.zeros((2, 2)), np.ones((2, 2)), 0,
        cases[:, 5].astype(np.int64), cases[:, 3:5].copy(), np.zeros(s, np.int8),
        np.zeros(s, np.int8),
    )  # fmt: skip
    values = {"bulk_modulus": cases[:, 0], "disturbance_spread": cases[:, 2]}
    for n in ("viscous_friction", "coulomb_friction", "stiction_friction"):
        values[n] = getattr(p, n) * cases[:, 1]
    x0 = default_initial(p) | {"position": y0}
    x = np.array([[x0[n]] * s for n in MODEL.state_names])
    ens = Ensemble(MODEL, p, des, values, x, dt, threads=threads)
    n = round(T_END / dt)
    t = np.arange(n) * dt
    inputs = np.stack([[u(tt) for tt in t], np.full(n, load)], axis=1)
    every = max(1, round(SAMPLE / dt))
    out = []
    for k in range(0, n, every):
        ens.run(inputs[k : k + every], every)
        out.append(ens.x.copy())
    ens.close()
    return np.array(out)


def reference(name: str) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """(times, per case the reference states (n, 4), per case its impact times)."""
    u, load, y0, switches = SCENARIOS[name]
    p0 = HdcParams()
    x0 = default_initial(p0) | {"position": y0}
    ts = (np.arange(round(T_END / SAMPLE)) + 1) * SAMPLE
    refs, impacts = [], []
    for e, fr, spread, pv, pu, lv in CASES:
        p = HdcParams(bulk_modulus=e, viscous_friction=p0.viscous_friction * fr,
                      coulomb_friction=p0.coulomb_friction * fr,
                      stiction_friction=p0.stiction_friction * fr)  # fmt: skip
        ref = SampleReference(p, u, lambda t, load=load, d=spread: load + d, pv, pu, lv)
        ref.run([x0[n] for n in MODEL.state_names], T_END, switches)
        refs.append(ref(ts))
        impacts.append(np.array(ref.impacts))
    return ts, refs, impacts


def errors(name: str, ref, dt: float) -> np.ndarray:
    """(cases, 4) largest error relative to each state's range."""
    ts, refs, impacts = ref
    got = ensemble_run(name, dt)
    stride = max(1, round(dt / SAMPLE))
    ts = ts[stride - 1 :: stride]
    out = []
    for c, want in enumerate(refs):
        e = np.abs(got[:, :, c] - want[stride - 1 :: stride]) / np.ptp(want, axis=0)
        for ti in impacts[c]:
            e[np.abs(ts - ti) < 2.5e-4, 1] = 0.0
        out.append(e.max(axis=0))
    return np.array(out)


def table(steps=STEPS) -> list[dict]:
    rows = []
    for name in SCENARIOS:
        ref = reference(name)
        for dt in steps:
            err = errors(name, ref, dt).max(axis=0)
            states = dict(zip(MODEL.state_names, map(float, err), strict=True))
            rows.append({"scenario": name, "dt": dt, **states})
    return rows


def main(argv: list[str] | None = None) -> int:
    OneLineParser(description=__doc__.split("\n\n")[0]).parse_args(argv)
    names = MODEL.state_names
    print("| scenario | dt s | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for r in table():
        print(
            f"| {r['scenario']} | {r['dt']:g} | " + " | ".join(f"{r[n]:.2g}" for n in names) + " |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
