"""The fuzzy signum of equation (1), corrected: closed form vs. A ⊖ B·vbar, continuity, limits."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzy_hdc_ros.fuzzy.number import FuzzyNumber

K = 11


def definition(vbar: float, eps: float, delta: float) -> FuzzyNumber:
    """A ⊖ B·vbar with the corrected trapezoid B, by the generic arithmetic."""
    a = FuzzyNumber.trapezoid(-1, -1 + delta, 1 - delta, 1, K)
    b = FuzzyNumber.trapezoid(-2 / eps, -(2 - delta) / eps, -delta / eps, 0, K)
    z = a.hdiff(b * vbar)
    assert z is not None, "the Hukuhara difference exists for |vbar| < eps"
    return z


@given(st.floats(-0.999, 0.999), st.floats(0, 1), st.sampled_from([1e-4, 0.01, 1.0]))
def test_closed_form_equals_the_hukuhara_definition(s, delta, eps):
    vbar = s * eps
    got = FuzzyNumber.signum(vbar, eps, delta, K)
    assert got.distance(definition(vbar, eps, delta)) < 1e-9
    r = got.levels
    np.testing.assert_allclose(got.upper - got.lower, 2 * (1 - abs(s)) * (1 - delta * r), atol=1e-9)
    assert got.core_mid() == pytest.approx(s, abs=1e-12)


@pytest.mark.parametrize("delta", [0.0, 0.6, 1.0])
def test_continuous_at_plus_minus_eps_and_crisp_outside(delta):
    eps = 1e-4
    for sign in (-1.0, 1.0):
        inside = FuzzyNumber.signum(sign * eps * (1 - 1e-9), eps, delta, K)
        at = FuzzyNumber.signum(sign * eps, eps, delta, K)
        outside = FuzzyNumber.signum(sign * 2 * eps, eps, delta, K)
        assert at == FuzzyNumber.crisp(sign, K) == outside
        assert inside.distance(at) < 1e-8


def test_value_at_zero_is_the_trapezoid_a():
    got = FuzzyNumber.signum(0.0, 1e-4, 0.6, K)
    assert got.distance(FuzzyNumber.trapezoid(-1, -0.4, 0.4, 1, K)) < 1e-15


def test_limit_eps_delta_to_zero_is_the_interval_signum():
    got = FuzzyNumber.signum(0.0, 1e-12, 0.0, K)
    np.testing.assert_array_equal(got.cuts, np.tile([-1.0, 1.0], (K, 1)))


def test_eps_zero_is_the_crisp_sign_of_equation_1():
    assert FuzzyNumber.signum(0.0, 0.0, 0.6, K) == FuzzyNumber.crisp(-1.0, K)
    assert FuzzyNumber.signum(1e-300, 0.0, 0.6, K) == FuzzyNumber.crisp(1.0, K)
