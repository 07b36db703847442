"""The level loops of the dry-friction right-hand side (the signum's level-independent
coefficients, the product by a crisp factor, the shorter loops of crisp parameters) and the
interval product bit for bit against their earlier branching form, frozen in plain Python
(``test/support/frozen_dry_friction.py``), on random fuzzy states and parameters."""

from __future__ import annotations

import frozen_dry_friction as frozen
import numpy as np
import pytest

from fuzzy_hdc_ros.fuzzy import interval as iv
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.signum import sgn_coeffs, sgn_cut
from fuzzy_hdc_ros.models import dry_friction

SPECIAL = (0.0, -0.0, 1.0, -1.0, 2.5, -3.0, 1e-300, np.inf, -np.inf)


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def _cut(rng: np.random.Generator) -> tuple[float, float]:
    """An ordered cut: degenerate, from special values, or random of random scale."""
    kind = rng.integers(4)
    if kind == 0:
        v = float(rng.choice(SPECIAL[:7]))
        return v, v
    if kind == 1:
        a, b = sorted(float(v) for v in rng.choice(SPECIAL, 2))
        return a, b
    a, b = sorted(rng.normal(size=2) * 10.0 ** rng.integers(-6, 4))
    return float(a), float(b)


def test_product_is_the_branching_one_bit_for_bit():
    rng = np.random.default_rng(29)
    for _ in range(20000):
        a, b = _cut(rng), _cut(rng)
        with np.errstate(invalid="ignore"):
            got = iv.mul(*a, *b)
            want = frozen.mul(*a, *b)
        assert (_bits(got) == _bits(want)).all(), (a, b, got, want)


def test_crisp_product_is_the_general_one_bit_for_bit():
    rng = np.random.default_rng(31)
    for _ in range(20000):
        c, b = _cut(rng)[0], _cut(rng)
        with np.errstate(invalid="ignore"):
            got = iv.mul_crisp(c, *b)
            want = iv.mul(c, c, *b)
            old = frozen.mul(c, c, *b)
        assert (_bits(got) == _bits(want)).all() and (_bits(got) == _bits(old)).all(), (c, b)


def test_the_packed_flag_marks_crisp_a_and_mu_and_no_offset():
    levels = alpha_levels(5)
    flag = {}
    for name, values in {
        "paper": {},
        "crisp": {"a": 0.0, "mu": 1.5},
        "a as a degenerate trapezoid": {"a": [0.7, 0.7, 0.7]},
        "fuzzy a": {"a": [0.8, 0.9, 1.1, 1.3]},
        "fuzzy mu": {"mu": [0.3, 0.4, 0.5]},
        "an offset": {"disturbance_spread": [-0.1, 0.0, 0.2]},
        "a crisp offset": {"disturbance_spread": 0.1},
    }.items():
        packed = dry_friction.MODEL.make_params(values).pack(levels, 1e-5)
        assert len(packed) == 2 + 7 * len(levels) + 1, name
        flag[name] = packed[-1]
    assert flag == {
        "paper": 1.0, "crisp": 1.0, "a as a degenerate trapezoid": 1.0, "fuzzy a": 0.0,
        "fuzzy mu": 0.0, "an offset": 0.0, "a crisp offset": 0.0,
    }  # fmt: skip


def test_signum_cut_and_coefficients_are_the_branching_one_bit_for_bit():
    rng = np.random.default_rng(30)
    for _ in range(20000):
        eps = float(rng.choice([0.0, 1e-4, 1e-3, 0.5]))
        vbar = float(rng.choice([-1.0, 1.0])) * eps * float(rng.uniform(0, 2))
        if rng.integers(5) == 0:
            vbar = float(rng.choice([0.0, -0.0, eps, -eps]))
        delta, r = float(rng.uniform()), float(rng.uniform())
        got, want = sgn_cut(vbar, eps, delta, r), frozen.sgn_cut(vbar, eps, delta, r)
        a, b, c = sgn_coeffs(vbar, eps)
        w = delta * r * b
        assert (_bits(got) == _bits(want)).all(), (vbar, eps, delta, r)
        assert (_bits((a + w, c - w)) == _bits(want)).all(), (vbar, eps, delta, r)


def _fuzzy_state(rng: np.random.Generator, k: int) -> np.ndarray:
    """(2, K, 2) nested cuts around a random core, of random widths and scales."""
    x = np.empty((2, k, 2))
    for i in range(2):
        scale = 10.0 ** rng.integers(-6, 2)
        mid = rng.normal() * scale
        if i == 1 and rng.integers(3) == 0:  # the core inside the signum's transition
            mid = rng.uniform(-1e-4, 1e-4)
        lo = np.sort(rng.uniform(0, scale, k))[::-1]
        hi = np.sort(rng.uniform(0, scale, k))[::-1]
        if rng.integers(4) == 0:  # crisp
            lo[:] = hi[:] = 0.0
        x[i, :, 0] = mid - lo
        x[i, :, 1] = mid + hi
    return x


@pytest.mark.parametrize("k", [2, 5, 11])
def test_dry_friction_rhs_is_the_branching_one_bit_for_bit(k):
    rng = np.random.default_rng(k)
    levels = alpha_levels(k)
    variants = [
        {},
        {"a": [0.8, 0.9, 1.1, 1.3], "mu": [0.3, 0.4, 0.5]},
        {"eps": 0.0, "disturbance_spread": [-0.1, 0.0, 0.2]},
        {"mu": 0.0, "a": [0.0, 0.5, 1.0], "delta": 1.0},
        # crisp a and mu, d = 0: the shorter level loop (the packed flag)
        {"a": 0.0, "mu": 1.5},
        {"a": 2.0, "mu": 0.0, "eps": 0.0},
        {"a": [0.7, 0.7, 0.7], "mu": 0.4, "delta": 1.0},
    ]
    for values in variants:
        packed = dry_friction.MODEL.make_params(values).pack(levels, 1e-5)
        for _ in range(300):
            x = _fuzzy_state(rng, k)
            u = np.array([float(rng.choice([0.0, -0.0, rng.normal()]))])
            for comp in (-1, 0, 1):
                got = np.zeros_like(x)
                want = np.zeros_like(x)
                dry_friction.rhs(0.0, x, u, packed, comp, got)
                frozen.rhs(0.0, x, u, packed, comp, want)
                assert (_bits(got) == _bits(want)).all(), (values, comp, x)
