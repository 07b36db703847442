"""The cylinder's physics against independent expectations: rest on a stop (exactly held
without leakage, the analytic decay with it), creep under a load against its closed form,
valve step responses against the analytic ones, the exact oil balance over a run with
impacts, and a stiff-solver reference of the same equations (``hdc_reference.py``) with
impacts, rests and releases at both stops."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hdc_reference import Reference
from scipy.linalg import expm

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams, default_initial
from fuzzy_hdc_ros.offline.studies.hdc_common import stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import constant

MODEL = registry.get("hdc")
METHODS = ("explicit", "semi-implicit")
CRISP = {"eps": 0.0, "valve_eps": 0.0}
#: (time, U): impact on the top stop, rest at U = 0 and 0.05, release, impact on the bottom
#: stop, rest at U = -0.05 and 0, release (no cavitation, no mid-stroke reversal)
SCENARIO = [(0.0, 0.3), (0.05, 1.0), (0.35, 0.0), (0.5, 0.05), (0.65, -0.3), (0.7, -1.0),
            (1.2, -0.05), (1.35, 0.0), (1.5, 0.3), (1.55, 1.0)]  # fmt: skip
T_SCENARIO, SAMPLE = 1.7, 1e-4


def segments(p, x0, switches, t_end, dt, method, k=2, fd=0.0, sample=SAMPLE, rule="floor"):
    """Run the model with U piecewise constant (switch times on the sample grid); returns
    (t, x) with x of shape (S, 4, K, 2) from t = 0, and the final stepper."""
    st = stepper(p, x0, dt, method, k, rule)
    every = max(1, round(sample / dt))
    xs, ts = [st.x[None].copy()], [np.zeros(1)]
    ends = [t for t, _ in switches[1:]] + [t_end]
    for (_, u), end in zip(switches, ends, strict=True):
        sol = simulate(st, end, [constant(u), constant(fd)], every)
        assert sol.failure is None
        xs.append(sol.x[1:])
        ts.append(sol.t[1:])
    return np.concatenate(ts), np.concatenate(xs), st


def core(x):
    """Core midpoints (S, 4)."""
    return x[:, :, -1, :].mean(axis=2)


def load_balance(p: HdcParams, fd: float) -> tuple[float, float]:
    """Pressures at rest holding the load fd on the extension orifice line."""
    aa, ab, phi = p.piston_area_a, p.piston_area_b, p.area_ratio
    p0, pt = p.supply_pressure, p.tank_pressure
    pa = (fd + ab * (pt + p0 / phi**2)) / (aa + ab / phi**2)
    return pa, pt + (p0 - pa) / phi**2


# ---- rest on a stop ----------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("wall", ["top", "bottom"])
@pytest.mark.parametrize("fuzzy", [False, True])
def test_rest_on_a_stop_at_u_0_holds_the_pressures_exactly(method, wall, fuzzy):
    """Valve closed, no leakage, the pressures push the piston into the stop: nothing may
    change, bit for bit (the old step order leaked dt*a of velocity into the wall)."""
    p = HdcParams() if fuzzy else HdcParams(**CRISP)
    y, pa, pb = (p.stroke, 8e6, 1e6) if wall == "top" else (0.0, 1e6, 8e6)
    x0 = {"position": y, "velocity": 0.0, "pressure_a": pa, "pressure_b": pb}
    _, x, _ = segments(p, x0, [(0.0, 0.0)], 1.0, 1e-5, method, k=11 if fuzzy else 2)
    start = np.broadcast_to(x[0], x.shape)
    assert np.array_equal(x, start)
    assert x[0, 0, 0, 0] == y and x[0, 1, 0, 0] == 0.0 and x[0, 2, 0, 0] == pa


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("wall", "u_drive"), [("top", 1.0), ("bottom", -1.0)])
@pytest.mark.parametrize("u_rest", [0.0, 0.05, 1.0])
def test_issue_9_rest_on_a_stop_keeps_the_physical_pressures(method, wall, u_drive, u_rest):
    """Default (fuzzy) model, drive to a stop, then U = 0, 0.05 or 1 towards the stop from
    0.3 s: for 2 s the pushing chamber stays at the supply and the other at the tank
    pressure within 0.1 % (before the fix semi-implicit Euler drifted to pA 5.3 MPa and
    pB 10.5 MPa at the top stop with U = 0)."""
    p = HdcParams()
    sign = 1.0 if wall == "top" else -1.0
    t, x, _ = segments(p, default_initial(p), [(0.0, u_drive), (0.3, sign * u_rest)], 2.3,
                       1e-5, method, k=11, sample=1e-3)  # fmt: skip
    rest = t >= 0.3
    c = core(x)[rest]
    touch = x[rest, 0, -1, 1] == p.stroke if wall == "top" else x[rest, 0, -1, 0] == 0.0
    assert np.all(touch) and np.all(c[:, 1] == 0.0)  # the core rests on the stop
    push, vent = (c[:, 2], c[:, 3]) if wall == "top" else (c[:, 3], c[:, 2])
    assert np.abs(push - p.supply_pressure).max() < 1e-3 * p.supply_pressure
    assert np.abs(vent - p.tank_pressure).max() < 1e-3 * p.tank_pressure


@pytest.mark.parametrize("method", METHODS)
def test_rest_on_a_stop_with_leakage_follows_the_analytic_decay(method):
    """At the top stop with the valve closed, land leakage C_v and piston leakage C_i relax
    both pressures to (p0 + pt)/2: the linear system p' = M p + c, solved with expm."""
    p = HdcParams(valve_leakage=1e-12, piston_leakage=4e-13, **CRISP)
    e, cv, ci, ps = (
        p.bulk_modulus,
        p.valve_leakage,
        p.piston_leakage,
        p.supply_pressure + p.tank_pressure,
    )
    va = p.pipe_volume + p.piston_area_a * p.stroke
    vb = p.pipe_volume
    m = np.array([[-(2 * cv + ci) / va, ci / va], [ci / vb, -(2 * cv + ci) / vb]]) * e
    p_eq = np.full(2, ps / 2)
    x0 = {"position": p.stroke, "velocity": 0.0, "pressure_a": 9e6, "pressure_b": 2e6}
    dev0 = np.array([9e6, 2e6]) - p_eq
    errs = {}
    for dt in (1e-5, 1e-6):
        t, x, _ = segments(p, x0, [(0.0, 0.0)], 0.3, dt, method, sample=1e-3)
        c = core(x)
        assert np.all(c[:, 0] == p.stroke) and np.all(c[:, 1] == 0.0)  # pushed into the stop
        exact = np.array([p_eq + expm(m * ti) @ dev0 for ti in t])
        errs[dt] = np.abs(c[:, 2:] - exact).max() / np.abs(dev0).max()
    assert abs(c[-1, 2] - c[0, 2]) > 0.5 * abs(dev0[0])  # it did decay
    assert errs[1e-5] < 5e-4 and errs[1e-6] < errs[1e-5] / 5  # first order in dt


# ---- creep under load ----------------------------------------------------------------------


def creep_closed_form(p: HdcParams, fd: float) -> np.ndarray:
    """(pA, pB, v) of steady creep with the valve closed: both chambers' flow balances
    (land and piston leakage against the swept volume) and the force balance with viscous
    and Coulomb friction (F_s = 0): a 3x3 linear system for each sign of v, the one whose
    solution has that sign. With equal chamber pressures the annulus side loses
    (A_A > A_B), so a small load creeps out and a large one in."""
    aa, ab = p.piston_area_a, p.piston_area_b
    cv, ci, ps = p.valve_leakage, p.piston_leakage, p.supply_pressure + p.tank_pressure
    a = np.array([
        [-2 * cv - ci, ci, -aa],
        [ci, -2 * cv - ci, ab],
        [aa, -ab, -p.viscous_friction],
    ])  # fmt: skip
    for sign in (1.0, -1.0):
        sol = np.linalg.solve(a, [-cv * ps, -cv * ps, fd + sign * p.coulomb_friction])
        if np.sign(sol[2]) == sign:
            return sol
    raise ValueError("no creep: the load is within the Coulomb friction")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("fd", "direction"), [(500.0, 1.0), (3000.0, -1.0)])
def test_creep_speed_under_load_matches_the_closed_form(method, fd, direction):
    p = HdcParams(valve_leakage=1e-12, piston_leakage=5e-13, stiction_friction=0.0, **CRISP)
    pa0, pb0, v = creep_closed_form(p, fd)
    assert np.sign(v) == direction
    pa, pb = load_balance(p, fd)
    x0 = {"position": 0.1, "velocity": 0.0, "pressure_a": pa, "pressure_b": pb}
    _, x, _ = segments(p, x0, [(0.0, 0.0)], 1.5, 1e-5, method, fd=fd, sample=1e-3)
    c = core(x)
    assert 0.0 < c[-1, 0] < p.stroke  # still creeping, not at a stop
    assert abs(c[-1, 1] - v) < 1e-6 * abs(v)
    assert abs(c[-1, 2] - pa0) < 1e-6 * pa0 and abs(c[-1, 3] - pb0) < 1e-6 * pb0
    # the piston leakage matters: without it the creep is a different speed
    v_no_ci = creep_closed_form(dataclasses.replace(p, piston_leakage=0.0), fd)[2]
    assert abs(v_no_ci - v) > 0.1 * abs(v)


# ---- valve dynamics ------------------------------------------------------------------------


def step_response(order: int, w: float, zeta: float, t: np.ndarray) -> np.ndarray:
    """Unit step response of 1/(1 + s/w) or w^2/(s^2 + 2 zeta w s + w^2) from rest."""
    if order == 1:
        return 1.0 - np.exp(-w * t)
    if zeta < 1.0:
        wd = w * math.sqrt(1.0 - zeta * zeta)
        return 1.0 - np.exp(-zeta * w * t) * (
            np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * t)
        )
    if zeta == 1.0:
        return 1.0 - np.exp(-w * t) * (1.0 + w * t)
    r = math.sqrt(zeta * zeta - 1.0)
    s1, s2 = -w * (zeta - r), -w * (zeta + r)
    return 1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)


@pytest.mark.parametrize(
    ("order", "zeta"),
    [(1, 0.7), (2, 0.0), (2, 0.3), (2, 0.7), (2, 1.0), (2, 0.9999), (2, 1.001), (2, 2.5)],
)
@pytest.mark.parametrize("u", [1.0, -0.6, 1.7])
def test_valve_step_response_is_the_analytic_one(order, zeta, u):
    """Spool position after n steps of a held command (saturated to [-1, 1]) against the
    closed-form step response, in ticks of varying length (exact zero-order hold)."""
    f = 60.0
    p = HdcParams(valve_order=order, valve_bandwidth=f, valve_damping=zeta)
    st = stepper(p, default_initial(p), 1e-5, "semi-implicit", 3)
    target = min(max(u, -1.0), 1.0)
    got, times = [], []
    for n in (1, 2, 7, 100, 333, 1000, 2500, 3000):
        st.advance_held(n, [u, 0.0])
        got.append(st.aux[0])
        times.append(st.t)
    want = target * step_response(order, 2 * math.pi * f, zeta, np.array(times))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_valve_dynamics_delay_the_flow_and_order_0_is_the_ideal_valve():
    """With the valve closed at t = 0 and U = 1 from then, the spool (not U) sets the flow:
    after one step the first-order valve has moved the pressures less than the ideal one;
    order 0 leaves the auxiliary state at 0 and is the model without valve dynamics."""
    base = HdcParams(**CRISP)
    runs = {}
    for order in (0, 1, 2):
        p = dataclasses.replace(base, valve_order=order, valve_bandwidth=50.0)
        st = stepper(p, default_initial(p), 1e-5, "semi-implicit", 2)
        st.advance_held(200, [1.0, 0.0])
        runs[order] = (st.x[2, 0, 0] - default_initial(p)["pressure_a"], st.aux.copy())
    assert runs[0][1].tolist() == [0.0, 0.0]
    assert runs[0][0] > runs[1][0] > runs[2][0] > 0.0


# ---- oil mass balance ----------------------------------------------------------------------


def _reg_sqrt(x: np.ndarray, dp: float) -> np.ndarray:
    return np.where(np.abs(x) < dp, x / math.sqrt(dp), np.sign(x) * np.sqrt(np.abs(x)))


@pytest.mark.parametrize("method", METHODS)
def test_oil_balance_is_exact_over_impacts_and_rests(method):
    """Per chamber and step: valve and land-leakage inflow dt Q(p, U) equals the swept
    volume A dy plus the compression V(y)/E dp, with Q and V at the start of the step
    (where both methods evaluate the pressure rhs): summed over a run with two impacts,
    rests and releases, to round-off. Only the state's samples and the orifice equation
    are used, not the model's velocity."""
    p = HdcParams(valve_leakage=2e-13, **CRISP)
    dt = 1e-5
    t, x, _ = segments(p, default_initial(p), SCENARIO, T_SCENARIO, dt, method, sample=dt)
    s = x[:, :, 0, 0]
    y, _, pa, pb = s.T
    assert np.count_nonzero(y == p.stroke) > 1000 and np.count_nonzero(y == 0.0) > 1000
    assert min(pa.min(), pb.min()) > p.cavitation_pressure  # the floor never acted
    u = np.zeros(len(t) - 1)
    for ts, us in SCENARIO:
        u[t[:-1] >= ts - dt / 2] = us
    p0, pt, dp, g = p.supply_pressure, p.tank_pressure, p.sqrt_regularization, p.valve_flow_gain
    sg = np.where(u > 0, 1.0, -1.0)
    for c, (pr, sign, area) in enumerate(((pa, 1.0, p.piston_area_a), (pb, -1.0, p.piston_area_b))):
        p_old = pr[:-1]
        su = sg if c == 0 else -sg
        q = sign * g * _reg_sqrt((p0 + pt - 2 * p_old) / 2 * su + (p0 - pt) / 2, dp) * u
        q += p.valve_leakage * (p0 + pt - 2 * p_old)
        vol = p.pipe_volume + (area * y[:-1] if c == 0 else area * (p.stroke - y[:-1]))
        swept = sign * area * np.diff(y)
        residual = dt * q - swept - vol / p.bulk_modulus * np.diff(pr)
        scale = dt * np.abs(q).sum()
        assert abs(residual.sum()) < 1e-9 * scale
        assert np.abs(residual).max() < 1e-12 * scale  # every single step, impacts included


# ---- against the independent stiff-solver reference ----------------------------------------


@pytest.fixture(scope="module")
def references():
    """Two crisp rigs: the default model, and one with a second-order valve and leakage."""
    rigs = {
        "default": HdcParams(**CRISP),
        "valve+leakage": HdcParams(
            valve_order=2,
            valve_bandwidth=50.0,
            valve_damping=0.7,
            valve_leakage=1e-13,
            piston_leakage=1e-13,
            **CRISP,
        ),
    }
    out = {}
    ts = np.arange(round(T_SCENARIO / SAMPLE) + 1) * SAMPLE
    for name, p in rigs.items():
        x0 = default_initial(p)
        z0 = [x0["position"], 0.0, x0["pressure_a"], x0["pressure_b"], 0.0, 0.0]
        ref = Reference(p, SCENARIO).run(z0, T_SCENARIO)
        out[name] = (p, ts, ref(ts)[:, :4], ref)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("rig", ["default", "valve+leakage"])
@pytest.mark.parametrize("method", METHODS)
def test_crisp_run_converges_to_the_stiff_reference_with_impacts(references, rig, method):
    """Impacts on both stops, rests at U = 0 and +-0.05, releases: the Euler solution
    converges to first order in dt to the reference (errors relative to each state's
    range; velocity samples within 0.2 ms of an impact, where the two impact instants
    differ by a step, are left out of the velocity error)."""
    p, ts, want, ref = references[rig]
    assert len(ref.impacts) == 2 and len(ref.releases) == 3
    span = np.ptp(want, axis=0)
    near_impact = np.zeros(len(ts), dtype=bool)
    for ti in ref.impacts:
        near_impact |= np.abs(ts - ti) < 2e-4
    errs = {}
    for dt in (1e-5, 1e-6):
        t, x, _ = segments(p, default_initial(p), SCENARIO, T_SCENARIO, dt, method)
        assert np.allclose(t, ts)
        e = np.abs(core(x) - want) / span
        e[near_impact, 1] = 0.0
        errs[dt] = e.max(axis=0)
    assert np.all(errs[1e-6] < 1e-3), errs
    assert np.all(errs[1e-5] < 1e-2), errs
    assert np.all(errs[1e-6] < errs[1e-5] / 5), errs  # first order: the stops do not leak


# ---- plumbing: live changes, fast call path, plain Python, bad values -------------------------


def test_a_live_parameter_change_keeps_the_spool_state():
    """The device's live change (``Config.continue_stepper``) goes on from the old spool
    position and rate: the spool then follows the analytic response of the new valve from
    that state, not a restart from 0."""
    from fuzzy_hdc_ros.device import config as configs
    from fuzzy_hdc_ros.device.spec import all_specs

    specs = all_specs(MODEL)
    values = {"model": "hdc", "valve_order": 1.0, "valve_bandwidth": 20.0}
    cfg = configs.build(MODEL, specs, values)
    st = cfg.make_stepper()
    st.advance_held(1000, [1.0, 0.0])  # 10 ms of a 20 Hz lag towards 1
    x1 = st.aux[0]
    assert x1 == pytest.approx(1 - math.exp(-2 * math.pi * 20 * 0.01), abs=1e-12)
    new = configs.build(MODEL, specs, values | {"valve_bandwidth": 40.0}).continue_stepper(st)
    assert new.aux.tolist() == st.aux.tolist() and new.t == st.t
    new.advance_held(500, [1.0, 0.0])
    want = 1 - (1 - x1) * math.exp(-2 * math.pi * 40 * 0.005)
    assert new.aux[0] == pytest.approx(want, abs=1e-12)


def test_fast_tick_path_is_bitwise_the_dispatcher_path_with_valve_and_leakage():
    p = HdcParams(valve_order=2, valve_leakage=1e-12, piston_leakage=1e-13)
    a = stepper(p, default_initial(p), 1e-5, "semi-implicit", 5)
    b = stepper(p, default_initial(p), 1e-5, "semi-implicit", 5)
    for u in (1.0, 0.0, -0.5, 0.05):
        a.advance_held(1000, [u, 300.0])
        assert b.advance(1000, [constant(u), constant(300.0)]) is None
    assert np.array_equal(a.x, b.x) and np.array_equal(a.aux, b.aux) and a.aux[0] != 0.0


@pytest.mark.parametrize(
    "values",
    [
        {"valve_order": 1.5},
        {"valve_order": 3.0},
        {"valve_order": -1.0},
        {"valve_bandwidth": 0.0},
        {"valve_damping": -0.1},
        {"valve_leakage": -1e-12},
        {"piston_leakage": float("nan")},
    ],
)
def test_bad_valve_and_leakage_parameters_rejected(values):
    with pytest.raises(InvalidInputError) as info:
        MODEL.make_params(values)
    assert any(name in str(info.value) for name in values)
