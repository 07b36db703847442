"""The samples' step against the independent stiff reference (``sample_reference.py``).

Scenarios of docs/HDC.md's step study, 0.2 s each, from a crisp state at rest on the balance
pressures: ``free`` (U = square 0.3 at 5 Hz from mid-stroke: reversals through the friction
band), ``stop`` (U = 1 onto the top stop, U = -1 from 0.1 s: impact, rest, release),
``cavitation`` (U = 1 with an assisting 3 kN load from 0.02 m: chamber A on the floor; U =
-0.3 from 0.1 s), each for samples at the ends of the uncertain cylinder's ranges (bulk
modulus, friction, load) and at extreme picks of both signums and levels 0 and 1.
"""

from __future__ import annotations

import numpy as np
import pytest
from sample_reference import SampleReference

from fuzzy_hdc_ros.models.hdc import MODEL, HdcParams, default_initial
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble

SCENARIOS = {
    "free": (lambda t: 0.3 if (5 * t) % 1 < 0.5 else -0.3, 0.0, 0.1, [k / 10 for k in range(1, 2)]),
    "stop": (lambda t: 1.0 if t < 0.1 else -1.0, 0.0, 0.17, [0.1]),
    "cavitation": (lambda t: 1.0 if t < 0.1 else -0.3, -3000.0, 0.02, [0.1]),
}
T_END, SAMPLE = 0.2, 1e-4
#: (bulk modulus, friction scale, load spread, friction pick, valve pick, level)
CASES = [
    (0.8e9, 0.67, -400.0, 0.0, 1.0, 0.0),
    (1.2e9, 1.58, 400.0, 1.0, 0.0, 1.0),
    (1.2e9, 0.67, 400.0, 0.0, 0.0, 0.0),
    (0.8e9, 1.58, -400.0, 1.0, 1.0, 1.0),
]


def ensemble_run(name: str, dt: float) -> np.ndarray:
    """(n_out, 4, S) the ensemble's states of every case, every max(SAMPLE, dt)."""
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
    ens = Ensemble(MODEL, p, des, values, x, dt, threads=1)
    n = round(T_END / dt)
    t = np.arange(n) * dt
    inputs = np.stack([[u(tt) for tt in t], np.full(n, load)], axis=1)
    every = max(1, round(SAMPLE / dt))
    out = []
    for k in range(0, n, every):
        ens.run(inputs[k : k + every], every)
        out.append(ens.x.copy())
    return np.array(out)


def reference(name: str) -> tuple[np.ndarray, list[np.ndarray]]:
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


@pytest.fixture(scope="module", params=list(SCENARIOS))
def scenario(request):
    return request.param, reference(request.param)


def errors(name, ref, dt) -> np.ndarray:
    """(cases, 4) largest error relative to each state's range (velocity samples within
    0.25 ms of an impact left out: the two impact instants differ by up to a step)."""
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


@pytest.mark.slow
def test_every_state_within_one_percent_of_its_range_at_the_default_step(scenario):
    name, ref = scenario
    err = errors(name, ref, MODEL.crisp.default_dt)
    assert MODEL.crisp.default_dt == 1e-4
    assert np.all(err < 0.01), err


@pytest.mark.slow
def test_the_error_falls_faster_than_first_order_in_free_motion(scenario):
    """Halving dt divides the error by more than 2 in free motion (the step is second order
    where the rates are smooth: the linear tests of test_uncertainty.py; the friction band's
    corners at the reversals cost part of that here: about 2.5); with a stop or the floor
    the order drops, and the error still falls."""
    name, ref = scenario
    coarse, fine = errors(name, ref, 2e-4), errors(name, ref, 1e-4)
    if name == "free":
        assert np.all(coarse.max(axis=0) > 2.0 * fine.max(axis=0)), (coarse, fine)
    else:
        assert np.all(coarse.max(axis=0) > 1.2 * fine.max(axis=0)), (coarse, fine)


def test_more_samples_on_more_threads_give_the_same_bits():
    """Each sample's arithmetic does not depend on the others, the block it falls in or the
    thread that runs it."""
    ens = [ensemble_like(t, reps) for t, reps in ((1, 1), (2, 1), (2, 7))]
    for e in ens:
        e.run(np.tile([[0.4, 100.0]], (700, 1)), 100)
    np.testing.assert_array_equal(ens[0].x, ens[1].x)
    case = np.tile(np.arange(len(CASES)), 7)[by_level(7)]  # the case of each of the 28
    where = np.argsort(by_level(1))  # each case's sample in the first ensemble
    np.testing.assert_array_equal(ens[0].x[:, where[case]], ens[2].x)


def by_level(reps: int) -> np.ndarray:
    """The order of the repeated cases in the ensemble (by level, stable)."""
    return np.argsort(np.tile(np.array(CASES)[:, 5], reps), kind="stable")


def ensemble_like(threads: int, reps: int) -> Ensemble:
    cases = np.tile(np.array(CASES), (reps, 1))[by_level(reps)]
    s = len(cases)
    p = HdcParams()
    des = sampling.Design(np.array([0.0, 1.0]), np.zeros((2, 2)), np.ones((2, 2)), 0,
                          cases[:, 5].astype(np.int64), cases[:, 3:5].copy(),
                          np.zeros(s, np.int8), np.zeros(s, np.int8))  # fmt: skip
    x0 = default_initial(p)
    x = np.array([[x0[n]] * s for n in MODEL.state_names])
    ens = Ensemble(MODEL, p, des, {"bulk_modulus": cases[:, 0]}, x, 1e-4, threads=threads)
    assert ens.threads == min(threads, s)
    return ens
