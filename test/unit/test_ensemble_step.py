"""The samples' step against the independent stiff reference (the scenarios, cases and
reference of :mod:`fuzzy_hdc_ros.offline.studies.ensemble_steps`, whose table is in
docs/HDC.md), and the ensemble's bits independent of blocks and threads."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_hdc_ros.models.hdc import MODEL, HdcParams, default_initial
from fuzzy_hdc_ros.offline.studies.ensemble_steps import CASES, SCENARIOS, errors, reference
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.ensemble import Ensemble


@pytest.fixture(scope="module", params=list(SCENARIOS))
def scenario(request):
    return request.param, reference(request.param)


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
