"""The cylinder's interval right-hand side bit for bit against its earlier form
(``test/support/hdc_rhs_before.py``, frozen), and the hoisted signum against ``sgn_cut``,
on random fuzzy states: crisp and degenerate cuts, cuts straddling and touching zero,
positions outside the stroke, fuzzy and crisp parameters, with and without leakage, every
sign case of the velocity and the valve command."""

from __future__ import annotations

import numpy as np
import pytest
from hdc_rhs_before import rhs_before

from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.signum import sgn_cut, sgn_parts
from fuzzy_hdc_ros.models import hdc
from fuzzy_hdc_ros.models.hdc import PA, PB, HdcParams, V, Y

#: the (lo, hi) of a state's core and the scale of its spreads
CENTRES = {Y: (0.1, 0.02), V: (0.0, 0.05), PA: (2e6, 3e5), PB: (3e6, 3e5)}
FUZZY = {
    "piston_area_a": (7.5e-4, 8.04e-4, 8.5e-4),
    "area_ratio": (1.85, 1.9, 1.95),
    "mass": (18.0, 20.0, 23.0),
    "bulk_modulus": (0.8e9, 1.0e9, 1.2e9),
    "supply_pressure": (9.5e6, 10e6, 10e6, 10.5e6),
    "tank_pressure": (0.05e6, 0.1e6, 0.15e6),
    "valve_flow_gain": (1.7e-7, 1.8e-7, 1.9e-7),
    "viscous_friction": (150.0, 175.0, 200.0),
    "coulomb_friction": (100.0, 120.0, 140.0),
    "stiction_friction": (50.0, 65.0, 80.0),
    "stribeck_velocity": (0.015, 0.0174, 0.02),
}
LEAKS = {"valve_leakage": (1e-13, 4e-13, 1e-12), "piston_leakage": 1.5e-14}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _state(rng: np.random.Generator, k: int, kind: str) -> np.ndarray:
    """A fuzzy state of nested cuts: ``crisp`` (every cut one point), ``degenerate`` (some
    cuts repeat the next one inward, some are points), else spreads at every level."""
    x = np.empty((4, k, 2))
    for i, (c, s) in CENTRES.items():
        mid = c + s * rng.normal()
        if i == V and rng.random() < 0.3:
            mid = rng.choice([0.0, 5e-4, -5e-4, 2e-3, -0.3])  # at rest, in the signum band
        if i == Y and rng.random() < 0.2:
            mid = rng.choice([0.0, 0.2, -1e-3, 0.2 + 1e-3])  # at and beyond the stops
        lo = hi = mid
        if kind != "crisp" and rng.random() < 0.7:
            half = abs(s) * 0.01 * rng.random()
            lo, hi = mid - half * rng.random(), mid + half * rng.random()
        for j in range(k - 1, -1, -1):
            x[i, j] = lo, hi
            if kind == "crisp" or (kind == "degenerate" and rng.random() < 0.5):
                continue  # the next level outward repeats this cut
            lo -= abs(s) * 0.01 * rng.random()
            hi += abs(s) * 0.01 * rng.random()
        if i == V and rng.random() < 0.2:
            # symmetric about 0 (still nested): exponents of 0 at every level
            x[i, :, 1] = np.maximum(np.abs(x[i, :, 0]), np.abs(x[i, :, 1]))
            x[i, :, 0] = -x[i, :, 1]
    assert np.all(x[:, :, 0] <= x[:, :, 1]) and np.all(np.diff(x[:, :, 0], axis=1) >= 0)
    assert np.all(np.diff(x[:, :, 1], axis=1) <= 0)
    return x


def _params(rng: np.random.Generator) -> dict[str, object]:
    p: dict[str, object] = {}
    for name, tri in FUZZY.items():
        if rng.random() < 0.5:
            p[name] = tri
    if rng.random() < 0.4:
        p.update(LEAKS)
    if rng.random() < 0.3:
        p["disturbance_spread"] = (-50.0, 0.0, 30.0)
    p["sqrt_regularization"] = float(rng.choice([0.0, 1e3, 1e5]))
    p["eps"] = float(rng.choice([0.0, 1e-3, 1e-2]))
    p["valve_eps"] = float(rng.choice([0.0, 0.01, 0.1]))
    p["delta"] = float(rng.choice([0.0, 0.6, 1.0]))
    return p


COMMANDS = (0.0, -0.0, 0.004, -0.004, 0.01, -0.01, 0.3, -0.7, 1.0, 2.5, -3.0)


@pytest.mark.parametrize("seed", range(40))
def test_rhs_is_bitwise_the_earlier_form(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.choice([2, 3, 11, 21]))
    params = HdcParams(**_params(rng))
    packed = np.ascontiguousarray(params.pack(alpha_levels(k), 1e-5))
    for case in range(30):
        x = _state(rng, k, ("crisp", "degenerate", "spread")[case % 3])
        u = float(rng.choice(COMMANDS)) if case % 2 else float(rng.normal(0.0, 0.05))
        inputs = np.array([u, float(rng.choice([0.0, 40.0, -2500.0]))])
        for comp in (-1, Y, V, PA, PB):
            garbage = rng.normal(size=x.shape)  # rows the call must not write stay as they are
            got, want = garbage.copy(), garbage.copy()
            hdc.rhs(0.0, x, inputs.copy(), packed, comp, got)
            rhs_before(0.0, x, inputs.copy(), packed, comp, want)
            if not np.array_equal(_bits(got), _bits(want)):
                bad = np.argwhere(_bits(got) != _bits(want))[0].tolist()
                raise AssertionError(
                    f"comp {comp}, u = {u}, case {case}: first difference at {bad}: "
                    f"{got[tuple(bad)]!r} != {want[tuple(bad)]!r}"
                )


def test_hoisted_signum_is_sgn_cut():
    for eps in (0.0, 1e-3):
        for vbar in (-2e-3, -1e-3, -4e-4, -0.0, 0.0, 3e-4, 1e-3, 0.5):
            sign, a, b, c = sgn_parts(vbar, eps)
            for delta in (0.0, 0.6, 1.0):
                for r in alpha_levels(11):
                    w = delta * r * c
                    lo, hi = sgn_cut(vbar, eps, delta, r)
                    assert (
                        _bits(np.array([a + w, b - w])).tolist()
                        == _bits(np.array([lo, hi])).tolist()
                    ), (vbar, eps, delta, r)
                    assert sign == (-1 if vbar <= -eps else (1 if vbar >= eps else 0))
