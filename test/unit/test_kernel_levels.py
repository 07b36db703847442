"""The kernel's level loops in both their forms (on the flat views, and on the (n, K, 2)
arrays: :mod:`fuzzy_hdc_ros.solver.kernel`, ``_FLAT``) against plain numpy interval
arithmetic, compiled, on random fuzzy states, increments of both signs, and non-finite
values: branch (ii)'s existence, the increment, and the three ways of applying a branch."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_hdc_ros.solver import kernel

N, K = 3, 11


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def _state(rng: np.random.Generator) -> np.ndarray:
    """(N, K, 2) nested cuts: random core, random widths, now and then crisp."""
    mid = rng.normal(size=(N, 1)) * 10.0 ** rng.integers(-3, 3)
    lo = np.sort(rng.uniform(0, 1, (N, K)), axis=1)[:, ::-1] * rng.uniform(0, 2)
    hi = np.sort(rng.uniform(0, 1, (N, K)), axis=1)[:, ::-1] * rng.uniform(0, 2)
    if rng.integers(4) == 0:
        lo[:] = hi[:] = 0.0
    return np.stack([mid - lo, mid + hi], axis=2)


def _increment(rng: np.random.Generator, nan: bool = True) -> np.ndarray:
    """An increment that branch (ii) may or may not turn into a fuzzy number: a random
    fuzzy number times a random scale, sometimes with a cut out of nesting or a non-finite
    value (NaN only when ``nan``)."""
    g = _state(rng) * rng.uniform(-2, 2)
    g.sort(axis=2)
    if rng.integers(3) == 0:  # one cut out of nesting
        g[rng.integers(N), rng.integers(K)] += rng.normal(size=2)
    if rng.integers(8) == 0:
        bad = [np.inf, -np.inf, np.nan] if nan else [np.inf, -np.inf]
        g[rng.integers(N), rng.integers(K), rng.integers(2)] = rng.choice(bad)
    return g


def _exists(x: np.ndarray, g: np.ndarray) -> bool:
    lo, hi = x[:, 0] + g[:, 1], x[:, 1] + g[:, 0]
    return not (np.any(lo > hi) or np.any(lo[1:] < lo[:-1]) or np.any(hi[1:] > hi[:-1]))


def _applied(x: np.ndarray, g: np.ndarray, branch: int) -> np.ndarray:
    if branch == kernel.BRANCH_I:
        return x + g
    a, b = x[:, 0] + g[:, 1], x[:, 1] + g[:, 0]
    if branch == kernel.BRANCH_II:
        return np.stack([a, b], axis=1)
    # the g-difference: the hull, over the levels from the core out to this one
    lo = np.minimum.accumulate(np.minimum(a, b)[::-1])[::-1]
    hi = np.maximum.accumulate(np.maximum(a, b)[::-1])[::-1]
    return np.stack([lo, hi], axis=1)


def _base(i: int) -> np.uint64:
    return np.uint64(2 * K * i)


def _exists_flat(x: np.ndarray, g: np.ndarray, i: int) -> bool:
    return kernel._ii_exists(x.ravel(), g.ravel(), _base(i), np.uint64(K))


def _exists_cuts(x: np.ndarray, g: np.ndarray, i: int) -> bool:
    """The (n, K, 2) form scales f by h itself: h = 1 leaves the increment as it is."""
    return kernel._scale_check(g.copy(), x, i, 1.0)


@pytest.mark.parametrize("exists", [_exists_flat, _exists_cuts])
def test_branch_ii_exists_as_numpy_says(exists):
    rng = np.random.default_rng(290)
    seen = set()
    for _ in range(400):
        x, g = _state(rng), _increment(rng)
        with np.errstate(invalid="ignore"):
            for i in range(N):
                want = _exists(x[i], g[i])
                assert exists(x, g, i) == want, (i, x[i], g[i])
                seen.add(want)
    assert seen == {True, False}


def test_both_forms_make_the_increment_as_numpy_does():
    rng = np.random.default_rng(289)
    for _ in range(100):
        f, h = _increment(rng), float(rng.uniform(1e-6, 1e-2))
        with np.errstate(invalid="ignore", over="ignore"):
            want = f * h
            for i in range(N):
                flat, cuts = f.copy(), f.copy()
                kernel._scale(flat.ravel(), _base(i), _base(i) + np.uint64(2 * K), h)
                kernel._scale_check(cuts, _state(rng), i, h)
                for got in (flat, cuts):
                    assert (_bits(got[i]) == _bits(want[i])).all()
                    others = [j for j in range(N) if j != i]
                    assert (_bits(got[others]) == _bits(f[others])).all()


def _apply_flat(x: np.ndarray, g: np.ndarray, i: int, branch: int) -> bool:
    return kernel._apply(x.ravel(), g.ravel(), _base(i), np.uint64(K), branch)


def _apply_cuts(x: np.ndarray, g: np.ndarray, i: int, branch: int) -> bool:
    return kernel._apply_cuts(x, g, i, branch)


@pytest.mark.parametrize("apply", [_apply_flat, _apply_cuts])
@pytest.mark.parametrize("branch", [kernel.BRANCH_I, kernel.BRANCH_II, kernel.BRANCH_G])
def test_applied_branch_is_numpy_bit_for_bit(branch, apply):
    rng = np.random.default_rng(291 + branch)
    finite = set()
    for _ in range(400):
        # the hull's min and max skip a NaN as Python's do (numpy's propagate it)
        x, g = _state(rng), _increment(rng, nan=branch != kernel.BRANCH_G)
        with np.errstate(invalid="ignore"):
            for i in range(N):
                want = _applied(x[i], g[i], branch)
                got = x.copy()
                ok = apply(got, g, i, branch)
                assert (_bits(got[i]) == _bits(want)).all(), (i, branch)
                others = [j for j in range(N) if j != i]
                assert (_bits(got[others]) == _bits(x[others])).all()  # only component i
                assert ok == bool(np.isfinite(want).all())
                finite.add(ok)
    assert finite == {True, False}
