"""The fuzzy Euler solver against independent expectations: branch widths, crisp Euler,
the core-midpoint recursion, linear width recursions, fallbacks and divergence."""

import math

import numpy as np
import pytest
from numba import njit

from fuzzy_hdc_ros.models.base import ModelSpec, StateInfo
from fuzzy_hdc_ros.models.dry_friction import DryFrictionParams
from fuzzy_hdc_ros.models.signatures import RHS, no_post
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Stepper, initial_state, simulate
from fuzzy_hdc_ros.solver.signals import parse

RULES = choice.names()


@njit(RHS)
def _const_rhs(t, x, inputs, params, comp, out):
    """f = the fuzzy number stored in params[0:2K] (K cuts), for every state."""
    k = x.shape[1]
    for i in range(x.shape[0]):
        for j in range(k):
            out[i, j, 0] = params[2 * j]
            out[i, j, 1] = params[2 * j + 1]


class _ConstParams:
    def __init__(self, cuts):
        self.cuts = np.asarray(cuts, float)

    def pack(self, levels, dt):
        return self.cuts.ravel().copy()


CONST = ModelSpec(
    "const",
    (StateInfo("position", "m"), StateInfo("velocity", "m/s")),
    ("u",),
    _const_rhs,
    no_post,
    _ConstParams,
    (1, 0),
)


def _const_stepper(x_width, g_cuts, rule, h=0.1):
    k = len(g_cuts)
    x0 = initial_state(CONST, k, {"position": (-x_width, 0, 0, x_width), "velocity": 0.0})
    return Stepper(
        CONST, _ConstParams(g_cuts), x0, h, choice.get(rule), choice.pack_params(CONST.state_names)
    )


def test_branch_i_widens_and_ii_narrows_by_the_width_of_g():
    g = np.array([[-1.0, 2.0], [0.0, 1.0], [0.5, 0.5]])  # width(g) per level: 3, 1, 0
    h = 0.1
    wide = _const_stepper(1.0, g, "hukuhara", h)
    narrow = _const_stepper(1.0, g, "certain", h)
    x0 = wide.x.copy()
    wide.advance(1, [parse("const:0")])
    narrow.advance(1, [parse("const:0")])
    w0 = x0[0, :, 1] - x0[0, :, 0]
    wg = h * (g[:, 1] - g[:, 0])
    np.testing.assert_allclose(wide.x[0, :, 1] - wide.x[0, :, 0], w0 + wg, atol=1e-15)
    np.testing.assert_allclose(narrow.x[0, :, 1] - narrow.x[0, :, 0], w0 - wg, atol=1e-15)
    mid = lambda x: 0.5 * (x[0, -1, 0] + x[0, -1, 1])  # noqa: E731
    assert mid(wide.x) == pytest.approx(mid(narrow.x)) == pytest.approx(mid(x0) + h * 0.5)
    assert narrow.counts[0].tolist() == [0, 1, 0]


def test_branch_ii_missing_falls_back_to_i_and_is_counted():
    g = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    st = _const_stepper(0.01, g, "certain", 0.1)  # width(x) 0.02 < width(h g) 0.2
    # step 1: (ii) missing -> (i), width 0.22; step 2: (ii) exists -> 0.02; step 3 as step 1
    st.advance(3, [parse("const:0")])
    assert st.counts[0].tolist() == [2, 1, 2]
    assert st.x[0, 0, 1] - st.x[0, 0, 0] == pytest.approx(0.02 + 0.2)


def _crisp_euler(n, h, a=1.0, mu=0.4, eps=1e-4, y=0.0, v=1.0, sat=True):
    """Independent scalar Euler of y' = v, v' = sin t - a v - mu s(v) - y."""
    for k in range(n):
        t = k * h
        crisp_sign = 1.0 if v > 0 else -1.0
        s = min(1.0, max(-1.0, v / eps)) if sat and eps > 0 else crisp_sign
        acc = math.sin(t) - a * v - mu * s - y
        y, v = y + h * v, v + h * acc
    return y, v


def test_crisp_limit_is_the_crisp_euler_solution():
    st = make_stepper("dry_friction", 5, "friction", 1e-3, params={"eps": 0.0})
    st.advance(5000, [parse("sin")])
    y, v = _crisp_euler(5000, 1e-3, eps=0.0, sat=False)
    assert np.all(st.x[:, :, 0] == st.x[:, :, 1])  # stays crisp
    np.testing.assert_allclose(st.x[0, :, 0], y, rtol=1e-12)
    np.testing.assert_allclose(st.x[1, :, 0], v, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("rule", RULES)
def test_core_midpoints_follow_crisp_euler_with_saturated_sign(rule):
    """Both branches move the core midpoint by mid(g), and mid Sgn(v) = clamp(vbar/eps)."""
    h, n = 1e-4, 30000
    st = make_stepper("dry_friction", 7, rule, h)
    st.advance(n, [parse("sin")])
    y, v = _crisp_euler(n, h)
    mid = 0.5 * (st.x[:, -1, 0] + st.x[:, -1, 1])
    assert mid[0] == pytest.approx(y, abs=1e-9)
    assert mid[1] == pytest.approx(v, abs=1e-9)


def _width_run(rule, n, h):
    x0 = {"position": (-0.1, -0.05, 0.05, 0.1), "velocity": (0.9, 0.95, 1.05, 1.1)}
    st = make_stepper("dry_friction", 4, rule, h, initial=x0)
    sol = simulate(st, n * h, [parse("sin")], 1)
    return sol, np.array([[0.2, 0.2]])


@pytest.mark.parametrize(("rule", "sign"), [("hukuhara", 1.0), ("certain", -1.0)])
def test_support_widths_follow_the_linear_recursion_away_from_v_0(rule, sign):
    """Sgn is crisp while |core v| >= eps: widths obey w' = ±M w, M = [[0, 1], [1, a]]."""
    h, n = 1e-3, 400
    sol, _ = _width_run(rule, n, h)
    assert np.all(sol.core_mid("velocity") > 1e-4)
    m = np.array([[0.0, 1.0], [1.0, 1.0]])
    w = np.array([0.2, 0.2])
    for _ in range(n):
        w = w + sign * h * (m @ w)
    got = np.array([sol.width("position")[-1], sol.width("velocity")[-1]])
    np.testing.assert_allclose(got, w, rtol=1e-10)


def test_rule_1_grows_at_the_golden_ratio():
    """Support width growth rate = largest eigenvalue of M = (1 + sqrt 5) / 2 for a = 1."""
    from fuzzy_hdc_ros.offline.paper import growth_rate

    st = make_stepper("dry_friction", 3, "hukuhara", 1e-4)
    sol = simulate(st, 20.0, [parse("sin")], 100)
    assert growth_rate(sol.t, sol.width("position")) == pytest.approx((1 + 5**0.5) / 2, rel=2e-3)


@pytest.mark.parametrize("rule", RULES)
def test_cuts_stay_nested_and_branches_are_recorded(rule):
    st = make_stepper("dry_friction", 6, rule, 1e-4)
    sol = simulate(st, 4.0, [parse("sin")], 10)
    lo, hi = sol.x[..., 0], sol.x[..., 1]
    assert np.all(lo <= hi)
    assert np.all(np.diff(lo, axis=2) >= 0) and np.all(np.diff(hi, axis=2) <= 0)
    assert set(np.unique(sol.branches[1:])) <= {0, 1}
    assert np.all(sol.counts[:, 0] + sol.counts[:, 1] == 40000)


@pytest.mark.parametrize("rule", ["floor", "friction"])
def test_floor_rules_hold_the_support_width_at_the_floor(rule):
    st = make_stepper("dry_friction", 5, rule, 1e-4, floors={"position": 0.05})
    sol = simulate(st, 20.0, [parse("sin")], 100)
    w = sol.width("position")
    reached = np.argmax(w >= 0.05)
    assert reached > 0
    assert w[reached:].min() >= 0.05 - 1e-12


@njit(RHS)
def _explode(t, x, inputs, params, comp, out):
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j, 0] = 1e306 * (1.0 + abs(x[i, j, 0]))
            out[i, j, 1] = 1e306 * (1.0 + abs(x[i, j, 1]))


def test_divergence_stops_with_time_and_state_and_keeps_the_last_finite_state():
    spec = ModelSpec("explode", CONST.states, ("u",), _explode, no_post, _ConstParams, (1, 0))
    st = Stepper(
        spec,
        _ConstParams(np.zeros((3, 2))),
        np.zeros((2, 3, 2)),
        0.5,
        choice.get("hukuhara"),
        choice.pack_params(spec.state_names),
    )
    sol = simulate(st, 10.0, [parse("const:0")], 1)
    assert sol.failure is not None
    assert sol.failure.state == "position" and sol.failure.t == pytest.approx(1.0)
    assert "t = 1 s" in str(sol.failure) and "position" in str(sol.failure)
    assert np.all(np.isfinite(sol.x)) and np.all(np.isfinite(st.x))


def test_user_choice_function_plugs_in():
    from fuzzy_hdc_ros.solver.signatures import CHOOSE

    @njit(CHOOSE)
    def late_certain(i, x, g, ii_exists, t, cparams):
        return 1 if t >= 1.0 else 0

    rule = choice.register(choice.ChoiceRule("test_late_certain", late_certain, "test"))
    st = make_stepper("dry_friction", 3, "test_late_certain", 0.01)
    assert st.rule is rule
    st.advance(200, [parse("sin")])
    assert st.counts[0].tolist() == [100, 100, 0]


def test_ticks_equal_one_long_run_bitwise():
    a = make_stepper("dry_friction", 5, "friction", 1e-4)
    b = make_stepper("dry_friction", 5, "friction", 1e-4)
    for _ in range(100):
        a.advance_held(10, [0.3])
    b.advance(1000, [parse("const:0.3")])
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize(
    ("model", "rule", "u"),
    [("dry_friction", "friction", [0.3]), ("hdc", "floor", [0.4, 50.0])],
)
def test_replaced_state_arrays_are_taken_by_the_next_call(model, rule, u):
    a = make_stepper(model, 5, rule)
    b = make_stepper(model, 5, rule)
    for i in range(20):
        if i % 5 == 0:  # the caller replaces x and counts by copies (as a reset does)
            a.x, a.counts = a.x.copy(), a.counts.copy()
        assert a.advance_held(50, u) is None and b.advance_held(50, u) is None
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.counts, b.counts)
    assert a.step_index == b.step_index == 1000
    # a replaced state array of another layout is refused, not read with the wrong strides
    a.x = np.asfortranarray(a.x)
    with pytest.raises(TypeError):
        a.advance_held(1, u)


def test_bad_solver_input():
    from fuzzy_hdc_ros.errors import InvalidInputError

    for kw in ({"dt": 0.0}, {"dt": float("inf")}, {"k": 1}, {"choice": "nope"}):
        with pytest.raises(InvalidInputError):
            make_stepper("dry_friction", **kw)
    with pytest.raises(InvalidInputError):
        DryFrictionParams(delta=1.5)
    with pytest.raises(InvalidInputError):
        simulate(make_stepper("dry_friction"), -1.0, [parse("sin")])
