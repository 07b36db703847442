"""Scalar interval helpers against brute-force images of sampled points."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzy_hdc_ros.fuzzy import interval as iv

num = st.floats(-1e6, 1e6, allow_nan=False)


def ival(a, b):
    return (min(a, b), max(a, b))


def image(f, *boxes, n=9):
    grids = np.meshgrid(*[np.linspace(lo, hi, n) for lo, hi in boxes])
    vals = np.vectorize(f)(*grids)
    return vals.min(), vals.max()


@settings(max_examples=200, deadline=None)
@given(num, num, num, num)
def test_mul_and_div(a, b, c, d):
    (alo, ahi), (blo, bhi) = ival(a, b), ival(c, d)
    lo, hi = iv.mul(alo, ahi, blo, bhi)
    ilo, ihi = image(lambda x, y: x * y, (alo, ahi), (blo, bhi))
    assert math.isclose(lo, ilo, rel_tol=1e-12, abs_tol=1e-9)
    assert math.isclose(hi, ihi, rel_tol=1e-12, abs_tol=1e-9)
    blo, bhi = abs(blo) + 1.0, abs(blo) + 1.0 + abs(bhi - blo)
    lo, hi = iv.div_pos(alo, ahi, blo, bhi)
    ilo, ihi = image(lambda x, y: x / y, (alo, ahi), (blo, bhi))
    assert math.isclose(lo, ilo, rel_tol=1e-12, abs_tol=1e-9)
    assert math.isclose(hi, ihi, rel_tol=1e-12, abs_tol=1e-9)


@settings(max_examples=200, deadline=None)
@given(num, num, st.floats(-3, 3))
def test_abs_exp_scale(a, b, c):
    lo, hi = ival(a, b)
    assert iv.iabs(lo, hi) == image(abs, (lo, hi), n=101) or (lo < 0 < hi)
    mlo, mhi = iv.iabs(lo, hi)
    assert mlo >= 0 and mhi == max(abs(lo), abs(hi))
    if lo < 0 < hi:
        assert mlo == 0.0
    e = iv.exp_neg(mlo / 1e6, mhi / 1e6, 0.1, 0.1)
    assert e == (math.exp(-mhi / 1e6 / 0.1), math.exp(-mlo / 1e6 / 0.1))
    # an interval scale: the image of exp(-x / s) over the box, by brute force
    s_lo, s_hi = 0.05, 0.05 + abs(c)
    got = iv.exp_neg(mlo / 1e6, mhi / 1e6, s_lo, s_hi)
    ref = image(lambda x, s: math.exp(-x / s), (mlo / 1e6, mhi / 1e6), (s_lo, s_hi))
    assert math.isclose(got[0], ref[0], rel_tol=1e-12) and math.isclose(
        got[1], ref[1], rel_tol=1e-12
    )
    s = iv.scale(c, lo, hi)
    assert s[0] <= s[1] and set(s) == {c * lo, c * hi}


def test_signed_sqrt_regularized():
    dp = 1e3
    inv = 1 / math.sqrt(dp)
    xs = np.linspace(-5e3, 5e3, 2001)
    r = np.array([iv.signed_sqrt(x, dp, inv) for x in xs])
    assert np.all(np.diff(r) > 0)  # increasing
    assert iv.signed_sqrt(dp, dp, inv) == math.sqrt(dp)  # continuous at dp
    assert math.isclose(iv.signed_sqrt(dp * (1 - 1e-12), dp, inv), math.sqrt(dp))
    assert iv.signed_sqrt(-4e6, dp, inv) == -2e3 and iv.signed_sqrt(10.0, dp, inv) == 10 * inv
    assert iv.signed_sqrt(-9.0, 0.0, 0.0) == -3.0  # dp = 0: the exact form
