"""Fuzzy parameters and the attainable set (extension method) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from linear_models import DECAY, OSCILLATOR, DecayParams, OscillatorParams
from node_helpers import nested

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import alpha_levels
from fuzzy_hdc_ros.fuzzy.number import cuts_at
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams
from fuzzy_hdc_ros.offline.studies.hdc_common import steady_speed
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.extension import ExtensionStepper
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Stepper, initial_state, simulate
from fuzzy_hdc_ros.solver.signals import parse

K = 6


def test_decay_with_a_fuzzy_rate_is_the_analytic_envelope():
    """y' = -k y, k = (0.5, 0.8, 1.0, 1.5), y0 = 1: y = exp(-k t) is monotone in k, so the
    attainable cut at level r is reached at the ends of k's r-cut (box vertices, always
    sampled): the envelope is exp(-k t) at those ends, to the second-order error of the
    samples' step (k^3 t h^2 / 12 < 1e-6 here; a first-order step would miss by 2e-3)."""
    trap, h, n = (0.5, 0.8, 1.0, 1.5), 1e-3, 2000
    ext = ExtensionStepper(DECAY, DecayParams(k=trap), {"position": 1.0}, h, K, samples=16)
    assert ext.advance(n, [parse("const:0")]) is None
    kc = cuts_at(*trap, alpha_levels(K))
    exact = np.stack([np.exp(-kc[:, 1] * n * h), np.exp(-kc[:, 0] * n * h)], axis=1)
    np.testing.assert_allclose(ext.x[0], exact, rtol=2e-6)
    assert nested(ext.x)


def test_decay_of_a_fuzzy_initial_value_branch_ii_equals_the_attainable_set():
    """y' = -y with fuzzy y0: the (ii)-differentiable solution (Bede and Gal) is y0 e^{-t},
    the set of all crisp solutions. The extension envelope is that to the step's second-order
    error, the gH method with branch (ii) at every step (rule certain) to its first-order
    one, and branch (i) (the Hukuhara solution) grows the support instead."""
    y0, h, n = (0.5, 1.0, 1.2, 2.0), 1e-3, 1500
    p = DecayParams(k=1.0)
    ext = ExtensionStepper(DECAY, p, {"position": y0}, h, K, samples=8)
    ext.advance(n, [parse("const:0")])
    exact = cuts_at(*y0, alpha_levels(K)) * math.exp(-n * h)
    np.testing.assert_allclose(ext.x[0], exact, rtol=1e-6)
    x = initial_state(DECAY, K, {"position": y0})
    gh = Stepper(DECAY, p, x, h, choice.get("certain"), choice.pack_params(("position",)))
    gh.advance(n, [parse("const:0")])
    assert gh.counts[0, 1] == n and gh.counts[0, 2] == 0  # (ii) existed at every step
    np.testing.assert_allclose(gh.x[0], exact, rtol=1e-3)
    hk = Stepper(DECAY, p, initial_state(DECAY, K, {"position": y0}), h, choice.get("hukuhara"),
                 choice.pack_params(("position",)))  # fmt: skip
    hk.advance(n, [parse("const:0")])
    assert hk.x[0, 0, 1] - hk.x[0, 0, 0] > 5 * (ext.x[0, 0, 1] - ext.x[0, 0, 0])


def test_oscillator_with_a_fuzzy_initial_position_matches_the_analytic_solution():
    """x'' = -w^2 x, x0 fuzzy, v0 = 0: x = x0 cos(w t) is linear in x0, so the envelope is
    x0's cut times cos(w t), to the step's second-order phase error (w^3 t h^2 / 24)."""
    w2, h, n = 4.0, 1e-3, 1200
    x0 = (0.8, 0.9, 1.0, 1.3)
    ext = ExtensionStepper(OSCILLATOR, OscillatorParams(w2=w2), {"position": x0, "velocity": 0.0},
                           h, K, samples=8)  # fmt: skip
    ext.advance(n, [parse("const:0")])
    cut = cuts_at(*x0, alpha_levels(K))
    exact = np.sort(cut * math.cos(math.sqrt(w2) * n * h), axis=1)
    np.testing.assert_allclose(ext.x[0], exact, atol=2e-6)


def test_oscillator_with_a_fuzzy_stiffness_matches_the_dense_envelope():
    """x'' = -w2 x with fuzzy w2, x0 = 1, v0 = 0: x(t) = cos(sqrt(w2) t) is not monotone in
    w2 at t = 3 s, so the cut's ends are not enough. The reference is the closed form over a
    dense grid of every cut; the envelope lies inside it (an inner approximation, up to the
    step's error) and within 1e-5 of it, while the vertices alone miss by more."""
    trap, h, n = (3.0, 4.0, 4.0, 6.0), 1e-3, 3000
    init = {"position": 1.0, "velocity": 0.0}
    cuts = cuts_at(*trap, alpha_levels(K))
    ref = np.array([[f(np.cos(np.sqrt(np.linspace(lo, hi, 4001)) * n * h)) for f in (min, max)]
                    for lo, hi in cuts])  # fmt: skip
    ext = ExtensionStepper(OSCILLATOR, OscillatorParams(w2=trap), init, h, K, samples=64, seed=3)
    ext.advance(n, [parse("const:0")])
    assert np.all(ext.x[0, :, 0] >= ref[:, 0] - 1e-5) and np.all(ext.x[0, :, 1] <= ref[:, 1] + 1e-5)
    np.testing.assert_allclose(ext.x[0], ref, atol=1e-5)
    assert nested(ext.x)
    corners = ExtensionStepper(OSCILLATOR, OscillatorParams(w2=trap), init, h, K, samples=0,
                               edge_points=0)  # fmt: skip
    corners.advance(n, [parse("const:0")])
    assert np.abs(corners.x[0] - ref).max() > 3e-5


def test_fuzzy_stiffness_envelope_converges_from_inside_as_n_grows():
    """The Sobol points of N samples are the first N of a larger design with the same seed,
    so the envelope can only grow with N: an inner approximation that converges."""
    p = OscillatorParams(w2=(3.0, 4.0, 4.0, 6.0))
    widths = []
    prev = None
    for n in (0, 4, 16, 64):
        ext = ExtensionStepper(OSCILLATOR, p, {"position": 1.0, "velocity": 0.0}, 1e-3, K,
                               samples=n, seed=7, edge_points=0)  # fmt: skip
        ext.advance(3000, [parse("const:0")])
        if prev is not None:
            assert np.all(ext.x[..., 0] <= prev[..., 0] + 1e-15)
            assert np.all(ext.x[..., 1] >= prev[..., 1] - 1e-15)
        prev = ext.x.copy()
        widths.append(float(ext.x[0, 0, 1] - ext.x[0, 0, 0]))
        assert nested(ext.x)
    assert widths[-1] > 0


def test_crisp_values_as_lists_reproduce_the_crisp_parameters_bit_for_bit():
    """[m, m, m] is the number m: the same packed cuts and the same trajectory."""
    a = make_stepper("hdc", 5, params={"mass": 20.0, "viscous_friction": 175.0})
    b = make_stepper("hdc", 5, params={"mass": [20, 20, 20], "viscous_friction": "175,175,175,175"})
    assert b.params.mass == 20.0 and not b.params.is_fuzzy("mass")
    for st in (a, b):
        assert st.advance_held(3000, [0.4, 100.0]) is None
    np.testing.assert_array_equal(a.x, b.x)


def test_fuzzy_friction_widens_the_gh_bands_and_the_attainable_set():
    """Uncertain viscous friction: the velocity's support is wider than with crisp friction,
    for the gH method and for the attainable set, and every result is a nested fuzzy number."""
    fuzzy = {"viscous_friction": (120.0, 175.0, 175.0, 230.0)}
    runs = {}
    for label, params in (("crisp", {}), ("fuzzy", fuzzy)):
        for solution in ("gh", "extension"):
            st = make_stepper("hdc", 5, "certain", params=params, solution=solution, samples=8)
            sol = simulate(st, 0.2, [parse("const:0.5"), parse("const:0")], 1000)
            assert sol.failure is None and nested(sol.x)
            runs[label, solution] = sol.width("velocity")[-1]
    for solution in ("gh", "extension"):
        assert runs["fuzzy", solution] > 10 * runs["crisp", solution] + 1e-9
    # the attainable speeds at 0.2 s are the steady speeds of the friction's support ends
    # (the analytic orifice and force balance, written independently of the model)
    ends = [steady_speed(HdcParams(viscous_friction=mu, eps=0.0, valve_eps=0.0), 0.5)
            for mu in (120.0, 230.0)]  # fmt: skip
    assert runs["fuzzy", "extension"] == pytest.approx(ends[0] - ends[1], rel=1e-6)


def test_disturbance_spread_is_an_unknown_load():
    """A fuzzy spread of the load shifts the attainable steady speed both ways around the
    crisp one, and the crisp run with the load at an end lies at the envelope's edge."""
    spread = (-300.0, 0.0, 0.0, 300.0)
    ext = make_stepper("hdc", 3, params={"disturbance_spread": spread}, solution="extension",
                       samples=0)  # fmt: skip
    ext.advance_held(round(0.2 / ext.dt), [0.5, 0.0])  # 0.2 s, as the gH runs below
    v = ext.x[1]
    ends = []
    for load in (-300.0, 300.0):
        st = make_stepper("hdc", 3, "certain")
        st.advance_held(20000, [0.5, load])
        ends.append(0.5 * (st.x[1, -1, 0] + st.x[1, -1, 1]))
    crisp = make_stepper("hdc", 3, "certain")
    crisp.advance_held(20000, [0.5, 0.0])
    vc = 0.5 * (crisp.x[1, -1, 0] + crisp.x[1, -1, 1])
    assert v[0, 0] < vc < v[0, 1]
    assert min(ends) == pytest.approx(v[0, 0], rel=1e-3)
    assert max(ends) == pytest.approx(v[0, 1], rel=1e-3)


@pytest.mark.parametrize(
    ("values", "words"),
    [
        ({"mass": [-1.0, 20.0, 25.0]}, ["mass", "alpha = 0", "0.0477"]),
        ({"viscous_friction": [200.0, 100.0, 300.0]}, ["viscous_friction", "ordered"]),
        ({"stroke": [0.1, 0.2, 0.3]}, ["stroke", "cannot be fuzzy"]),
        ({"supply_pressure": [1e5, 1e7, 2e7]}, ["supply_pressure", "tank_pressure"]),
        ({"area_ratio": [0.5, 0.8, 1.0, 2.0]}, ["area_ratio", "alpha = 1"]),
    ],
)
def test_bad_fuzzy_parameters_name_the_parameter_and_the_levels(values, words):
    with pytest.raises(InvalidInputError) as info:
        registry.get("hdc").make_params(values)
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_the_device_runs_the_attainable_set_and_describes_its_fuzzy_parameters():
    """solution: extension with a fuzzy friction in the ROS-free device: nested bounds are
    emitted every tick, the model_config names the fuzzy parameters, and the bounds equal an
    offline extension run of the same configuration (the same samples and steps)."""
    import json

    from fuzzy_hdc_ros.device.device import Device

    over = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-3, "alpha_levels": 4,
            "solution": "extension", "extension_samples": 4, "mu": [0.3, 0.4, 0.5],
            "initial_position": [-0.05, 0.0, 0.05]}  # fmt: skip
    clock = [10**12]
    dev = Device(registry.get("dry_friction"), over, clock=lambda: clock[0], steady=lambda: 0)
    got = []
    dev.start(lambda t, names, msgs: got.append(dict(zip(names, msgs, strict=True))))
    for _ in range(20):
        clock[0] += 10_000_000
        dev.tick(clock[0])
    desc = json.loads(json.dumps(dev.describe("test")))  # as the model_config topic has it
    assert desc["solution"] == "extension"
    assert desc["fuzzy_parameters"] == {"mu": [0.3, 0.4, 0.4, 0.5]}
    x = dev.stepper.x
    assert nested(x) and x[1, 0, 1] - x[1, 0, 0] > 0
    ref = make_stepper("dry_friction", 4, dt=1e-3, params={"mu": (0.3, 0.4, 0.4, 0.5)},
                       initial={"position": (-0.05, 0, 0, 0.05)}, solution="extension",
                       samples=4)  # fmt: skip
    ref.advance_held(dev.stepper.step_index, [0.0])
    np.testing.assert_array_equal(ref.x, x)
    ticks = [g for g in got if "position" in g]
    assert len(ticks) == dev.stepper.step_index // 10 >= 19  # 10 steps per 10 ms tick


def test_the_study_ranks_containment_first_then_the_width_gap():
    """A rule that contains the attainable set ranks above a tighter one that does not; a
    diverged rule ranks last; log_gap is the median |log10 ratio| (0.5 for 10^0.5 wide)."""
    from fuzzy_hdc_ros.offline.studies.uncertainty import LEVELS, ranking

    def row(rule, contain, ratio, status="ok"):
        vals = {f"contain@{lv:g}": contain for lv in LEVELS}
        vals |= {f"ratio@{lv:g}": ratio for lv in LEVELS}
        return {"scenario": "s", "rule": rule, "state": "position", **vals, "status": status}

    rows = [row("tight", 0.5, 1.2), row("wide", 1.0, 10**0.5), row("bad", 1.0, 1.0, "diverged")]
    ranked = ranking(rows)
    assert [r["rule"] for r in ranked] == ["wide", "tight", "bad"]
    assert math.isclose(ranked[0]["log_gap"], 0.5)
    assert ranked[2]["contain_worst"] == 0.0 and ranked[2]["log_gap"] == math.inf
