"""Property-based tests of the level-wise arithmetic against the definitions in MODEL.md."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.number import FuzzyNumber

PROPERTY = settings(max_examples=150)

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
scalars = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
levels = st.integers(2, 12)


@st.composite
def fuzzy(draw, k=None, values=finite):
    kk = draw(levels) if k is None else k
    a, b, c, d = sorted(draw(st.lists(values, min_size=4, max_size=4)))
    return FuzzyNumber.trapezoid(a, b, c, d, kk)


@st.composite
def pair(draw):
    k = draw(levels)
    return draw(fuzzy(k)), draw(fuzzy(k))


@st.composite
def triple(draw):
    k = draw(levels)
    return draw(fuzzy(k)), draw(fuzzy(k)), draw(fuzzy(k))


def close(x: FuzzyNumber, y: FuzzyNumber, tol: float = 1e-9) -> bool:
    scale = 1.0 + max(np.abs(x.cuts).max(), np.abs(y.cuts).max())
    return x.distance(y) <= tol * scale


def is_valid(x: FuzzyNumber) -> bool:
    lo, hi = x.lower, x.upper
    return bool(np.all(lo <= hi) and np.all(np.diff(lo) >= 0) and np.all(np.diff(hi) <= 0))


@PROPERTY
@given(pair(), scalars)
def test_operations_preserve_validity(xy, lam):
    x, y = xy
    for z in (x + y, x - y, lam * x, x * y, abs(x), -x):
        assert is_valid(z)


@PROPERTY
@given(pair())
def test_sum_then_hukuhara_difference_gives_back_x(xy):
    x, y = xy
    z = (x + y).hdiff(y)
    assert z is not None
    assert close(z, x)


@PROPERTY
@given(pair())
def test_minus_is_plus_minus_one_times_and_widths_add(xy):
    x, y = xy
    assert close(x - y, x + (-1.0) * y, 0.0)
    np.testing.assert_allclose(
        (x - y).upper - (x - y).lower,
        (x.upper - x.lower) + (y.upper - y.lower),
        rtol=1e-12,
        atol=1e-9,
    )


@PROPERTY
@given(triple())
def test_hausdorff_is_a_metric(xyz):
    x, y, z = xyz
    assert x.distance(x) == 0.0
    assert x.distance(y) == y.distance(x)
    assert x.distance(z) <= x.distance(y) + y.distance(z) + 1e-9
    if x != y:
        assert x.distance(y) > 0.0


@PROPERTY
@given(pair(), scalars, scalars)
def test_scalar_rules(xy, lam, mu):
    x, y = xy
    assert close(lam * (x + y), lam * x + lam * y)
    assert close((lam * mu) * x, lam * (mu * x))
    assume(lam * mu >= 0)  # (lam + mu) x = lam x + mu x holds only for equal signs
    assert close((lam + mu) * x, lam * x + mu * x)


@PROPERTY
@given(fuzzy(), st.floats(0.1, 10))
def test_hukuhara_difference_missing_when_subtrahend_is_wider(x, grow):
    wider = x + FuzzyNumber.trapezoid(-grow, -grow / 2, grow / 2, grow, x.k)
    assert wider.hdiff(x) is not None
    assert x.hdiff(wider) is None


@PROPERTY
@given(pair())
def test_generalized_hukuhara_difference(xy):
    x, y = xy
    cuts, ok = x.ghdiff(y)
    exact = x.hdiff(y, rtol=0.0)
    if exact is not None:
        np.testing.assert_array_equal(cuts, exact.cuts)
    tol = 1e-9 * (1 + np.abs(x.cuts).max() + np.abs(y.cuts).max())
    for j in range(x.k):  # per cut: x = y + z or y = x + (-1) z (Stefanini 2010)
        z = cuts[j]
        case_i = np.abs(y.cuts[j] + z - x.cuts[j]).max() <= tol
        case_ii = np.abs(x.cuts[j] - z[::-1] - y.cuts[j]).max() <= tol
        assert z[0] <= z[1] and (case_i or case_ii)
    assert ok == is_valid(FuzzyNumber(cuts, check=False))


@PROPERTY
@given(pair())
def test_product_is_the_interval_product(xy):
    x, y = xy
    z = x * y
    for j in range(x.k):
        prods = [a * b for a in x.cuts[j] for b in y.cuts[j]]
        assert z.cuts[j, 0] == min(prods)
        assert z.cuts[j, 1] == max(prods)


@PROPERTY
@given(fuzzy(values=st.floats(-99, 99, allow_nan=False, allow_infinity=False)))
def test_monotone_maps(x):
    # drawn inside +-99, not filtered to it: exp stays finite (an assume() over the whole
    # range of `finite` discarded most draws and failed Hypothesis's health check at times)
    e = x.map(np.exp)
    np.testing.assert_array_equal(e.lower, np.exp(x.lower))
    n = x.map(np.negative, increasing=False)
    assert close(n, -x, 0.0)


def test_constructors_and_invalid_input():
    t = FuzzyNumber.trapezoid(0, 1, 2, 4, 3)
    np.testing.assert_array_equal(t.cuts, [[0, 4], [0.5, 3], [1, 2]])
    assert FuzzyNumber.triangle(0, 1, 2, 2).cuts.tolist() == [[0, 2], [1, 1]]
    assert FuzzyNumber.crisp(3.0, 4).is_crisp()
    with pytest.raises(InvalidInputError):
        FuzzyNumber.trapezoid(0, 2, 1, 3, 5)
    with pytest.raises(InvalidInputError):
        FuzzyNumber.crisp(0.0, 1)
    with pytest.raises(InvalidInputError):
        FuzzyNumber([[0, 1], [-1, 2]])  # not nested
    with pytest.raises(InvalidInputError):
        FuzzyNumber.trapezoid(0, 1, 2, float("nan"), 3)


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        (2.5, (2.5, 2.5, 2.5, 2.5)),
        ([1.0], (1.0, 1.0, 1.0, 1.0)),
        ((1, 2, 4), (1.0, 2.0, 2.0, 4.0)),
        ("140,175,175,210", (140.0, 175.0, 175.0, 210.0)),
        (" -1 , 0, 1 ", (-1.0, 0.0, 0.0, 1.0)),
    ],
)
def test_as_trapezoid_reads_numbers_triangles_and_trapezoids(given, expected):
    from fuzzy_hdc_ros.fuzzy.number import as_trapezoid

    assert as_trapezoid(given) == expected


@pytest.mark.parametrize(
    "bad", [[1, 2], [3, 2, 1], "1,x", [1, 2, 3, 4, 5], [0, float("nan"), 1], True]
)
def test_as_trapezoid_rejects_with_the_name(bad):
    from fuzzy_hdc_ros.fuzzy.number import as_trapezoid

    with pytest.raises(InvalidInputError, match="mass"):
        as_trapezoid(bad, "mass")


@PROPERTY
@given(pair())
def test_branch_ii_is_the_hukuhara_difference_with_minus_g(xg):
    """Branch (ii) of the Euler step, x ⊖ (-1) g, by its definition: the Hukuhara difference
    of x and (-1) g; where it exists the width shrinks by width(g), the core moves as in (i)."""
    x, g = xg
    ii = x.branch_ii(g)
    ref = x.hdiff(-1.0 * g, rtol=0.0)
    assert (ii is None) == (ref is None)
    if ii is not None:
        assert ii == ref
        assert ii.width() == pytest.approx(x.width() - g.width(), abs=1e-9 * (1 + x.width()))
        assert ii.core_mid() == pytest.approx(
            (x + g).core_mid(), abs=1e-9 * (1 + abs(x.core_mid()))
        )
