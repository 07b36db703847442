"""The step guard (models/step_limits.py, models/hdc_limits.py): each limit against the real
integrators (just inside stays bounded, outside grows), and the issue's probes refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import balance_pressures
from fuzzy_hdc_ros.models.step_limits import kdk_matrix, oscillator_dt
from fuzzy_hdc_ros.offline.studies.hdc_stability import relaxation_rates, stiffness
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import parse

HDC = registry.get("hdc")
DF = registry.get("dry_friction")
#: the crisp cylinder damped by its viscous friction alone (the oscillation's weakest case)
CRISP = {"eps": 0.0, "valve_eps": 0.0, "coulomb_friction": 0.0, "stiction_friction": 0.0}
INSIDE, OUTSIDE = 0.9, 1.3


def _limit(model, values, integrator, mode):
    p = model.make_params(values)
    return next(lim.dt_max for lim in model.step_limits(p, integrator) if lim.mode == mode)


def _energy_rate(values, method, dt, solution="gh", t_end=0.2):
    """Growth rate (1/s) of the closed-valve oscillation's energy ``m v^2/2 + F^2/(2k)``
    (F the net hydraulic force) of the core, kicked at 1 um from the bottom stop, from a
    least-squares fit of log W until W grew 1e4 times (the stop then cuts the growth)."""
    p = HDC.make_params(values)
    pa, pb = balance_pressures(p)
    x0 = {"position": 1e-6, "velocity": 1e-4, "pressure_a": pa, "pressure_b": pb}
    ext = solution == "extension"
    st = make_stepper(HDC, 2, "floor", dt, method, values, x0, solution=solution,
                      extension_dt=dt if ext else None)  # fmt: skip
    every = max(1, round(t_end / dt / 2000))
    sol = simulate(st, t_end, [parse("const:0"), parse("const:0")], every)
    s = sol.x[:, :, -1, 0]
    f = p.piston_area_a * s[:, 2] - p.piston_area_b * s[:, 3]
    k = np.array([stiffness(p, y) for y in s[:, 0]])
    w = 0.5 * p.mass * s[:, 1] ** 2 + f * f / (2 * k)
    big = np.nonzero(w > 1e4 * w[0])[0]
    n = big[0] if len(big) else len(w)
    if n < 5:
        return math.inf
    return float(np.polyfit(sol.t[:n], np.log(w[:n]), 1)[0] / 2)


@pytest.mark.parametrize(
    ("values", "method"),
    [
        (CRISP, "explicit"),  # 1.23e-5 s at the defaults (docs/HDC.md)
        ({**CRISP, "bulk_modulus": 1.4e9}, "explicit"),  # 8.8e-6 s
        ({**CRISP, "pipe_volume": 1e-7}, "semi-implicit"),  # 2/w_max = 1.1e-4 s
    ],
)
def test_the_oscillation_limit_separates_decay_from_growth(values, method):
    dt = _limit(HDC, values, method, "closed-valve oscillation")
    assert (
        _energy_rate(values, method, INSIDE * dt) < 0 < _energy_rate(values, method, OUTSIDE * dt)
    )


def test_the_attainable_sets_oscillation_limit_is_its_kick_drift_kick_step():
    values = {**CRISP, "pipe_volume": 1e-7}
    dt = _limit(HDC, values, "extension", "closed-valve oscillation")
    w2 = max(stiffness(HDC.make_params(values), y) for y in (0.0, 0.2)) / 20.0
    assert dt == pytest.approx(2 / math.sqrt(w2), rel=0.02)  # weakly damped: about 2 / w
    assert np.max(np.abs(np.linalg.eigvals(kdk_matrix(0.99 * dt, w2, 175 / 20)))) <= 1 + 1e-9
    grow = _energy_rate(values, "", OUTSIDE * dt, "extension")
    assert _energy_rate(values, "", INSIDE * dt, "extension") < 0 < grow


@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
def test_the_stop_relaxation_limit_separates_decay_from_growth(method):
    p = HDC.make_params(CRISP)
    dt = _limit(HDC, CRISP, method, "stop relaxation")
    assert (
        relaxation_rates(p, INSIDE * dt, method)[0]
        < 0
        < relaxation_rates(p, OUTSIDE * dt, method)[0]
    )


def _width(model, values, dt, method, u, t_end, rule=None):
    st = make_stepper(model, 3, rule, dt, method, values)
    sig = [parse(u)] + [parse("const:0")] * (len(model.inputs) - 1)
    sol = simulate(st, t_end, sig, max(1, round(t_end / dt / 200)))
    return float(np.max(sol.x[:, 0, 0, 1] - sol.x[:, 0, 0, 0])), float(np.max(np.abs(sol.x[:, 1])))


@pytest.mark.parametrize("method", ["explicit", "semi-implicit"])
def test_the_viscous_damping_limit_keeps_the_fuzzy_widths(method):
    values = {"viscous_friction": 5e6}  # the probe: the band covered the stroke
    dt = _limit(HDC, values, method, "viscous damping")
    assert dt == pytest.approx(20 / 5e6)
    inside = _width(HDC, values, 0.95 * dt, method, "const:0.3", 2e-3)
    outside = _width(HDC, values, 1.1 * dt, method, "const:0.3", 2e-3)
    assert inside[0] < 1e-4 and inside[1] < 0.1
    assert outside[0] == pytest.approx(0.2)  # the whole stroke


def test_the_friction_transition_is_no_limit_of_the_runs():
    # its linear limit 2 m eps / (F_c + F_s) is 2.2e-7 s at eps = 1e-6: 1e-5 s is 46 times
    # that, and the widths stay those of the default eps
    narrow = _width(HDC, {"eps": 1e-6}, 1e-5, "semi-implicit", "square:1,5", 0.4)
    default = _width(HDC, {}, 1e-5, "semi-implicit", "square:1,5", 0.4)
    assert narrow[0] < 2 * default[0] < 1e-3
    assert HDC.make_params({"eps": 1e-6})  # and the guard takes it
    Device(HDC, {"model": "hdc", "rate_hz": 1000.0, "eps": 1e-6, "alpha_levels": 3})


def test_dry_friction_damping_limit_against_its_runs():
    values = {"a": 1e4, "eps": 0.0, "disturbance_spread": [-0.1, 0.0, 0.1]}
    dt = _limit(DF, values, "explicit", "viscous damping")
    assert dt == pytest.approx(1e-4)
    # rule floor: rule 5 (dry friction's default) grows the velocity widths at rest by design
    inside = _width(DF, values, 0.95 * dt, "explicit", "const:0", 0.05, "floor")
    outside = _width(DF, values, 1.1 * dt, "explicit", "const:0", 0.05, "floor")
    assert inside[0] < 0.1 and outside[0] > 1e3 * inside[0]


def test_the_attainable_set_takes_the_stiff_friction_it_integrates():
    # the trapezoidal kicks are A-stable: viscous_friction 5e6 at the default extension_dt
    # is not refused, and its samples stay within the physical ranges
    cfg = {"model": "hdc", "rate_hz": 1000.0, "solution": "extension", "viscous_friction": 5e6}
    dev = Device(HDC, {**cfg, "alpha_levels": 2})
    st = make_stepper(HDC, 2, solution="extension", params={"viscous_friction": 5e6})
    sol = simulate(st, 0.05, [parse("const:0.3"), parse("const:0")], 10)
    p = dev.cfg.params
    ranges = HDC.physical_ranges(p, float(np.max(np.abs(sol.x[:, 1]))), [1.0, 0.0])
    for i, (lo, hi) in enumerate(ranges):
        assert np.all(sol.x[:, i] >= lo) and np.all(sol.x[:, i] <= hi)


def _radius(method, h, w2, d):
    """Spectral radius of one Euler step of the damped oscillator (velocity, spring)."""
    if method == "explicit":
        m = np.array([[1 - h * d, -h * w2], [h, 1.0]])
    else:  # the velocity first, the spring with the new velocity
        m = np.array([[1 - h * d, -h * w2], [h * (1 - h * d), 1 - h * h * w2]])
    return np.max(np.abs(np.linalg.eigvals(m)))


def test_oscillator_formulas_against_the_step_matrices():
    rng = np.random.default_rng(3)
    for _ in range(200):
        w2, d = 10 ** rng.uniform(-2, 8), 10 ** rng.uniform(-3, 5)
        for method in ("explicit", "semi-implicit"):
            dt = oscillator_dt(method, w2, d)
            assert _radius(method, 0.999 * dt, w2, d) <= 1 + 1e-9
            assert _radius(method, 1.001 * dt, w2, d) > 1


# ---------------------------------------------------------------- the probes
def _one_line_error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_probe_simulate_pipe_volume_1e_8_is_refused_with_the_limit(capsys):
    err = _one_line_error(capsys, [
        "simulate", "--model", "hdc", "--params-file", "config/hdc.yaml",
        "--param", "pipe_volume=1e-8", "--input", "const:-1", "--t-end", "3",
    ])  # fmt: skip
    assert "dt = 1e-05 s is unstable: stop relaxation" in err
    assert "pipe_volume = 1e-08" in err and "largest stable dt is below 3.51e-09 s" in err


@pytest.mark.parametrize("mu", ["5e6", "1e300"])
def test_probe_simulate_viscous_friction_is_refused(capsys, mu):
    err = _one_line_error(capsys, [
        "simulate", "--model", "hdc", "--params-file", "config/hdc.yaml",
        "--param", f"viscous_friction={mu}", "--input", "const:-1", "--t-end", "3",
    ])  # fmt: skip
    assert "is unstable: viscous damping" in err and f"viscous_friction = {float(mu):.4g}" in err


@pytest.mark.parametrize(
    "changes",
    [{"pipe_volume": 1e-300}, {"viscous_friction": 5e6}, {"viscous_friction": 1e300}],
)
def test_probe_live_changes_that_break_the_step_are_refused(changes):
    dev = Device(HDC, {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3})
    dev.command("valve_voltage", -1.0, 0)
    before = dev.cfg
    ch = dev.set_parameters(changes)
    (name,) = changes
    assert not ch.ok and "is unstable" in ch.reason and f"{name} = " in ch.reason
    assert "largest stable dt" in ch.reason and "\n" not in ch.reason
    assert dev.cfg is before


def test_the_guard_refuses_at_start_and_at_reset():
    bad = {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3, "pipe_volume": 1e-8}
    with pytest.raises(InvalidInputError, match="unstable: stop relaxation"):
        Device(HDC, bad)
    dev = Device(HDC, {**bad, "pipe_volume": 5e-5})
    dev.settings.values["pipe_volume"] = 1e-8  # a value that got past the set
    ok, msg = dev.reset()
    assert not ok and "unstable: stop relaxation" in msg
