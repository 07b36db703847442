"""The cylinder model against independent expectations (crisp model, analytic steady state,
oil mass balance, fuzzy-number validity, end stops, bad input)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fuzzy_hdc_ros.errors import DivergenceError, InvalidInputError
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams, balance_pressures, check_initial, default_initial
from fuzzy_hdc_ros.offline.studies.hdc_common import run_hdc as run
from fuzzy_hdc_ros.offline.studies.hdc_common import stall_load, steady_pressures, steady_speed
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.integrate import Stepper, initial_state
from fuzzy_hdc_ros.solver.signals import constant, parse

MODEL = registry.get("hdc")
CRISP = {"eps": 0.0, "valve_eps": 0.0}


# ---- an independent crisp model: plain Python floats, the same equations -------------------


def crisp_sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0  # eps = 0: equation (1) gives -1 at 0


def reg_sqrt(x: float, dp: float) -> float:
    if abs(x) < dp:
        return x / math.sqrt(dp)
    return math.copysign(math.sqrt(abs(x)), x)


def valve_flows(p: HdcParams, y, pa, pb, u):
    """Net inflow of the valve into A and into B, m^3/s."""
    u = min(max(u, -1.0), 1.0)
    p0, pt, g = p.supply_pressure, p.tank_pressure, p.valve_flow_gain
    s = crisp_sign(u)
    sb = crisp_sign(-u)
    a_a = reg_sqrt((p0 + pt - 2 * pa) / 2 * s + (p0 - pt) / 2, p.sqrt_regularization)
    a_b = reg_sqrt((p0 + pt - 2 * pb) / 2 * sb + (p0 - pt) / 2, p.sqrt_regularization)
    return g * a_a * u, -g * a_b * u


def volumes(p: HdcParams, y):
    yc = min(max(y, 0.0), p.stroke)
    return (
        p.pipe_volume + p.piston_area_a * yc,
        p.pipe_volume + p.piston_area_a / p.area_ratio * (p.stroke - yc),
    )


def crisp_f(p: HdcParams, s, u, fd):
    y, v, pa, pb = s
    aa, ab = p.piston_area_a, p.piston_area_a / p.area_ratio
    ff = p.viscous_friction * v + crisp_sign(v) * (
        p.coulomb_friction + p.stiction_friction * math.exp(-abs(v) / p.stribeck_velocity)
    )
    dv = (aa * pa - ab * pb - ff - fd) / p.mass
    qa, qb = valve_flows(p, y, pa, pb, u)
    va, vb = volumes(p, y)
    dpa = p.bulk_modulus / va * (-aa * v + qa)
    dpb = p.bulk_modulus / vb * (ab * v + qb)
    return [v, dv, dpa, dpb]


def crisp_post(p: HdcParams, s, comp, dt):
    """The stop and floor constraints of docs/HDC.md for component comp (-1: all)."""
    y, v, pa, pb = s
    h = p.stroke
    if comp in (-1, 0):
        y = min(max(y, 0.0), h)
    if comp in (-1, 0, 1):  # the next step's displacement dt v keeps y in [0, H]
        v = min(max(v, -y / dt), (h - y) / dt)
    floor = p.cavitation_pressure
    if comp in (-1, 2):
        pa = max(pa, floor)
    if comp in (-1, 3):
        pb = max(pb, floor)
    return [y, v, pa, pb]


def crisp_run(p: HdcParams, s0, u_of_t, fd, dt, n, method):
    """Plain-float Euler in the kernel's step order (v, pA, pB, y; the velocity bound after
    v, all constraints after y): a unit check of that order, not an independent reference
    (see test_hdc_physics.py for the stiff-solver reference)."""
    s = crisp_post(p, list(s0), -1, dt)
    out = [list(s)]
    for k in range(n):
        t = k * dt
        u = u_of_t(t)
        if method == "explicit":
            f = crisp_f(p, s, u, fd)
            s = crisp_post(p, [s[i] + dt * f[i] for i in range(4)], -1, dt)
        else:
            for i in (1, 2, 3, 0):
                s[i] = s[i] + dt * crisp_f(p, s, u, fd)[i]
                if i in (0, 1):
                    s = crisp_post(p, s, -1 if i == 0 else 1, dt)
        out.append(list(s))
    return np.array(out)


@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
@pytest.mark.parametrize("start", [0.1, 0.19])
def test_crisp_limit_matches_plain_model(method, start):
    """eps = valve_eps = 0, crisp x0: the fuzzy model is the crisp one, any delta, to round-off
    (the run extends, reverses the valve, and from 0.19 m hits the end stop at H)."""
    dt, n = 1e-5, 6000
    u = parse("step:0.03,-0.6,0.8")
    x0 = default_initial(HdcParams()) | {"position": start}
    s0 = [x0[name] for name in MODEL.state_names]
    results = []
    for delta in (0.0, 0.6, 1.0):
        p = HdcParams(delta=delta, **CRISP)
        sol = run(p, x0, u, "const:150", t_end=n * dt, dt=dt, method=method, k=4)
        assert sol.failure is None
        assert np.array_equal(sol.x[..., 0], sol.x[..., 1])  # exactly crisp, every level
        results.append(sol.x[:, :, 0, 0])
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])
    ref = crisp_run(HdcParams(**CRISP), s0, u, 150.0, dt, n, method)
    if start > 0.15:
        assert ref[:, 0].max() == HdcParams().stroke  # the case does hit the stop
    scale = np.array([0.2, 0.5, 1e7, 1e7])
    np.testing.assert_allclose(results[0] / scale, ref / scale, rtol=0, atol=1e-10)


@pytest.mark.parametrize("u", [0.5, 1.0, 1.7, -0.4])
def test_steady_speed_matches_orifice_and_force_balance(u):
    p = HdcParams(**CRISP)
    v_ref = steady_speed(p, u)
    x0 = default_initial(p) | {"position": 0.03 if u > 0 else 0.17}
    # 0.2 s: with E = 1e9 Pa the start transient decays more slowly than with 1.4e9 Pa
    sol = run(p, x0, constant(u), t_end=0.2, k=2, every=100)
    assert sol.failure is None
    v = sol.core_mid("velocity")
    assert np.sign(v[-1]) == np.sign(u)  # extends for U > 0, retracts for U < 0
    assert abs(v[-1] - v_ref) < 1e-7 * abs(v_ref)
    assert 0.0 < sol.core_mid("position")[-1] < p.stroke  # still moving freely
    if u > 1:
        assert abs(v_ref - steady_speed(p, 1.0)) < 1e-12  # saturation |U| <= 1


@pytest.mark.parametrize("drop", [1e5, 3e4])
def test_near_stall_steady_state_is_kept(drop):
    """Near stall (load with the exact-sqrt drop p0 - pA = drop): the analytic speed solves
    the orifice/force balance, and the crisp exact-sqrt model started there stays there."""
    p = HdcParams(sqrt_regularization=0.0, **CRISP)
    load = stall_load(p, 1.0, drop)
    v = steady_speed(p, 1.0, load)
    assert v == pytest.approx(p.valve_flow_gain * math.sqrt(drop) / p.piston_area_a, rel=1e-9)
    pa, pb = steady_pressures(p, 1.0, v)
    x0 = {"position": 0.03, "velocity": v, "pressure_a": pa, "pressure_b": pb}
    sol = run(p, x0, constant(1.0), f"const:{load!r}", t_end=0.1, k=2, every=100)
    assert sol.failure is None
    assert np.abs(sol.core_mid("velocity") - v).max() < 1e-6 * v


def test_steady_speed_fuzzy_default_core():
    """Default fuzzy parameters: the core converges to the crisp steady speed."""
    p = HdcParams()
    v_ref = steady_speed(p, 0.5)
    sol = run(p, default_initial(p) | {"position": 0.03}, constant(0.5), t_end=0.15, k=11)
    assert sol.failure is None
    assert abs(sol.core_mid("velocity")[-1] - v_ref) < 1e-4 * v_ref


@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
def test_oil_mass_balance(method):
    """Per chamber: sum of valve inflow * h = change of chamber volume + sum V/E dp (discrete
    Euler balance; regularized R active: sqrt_regularization = 3 MPa)."""
    p = HdcParams(sqrt_regularization=3e6, **CRISP)
    dt = 1e-5
    sol = run(p, default_initial(p), parse("sine:0.7,8"), "const:-300", 0.25, dt, method, k=2)
    assert sol.failure is None
    s = sol.x[:, :, 0, 0]
    y, pa, pb = s[:, 0], s[:, 2], s[:, 3]
    assert y.min() > 0.0 and y.max() < p.stroke and min(pa.min(), pb.min()) > 1e5
    # flows and volumes at the state the pressure update used: the start of the step for
    # both methods (semi-implicit order v, pA, pB, y)
    at = s[:-1]
    q_in = np.array([valve_flows(p, r[0], r[2], r[3], sol_u) for r, sol_u in zip(
        at, [0.7 * math.sin(2 * math.pi * 8 * t) for t in sol.t[:-1]], strict=True)])  # fmt: skip
    vols = np.array([volumes(p, yy) for yy in at[:, 0]])
    for c, (q, vol, pr) in enumerate(((q_in[:, 0], vols[:, 0], pa), (q_in[:, 1], vols[:, 1], pb))):
        inflow = dt * q.sum()
        dvol = (1 if c == 0 else -1) * p.piston_area_a / (p.area_ratio if c else 1) * (y[-1] - y[0])
        compression = (vol / p.bulk_modulus * np.diff(pr)).sum()
        assert abs(inflow - (dvol + compression)) < 1e-9 * dt * np.abs(q).sum()
        assert abs(compression) > 1e-4 * abs(dvol)  # the compression term is not negligible


def is_fuzzy_valid(x):
    """x (S, n, K, 2): ordered and nested at every sample, state and level."""
    lo, hi = x[..., 0], x[..., 1]
    return bool(
        np.all(lo <= hi) and np.all(np.diff(lo, axis=2) >= 0) and np.all(np.diff(hi, axis=2) <= 0)
    )


@pytest.mark.parametrize("rule", ["hukuhara", "core_growth", "certain", "floor", "friction"])
@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
def test_cuts_stay_nested(rule, method):
    p = HdcParams()
    pa, pb = balance_pressures(p)
    x0 = {
        "position": (0.17, 0.175, 0.18, 0.182),
        "velocity": (-0.01, 0.0, 0.0, 0.02),
        "pressure_a": (pa - 2e4, pa, pa, pa + 1e4),
        "pressure_b": pb,
    }
    t_end = 0.05 if rule == "hukuhara" else 0.3
    sol = run(p, x0, parse("square:0.8,5"), "sine:500,3", t_end, 1e-5, method, k=6, every=10)
    assert sol.failure is None
    assert is_fuzzy_valid(sol.x)
    assert sol.state("position").min() >= 0.0 and sol.state("position").max() <= p.stroke


@pytest.mark.parametrize("rule", ["floor", "friction", "certain"])
@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
@pytest.mark.parametrize("u", [1.0, -1.0])
def test_end_stops_hold_hard_command(method, u, rule):
    """Fuzzy state, full command and a load pushing into the stop: no cut ever penetrates."""
    p = HdcParams()
    x0 = default_initial(p) | {"position": (0.15, 0.16, 0.16, 0.17) if u > 0 else 0.03}
    fd = "const:-2000" if u > 0 else "const:2000"
    sol = run(p, x0, constant(u), fd, 0.3, 1e-5, method, k=5, every=10, rule=rule)
    assert np.all(np.isfinite(sol.x)) and is_fuzzy_valid(sol.x)
    y = sol.state("position")
    assert y.min() >= 0.0 and y.max() <= p.stroke  # no penetration, any cut
    wall = p.stroke if u > 0 else 0.0
    assert np.any(y[:, -1, :] == wall)  # the core reached the stop


@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
@pytest.mark.parametrize("u", [1.0, -1.0])
def test_end_stop_crisp_rest(method, u):
    """Crisp model at the stop: at rest, pushing chamber at supply, the other at tank."""
    p = HdcParams(**CRISP)
    x0 = default_initial(p) | {"position": 0.17 if u > 0 else 0.03}
    sol = run(p, x0, constant(u), "const:0", 0.3, 1e-5, method, k=2, every=10)
    assert sol.failure is None
    wall = p.stroke if u > 0 else 0.0
    assert sol.core_mid("position")[-1] == wall and sol.core_mid("velocity")[-1] == 0.0
    p_push, p_vent = ("pressure_a", "pressure_b") if u > 0 else ("pressure_b", "pressure_a")
    assert abs(sol.core_mid(p_push)[-1] - p.supply_pressure) < 1e-3 * p.supply_pressure
    assert abs(sol.core_mid(p_vent)[-1] - p.tank_pressure) < 1e-2 * p.tank_pressure


@pytest.mark.parametrize("rule", ["floor", "friction", "certain"])
def test_fuzzy_widths_bounded_after_stop_impact_with_the_g_difference(rule):
    """The clamps at the stop make cuts degenerate, so branch (ii) fails the nesting test.
    With the paper's fallback (branch (i)) the pressure widths grow to more than 10 times the
    floor (about 8e5 Pa; before the stops conserved oil they exploded past 1e8 Pa); with the
    model's default fallback, the g-difference, they stay near the floors (docs/HDC.md)."""
    p = HdcParams()
    x0 = default_initial(p) | {"position": 0.195}
    paper = run(p, x0, constant(1.0), "const:0", 0.1, 1e-5, k=3, rule=rule, every=100,
                fallback="hukuhara")  # fmt: skip
    ours = run(p, x0, constant(1.0), "const:0", 0.1, 1e-5, k=3, rule=rule, every=100)
    floor = MODEL.default_floors["pressure_b"]
    # the failure mode the fallback exists for
    assert paper.width("pressure_b").max() > 10 * max(ours.width("pressure_b").max(), floor)
    assert ours.failure is None and is_fuzzy_valid(ours.x)
    assert ours.width("pressure_a").max() < 1e5 and ours.width("pressure_b").max() < 1e5
    assert ours.width("velocity").max() < 0.01


def test_cavitation_floor_and_no_nan():
    """Valve closed, a large force pulls the piston out: chamber A would go to negative
    absolute pressure; it is held at the floor and nothing becomes NaN."""
    p = HdcParams()
    sol = run(p, default_initial(p), constant(0.0), "const:-6000", 0.2, 1e-5, k=4, every=10)
    assert sol.failure is None and np.all(np.isfinite(sol.x)) and is_fuzzy_valid(sol.x)
    pa = sol.state("pressure_a")
    assert pa.min() >= p.cavitation_pressure
    assert pa.min() == p.cavitation_pressure  # the floor was active


def test_divergence_reported_not_nan():
    """A far too large step stays finite (clamps bound y and p from below) or stops with a
    DivergenceError; a non-finite input stops at once, naming the time and the state."""
    p = HdcParams()
    sol = run(p, default_initial(p), parse("square:1,20"), "const:0", 0.2, 1e-3, "explicit", 3)
    assert np.all(np.isfinite(sol.x))
    assert sol.failure is None or sol.failure.state in MODEL.state_names
    x = initial_state(MODEL, 3, default_initial(p))
    cp = choice.pack_params(MODEL.state_names)
    st = Stepper(MODEL, p, x, 1e-5, choice.get("floor"), cp, "semi-implicit")
    assert st.advance_held(100, [0.5, 0.0]) is None
    err = st.advance_held(10, [0.5, float("inf")])
    assert isinstance(err, DivergenceError) and err.state == "velocity"
    assert err.t == pytest.approx(101 * 1e-5) and np.all(np.isfinite(st.x))  # end of the bad step


@pytest.mark.parametrize(
    "values",
    [
        {"mass": 0.0},
        {"mass": -1.0},
        {"piston_area_a": 0.0},
        {"area_ratio": 0.0},
        {"area_ratio": -2.0},
        {"stroke": 0.0},
        {"bulk_modulus": 0.0},
        {"pipe_volume": 0.0},
        {"supply_pressure": 1e5},
        {"supply_pressure": 5e4},
        {"stribeck_velocity": 0.0},
        {"viscous_friction": -1.0},
        {"sqrt_regularization": -1.0},
        {"cavitation_pressure": 2e5},
        {"delta": 1.5},
        {"eps": -1e-3},
        {"mass": float("nan")},
        {"bulk_modulus": float("inf")},
    ],
)
def test_bad_parameters_rejected(values):
    with pytest.raises(InvalidInputError) as info:
        MODEL.make_params(values)
    assert any(name in str(info.value) for name in values)


def test_unknown_parameter_and_bad_initial_state():
    with pytest.raises(InvalidInputError, match="unknown hdc parameter"):
        MODEL.make_params({"stroke_length": 0.3})
    with pytest.raises(InvalidInputError) as info:  # a misspelling names the field meant
        MODEL.make_params({"viscos_friction": 175.0, "zzz": 1.0})
    assert "'viscos_friction' (did you mean 'viscous_friction'?), 'zzz';" in str(info.value)
    p = HdcParams()
    check_initial(p, default_initial(p))
    for bad in ({"position": -0.001}, {"position": (0.1, 0.15, 0.2, 0.21)},
                {"pressure_a": -1.0}, {"velocity": float("nan")}):  # fmt: skip
        with pytest.raises(InvalidInputError):
            check_initial(p, bad)


def test_make_stepper_checks_the_initial_state_through_the_model_spec():
    from fuzzy_hdc_ros.solver import factory

    assert MODEL.check_initial is check_initial
    assert registry.get("dry_friction").check_initial is None
    factory.make_stepper("hdc", k=3, initial={"position": 0.2})  # the end stop is fine
    with pytest.raises(InvalidInputError, match="stroke"):
        factory.make_stepper("hdc", k=3, initial={"position": 0.25})
    with pytest.raises(InvalidInputError, match="cavitation"):
        factory.make_stepper("hdc", k=3, initial={"pressure_b": 0.0})
    with pytest.raises(InvalidInputError, match="stroke"):  # a bigger stroke moves the limit
        factory.make_stepper("hdc", k=3, params={"stroke": 0.3}, initial={"position": 0.35})
    factory.make_stepper("hdc", k=3, params={"stroke": 0.3}, initial={"position": 0.25})


def test_default_initial_is_static_balance():
    p = HdcParams()
    x0 = default_initial(p)
    assert x0["position"] == p.stroke / 2 and x0["velocity"] == 0.0
    aa, ab = p.piston_area_a, p.piston_area_b
    assert abs(aa * x0["pressure_a"] - ab * x0["pressure_b"]) < 1e-9
    lhs = x0["pressure_b"] - p.tank_pressure
    assert abs(lhs - (p.supply_pressure - x0["pressure_a"]) / p.area_ratio**2) < 1e-6
    # at rest with the valve closed the core does not move
    sol = run(p, x0, constant(0.0), t_end=0.1, k=5, every=100)
    assert np.abs(sol.core_mid("position") - x0["position"]).max() < 1e-9


def test_registry_and_spec():
    assert "hdc" in registry.names() and registry.get("hdc") is MODEL
    assert MODEL.state_names == ("position", "velocity", "pressure_a", "pressure_b")
    assert MODEL.inputs == ("U", "F_d")
    assert sorted(MODEL.update_order) == [0, 1, 2, 3]
    names = {f.name for f in dataclasses.fields(HdcParams)}
    assert {"piston_area_a", "area_ratio", "stroke", "mass", "eps", "delta"} <= names
    for f in dataclasses.fields(HdcParams):
        assert f.metadata["unit"] and f.metadata["description"]
