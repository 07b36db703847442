"""The crisp right-hand sides of the attainable set's samples against the interval ones.

A crisp sample is a fuzzy state with degenerate cuts. Where every signum is crisp there
(|v| >= eps, |U| >= valve_eps) the interval right-hand side of the model is degenerate too and
must equal the crisp one. Where a signum is fuzzy, the crisp sample's rate is linear in the
point it picks inside the signum's cut and the interval arithmetic is exact (each signum
occurs once per rate), so the picks 0 and 1 give the two ends of the interval rate. The
diagonal Jacobians agree with central differences of the crisp rates themselves.
"""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.models import dry_friction_crisp, hdc_crisp
from fuzzy_hdc_ros.models.dry_friction import MODEL as DRY
from fuzzy_hdc_ros.models.dry_friction import DryFrictionParams
from fuzzy_hdc_ros.models.hdc import MODEL as HDC
from fuzzy_hdc_ros.models.hdc import HdcParams

K = 3
LEVELS = alpha_levels(K)
RNG = np.random.default_rng(20261224)


def crisp_rates(mod, params, x, picks, r, u, dt=1e-4):
    """f and the diagonal Jacobian (n, S) of the crisp model at states x (n, S)."""
    s = x.shape[1]
    p, c = mod.pack(params, {}, np.full(s, r), picks, dt)
    f, jac = np.zeros_like(x), np.zeros_like(x)
    work = np.zeros((mod.CRISP.n_work, s))
    a, b = np.uint64(0), np.uint64(s)
    mod.accel(x, p, c, u, a, b, f, jac, work)
    mod.rates(x, p, c, u, 0.0, a, b, f, jac, work)  # dt = 0: volumes at the position itself
    return f, jac


def interval_rates(model, params, xs, u):
    """(n, K, 2) interval rates of each crisp state xs[:, s] as a degenerate fuzzy state."""
    out = []
    packed = params.pack(LEVELS, 1e-4)
    for x in xs.T:
        fx = np.repeat(np.repeat(x[:, None, None], K, axis=1), 2, axis=2).copy()
        f = np.zeros_like(fx)
        model.rhs(0.0, fx, np.asarray(u, float), packed, -1, f)
        out.append(f)
    return np.stack(out, axis=-1)  # (n, K, 2, S)


def hdc_states(n, p):
    y = RNG.uniform(-0.01, 0.21, n)
    v = np.concatenate([RNG.uniform(-0.6, 0.6, n - n // 2), RNG.uniform(-2e-3, 2e-3, n // 2)])
    pa = RNG.uniform(p.cavitation_pressure, p.supply_pressure, n)
    pb = RNG.uniform(p.cavitation_pressure, p.supply_pressure, n)
    return np.ascontiguousarray(np.stack([y, v, pa, pb]))


@pytest.mark.parametrize("u", [0.7, -0.3, 0.004, -0.008, 0.0, 1.5])
@pytest.mark.parametrize("leak", [False, True])
def test_cylinder_crisp_rates_are_the_interval_rates_on_degenerate_cuts(u, leak):
    extra = {"valve_leakage": 2e-13, "piston_leakage": 1e-13} if leak else {}
    p = HdcParams(mass=23.0, bulk_modulus=1.1e9, viscous_friction=150.0, **extra)
    xs = hdc_states(400, p)
    inputs = np.array([u, 250.0])
    ref = interval_rates(HDC, p, xs, inputs)
    fuzzy_v = np.abs(xs[1]) < p.eps
    fuzzy_u = abs(u) < p.valve_eps
    for j, r in enumerate(LEVELS):
        ends = [crisp_rates(hdc_crisp, p, xs, np.full((xs.shape[1], 2), q), r, inputs)[0]
                for q in (0.0, 1.0)]  # fmt: skip
        lo, hi = ref[:, j, 0], ref[:, j, 1]
        both = np.stack(ends)
        np.testing.assert_allclose(both.min(axis=0), lo, rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(both.max(axis=0), hi, rtol=1e-11, atol=1e-9)
        crisp_v = ~fuzzy_v
        np.testing.assert_allclose(lo[1, crisp_v], hi[1, crisp_v], rtol=1e-13)  # degenerate
        if not fuzzy_u:
            np.testing.assert_allclose(lo[2:], hi[2:], rtol=1e-12, atol=1e-9)
        # a pick between the ends lies between them
        mid = crisp_rates(hdc_crisp, p, xs, np.full((xs.shape[1], 2), 0.37), r, inputs)[0]
        assert np.all(mid >= lo - 1e-9 * (1 + np.abs(lo))) and np.all(
            mid <= hi + 1e-9 * (1 + np.abs(hi))
        )


@pytest.mark.parametrize("u", [0.7, -0.3])
def test_dry_friction_crisp_rates_are_the_interval_rates_on_degenerate_cuts(u):
    p = DryFrictionParams(a=0.9, mu=0.45, disturbance_spread=0.02)
    n = 300
    xs = np.ascontiguousarray(
        np.stack([RNG.uniform(-2, 2, n), np.concatenate([RNG.uniform(-2, 2, n // 2),
                                                         RNG.uniform(-2e-4, 2e-4, n - n // 2)])])
    )  # fmt: skip
    inputs = np.array([u])
    ref = interval_rates(DRY, p, xs, inputs)
    for j, r in enumerate(LEVELS):
        ends = np.stack([crisp_rates(dry_friction_crisp, p, xs, np.full((n, 1), q), r, inputs)[0]
                         for q in (0.0, 1.0)])  # fmt: skip
        np.testing.assert_allclose(ends.min(axis=0), ref[:, j, 0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ends.max(axis=0), ref[:, j, 1], rtol=1e-12, atol=1e-12)


def test_the_diagonal_jacobians_are_the_derivatives_of_the_rates():
    """Central differences of the crisp rates in each state's own direction, at points away
    from the kinks (the signum's corners at |v| = eps and v = 0, the orifice's at dp_lin)."""
    p = HdcParams()
    n = 200
    xs = hdc_states(n, p)
    xs[0] = RNG.uniform(0.02, 0.18, n)
    picks = RNG.uniform(0, 1, (n, 2))
    u = np.array([0.45, -100.0])
    _, jac = crisp_rates(hdc_crisp, p, xs, picks, 0.5, u)
    for i, h in ((1, 1e-7), (2, 1.0), (3, 1.0)):
        up, dn = xs.copy(), xs.copy()
        up[i] += h
        dn[i] -= h
        fd = (crisp_rates(hdc_crisp, p, up, picks, 0.5, u)[0][i]
              - crisp_rates(hdc_crisp, p, dn, picks, 0.5, u)[0][i]) / (2 * h)  # fmt: skip
        smooth = np.ones(n, bool)
        if i == 1:
            smooth = (np.abs(np.abs(xs[1]) - p.eps) > 1e-6) & (np.abs(xs[1]) > 1e-6)
        np.testing.assert_allclose(jac[i, smooth], fd[smooth], rtol=1e-5, atol=1e-6)
    assert np.all(jac[0] == 0.0)
