"""The deterministic design of crisp samples over the alpha-cuts, and its nested envelope."""

import itertools

import numpy as np
import pytest

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.solver import sampling
from fuzzy_hdc_ros.solver.sampling import cut_bounds, design, envelope, neighbours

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
    for corner in itertools.product((0, 2), (5,), (-1, 1), (0, 1), (0, 1)):
        assert np.any(np.all(np.isclose(lvl0, corner), axis=1)), corner


def test_the_counts_of_vertices_edge_points_and_sobol_points():
    """Per level with u uncertain inputs and m picks: 2^(u+m) vertices, u * E * 2^(u+m-1)
    edge points, n Sobol points. The core level of a triangle loses that dimension."""
    lv = alpha_levels(3)  # 0, 0.5, 1
    d = design(TRAPS, 2, lv, 8, seed=1, edge_points=3)
    for k, unc in ((0, 2), (1, 2), (2, 1)):  # TRAPS[0] is a triangle: crisp at alpha = 1
        sel = d.level == k
        nv = 2 ** (unc + 2)
        assert np.count_nonzero(d.kind[sel] == sampling.VERTEX) == nv
        assert np.count_nonzero(d.kind[sel] == sampling.EDGE) == unc * 3 * nv // 2
        assert np.count_nonzero(d.kind[sel] == sampling.SOBOL) == 8


def test_edge_points_lie_on_edges_with_extreme_picks_and_nest_by_tier():
    """An edge point has exactly one input strictly inside its cut, every other uncertain
    coordinate (the picks included) at 0 or 1; the tier-0 edge points are those of the next
    coarser grid (E = 3: only the midpoint), so the half design is a design of its own."""
    d = design(TRAPS, 2, alpha_levels(4), 0, edge_points=3)
    edge = d.kind == sampling.EDGE
    u = d.unit[edge]
    inner = (u > 0) & (u < 1)
    assert np.all(inner.sum(axis=1) == 1)
    assert np.all(inner[:, len(TRAPS) :].sum(axis=1) == 0)  # never a pick
    frac = u[inner]
    assert set(np.round(frac, 12)) == {0.25, 0.5, 0.75}
    half = d.tier[edge] == 0
    assert np.all(np.isclose(frac[half], 0.5)) and np.all(~np.isclose(frac[~half], 0.5))
    assert np.all(d.tier[d.kind == sampling.VERTEX] == 0)


def test_same_seed_same_design_other_seed_other_points():
    lv = alpha_levels(3)
    a, b, c = (design(TRAPS, 1, lv, 8, seed=s) for s in (1, 1, 2))
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.array_equal(a.values, c.values)
    assert a.count(sampling.VERTEX) == c.count(sampling.VERTEX)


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


def test_edge_points_find_an_interior_extreme_the_vertices_miss():
    """x = -(v0 - 1)^2 peaks inside every cut [0, 2] of input 0 (an interval: core = support),
    on an edge of the box: the vertices give -1, the edge midpoint the true maximum 0."""
    lv = alpha_levels(2)
    traps = [(0.0, 0.0, 2.0, 2.0), (-1.0, 0.0, 0.5, 1.0)]
    for e, want in ((0, -1.0), (1, 0.0)):
        d = design(traps, 0, lv, 0, edge_points=e)
        x = -((d.values[:, 0] - 1.0) ** 2)
        assert envelope(x[None], d.level, 2)[0, 0, 1] == pytest.approx(want)


def test_neighbours_move_along_one_dimension_of_the_holders_box():
    d = design(TRAPS, 1, alpha_levels(3), 0, edge_points=1)
    holder = int(np.flatnonzero(d.kind == sampling.EDGE)[0])
    lv, pts = neighbours(d, np.array([holder]), 0.25, 100)
    assert np.all(lv == d.level[holder])
    moved = np.abs(pts - d.unit[holder]) > 1e-12
    assert np.all(moved.sum(axis=1) == 1)  # one coordinate at a time
    assert np.all(np.isclose(np.abs(pts - d.unit[holder]).max(axis=1), 0.25))
    assert np.all((pts >= 0) & (pts <= 1))
    have = {tuple(np.round(u, 12)) for u in d.unit[d.level == d.level[holder]]}
    assert not any(tuple(np.round(u, 12)) in have for u in pts)  # only new points
    assert len(neighbours(d, np.array([holder]), 0.25, 2)[0]) == 2  # the limit holds


def _neighbours_one_by_one(d, holders, step, limit):
    """The candidates as the definition lists them, point by point: holders in turn from
    every level, each uncertain dimension, minus then plus; a point already seen (the
    design's or an earlier candidate's, rounded to 1e-12) is left out."""
    have = {(int(k), tuple(np.round(u, 12) + 0.0)) for k, u in zip(d.level, d.unit, strict=True)}
    by_level = [[int(s) for s in holders if d.level[s] == k] for k in sorted(set(d.level[holders]))]
    turns = [s for i in range(max(map(len, by_level), default=0))
             for group in by_level if i < len(group) for s in [group[i]]]  # fmt: skip
    lv, pts = [], []
    for s in turns:
        k = int(d.level[s])
        for j in range(d.unit.shape[1]):
            if not d.hi[k, j] > d.lo[k, j]:
                continue
            for sign in (-1.0, 1.0):
                u = d.unit[s].copy()
                u[j] = min(max(u[j] + sign * step, 0.0), 1.0)
                key = (k, tuple(np.round(u, 12) + 0.0))
                if key in have:
                    continue
                have.add(key)
                lv.append(k)
                pts.append(u)
                if len(lv) >= limit:
                    return np.array(lv), np.array(pts)
    return np.array(lv, dtype=np.int64), np.array(pts).reshape(-1, d.unit.shape[1])


@pytest.mark.parametrize("seed", range(4))
def test_neighbours_are_those_of_the_definition_point_by_point(seed):
    rng = np.random.default_rng(seed)
    d = design(TRAPS, 1, alpha_levels(5), int(rng.integers(0, 6)), edge_points=int(seed % 2))
    holders = rng.choice(d.size, size=int(rng.integers(1, 40)), replace=False)
    for step, limit in ((0.5, 1000), (0.25, 37), (0.125, 5)):
        lv, pts = neighbours(d, holders, step, limit)
        want_lv, want_pts = _neighbours_one_by_one(d, holders, step, limit)
        np.testing.assert_array_equal(lv, want_lv)
        np.testing.assert_array_equal(pts, want_pts)


def test_an_extended_design_keeps_its_order_and_tiers():
    d = design(TRAPS, 1, alpha_levels(3), 4, edge_points=1)
    lv, pts = neighbours(d, np.arange(d.size), 0.125, 10)
    e = d.extended(lv, pts, sampling.REFINED, 1)
    assert e.size == d.size + len(lv) and np.all(np.diff(e.level) >= 0)
    old = e.kind != sampling.REFINED
    np.testing.assert_array_equal(np.sort(e.tier[old]), np.sort(d.tier))
    assert np.all(e.tier[~old] == 1)


def test_bad_designs_are_rejected():
    with pytest.raises(InvalidInputError):
        design(TRAPS, 0, alpha_levels(3), -1)
    with pytest.raises(InvalidInputError, match="uncertain dimensions"):
        design([(0, 1, 1, 2)] * 11, 0, alpha_levels(3), 4)
    with pytest.raises(InvalidInputError, match="edge points"):
        design(TRAPS, 0, alpha_levels(3), 0, edge_points=2)
