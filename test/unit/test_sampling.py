"""The deterministic design of crisp samples over the alpha-cuts, and its nested envelope."""

import numpy as np
import pytest

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.solver.sampling import cut_bounds, design, envelope

TRAPS = [(0.0, 1.0, 1.0, 2.0), (5.0, 5.0, 5.0, 5.0), (-1.0, 0.0, 0.5, 1.0)]


def test_every_sample_lies_in_its_levels_cut_and_vertices_are_there():
    lv = alpha_levels(5)
    d = design(TRAPS, 2, lv, 16, seed=3)
    r = d.r()
    for j, t in enumerate(TRAPS):
        lo, hi = cut_bounds(t, r)
        assert np.all(d.values[:, j] >= lo) and np.all(d.values[:, j] <= hi)
    assert np.all((d.picks >= 0) & (d.picks <= 1))
    assert np.all(np.diff(d.level) >= 0)  # ascending by level
    # every corner of the support box is a sample of level 0 (dims 0, 2 and both picks)
    lvl0 = np.column_stack([d.values, d.picks])[d.level == 0]
    for corner in [(0, 5, -1, 0, 0), (2, 5, 1, 1, 1), (0, 5, 1, 0, 1)]:
        assert np.any(np.all(np.isclose(lvl0, corner), axis=1))


def test_same_seed_same_design_other_seed_other_points():
    lv = alpha_levels(3)
    a, b, c = (design(TRAPS, 1, lv, 8, seed=s) for s in (1, 1, 2))
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.array_equal(a.values, c.values)
    assert a.n_vertices == c.n_vertices


def test_envelope_of_a_linear_map_is_the_exact_cut_and_nests():
    """x = v0 - 2 v2 is linear in the inputs: its range over a box is reached at vertices,
    so the envelope equals the interval-arithmetic cut at every level, and cuts nest."""
    lv = alpha_levels(6)
    d = design(TRAPS, 0, lv, 32, seed=0)
    x = d.values[:, 0] - 2.0 * d.values[:, 2]
    env = envelope(x[None, :], d.level, len(lv))[0]
    lo0, hi0 = cut_bounds(TRAPS[0], lv)
    lo2, hi2 = cut_bounds(TRAPS[2], lv)
    np.testing.assert_allclose(env[:, 0], lo0 - 2 * hi2, atol=1e-12)
    np.testing.assert_allclose(env[:, 1], hi0 - 2 * lo2, atol=1e-12)
    assert np.all(np.diff(env[:, 0]) >= 0) and np.all(np.diff(env[:, 1]) <= 0)


def test_envelope_nests_even_for_a_non_monotone_map():
    lv = alpha_levels(4)
    d = design(TRAPS, 1, lv, 64, seed=5)
    x = np.sin(7 * d.values[:, 0]) * d.picks[:, 0]
    env = envelope(x[None, :], d.level, len(lv))[0]
    assert np.all(np.diff(env[:, 0]) >= 0) and np.all(np.diff(env[:, 1]) <= 0)


def test_bad_designs_are_rejected():
    with pytest.raises(InvalidInputError):
        design(TRAPS, 0, alpha_levels(3), -1)
    with pytest.raises(InvalidInputError, match="uncertain dimensions"):
        design([(0, 1, 1, 2)] * 11, 0, alpha_levels(3), 4)
