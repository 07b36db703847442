"""The PID position controller against analytic expectations (no ROS)."""

import math

import pytest

from fuzzy_hdc_ros.device.position_control import PidGains, PositionController
from fuzzy_hdc_ros.errors import InvalidInputError

T = 1e-3


def test_proportional_action_and_saturation():
    c = PositionController(PidGains(kp=20.0, u_max=0.8), T)
    assert c.update(0.11, 0.10) == pytest.approx(0.2)
    assert c.update(0.20, 0.10) == 0.8 and c.saturated
    assert c.update(0.00, 0.10) == -0.8 and c.saturated


def test_integral_sums_ki_t_e():
    c = PositionController(PidGains(kp=0.0, ki=5.0, u_max=10.0), T)
    for n in range(1, 101):
        u = c.update(0.01, 0.0)
        assert u == pytest.approx(n * 5.0 * T * 0.01, rel=1e-12)


def test_no_windup_while_saturated_and_immediate_recovery():
    """Held in saturation for 1 s by a large error, the integral does not grow; once the
    error reverses, U leaves saturation at once (a naive PI would stay saturated for about
    integral / (ki T e) more periods)."""
    g = PidGains(kp=10.0, ki=50.0, u_max=1.0)
    c = PositionController(g, T)
    for _ in range(1000):
        assert c.update(0.2, 0.0) == 1.0  # e = 0.2: kp e = 2 > 1
    assert c.integral == 0.0
    u = c.update(0.0, 0.05)  # overshoot: e = -0.05
    assert u == pytest.approx(10.0 * -0.05 + 50.0 * T * -0.05)
    assert not c.saturated


def test_filtered_derivative_on_the_measurement():
    """For a ramp y = s t the filtered derivative settles at -kd s (the fixed point of the
    backward-Euler filter); a setpoint step does not kick it."""
    g = PidGains(kp=0.0, kd=0.5, tf=0.01, u_max=100.0)
    c = PositionController(g, T)
    s = 0.2
    for n in range(2000):
        c.update(0.0, s * n * T)
    assert c.derivative == pytest.approx(-0.5 * s, rel=1e-9)
    d = c.derivative
    c.update(5.0, s * 2000 * T)  # setpoint jumps: the derivative follows y only
    assert c.derivative == pytest.approx(d, rel=1e-9)


def test_closed_loop_with_an_integrator_plant_matches_the_discrete_solution():
    """Plant y' = k U (ideal velocity actuator), P control, U unsaturated: the discrete loop
    is y_{n+1} = y_n + T k kp (r - y_n), so the error decays by (1 - T k kp) per period."""
    k, kp, r = 0.5, 40.0, 0.1
    c = PositionController(PidGains(kp=kp, u_max=100.0), T)
    y = 0.0
    for n in range(1, 501):
        y += T * k * c.update(r, y)
        assert r - y == pytest.approx(r * (1 - T * k * kp) ** n, rel=1e-9)


def test_stale_or_missing_measurement_gives_zero_and_holds_the_integral():
    c = PositionController(PidGains(kp=1.0, ki=10.0, stale_timeout=0.05), T)
    assert c.update(0.1, None) == 0.0 and c.stale
    c.update(0.1, 0.0)
    held = c.integral
    assert c.update(0.1, 0.0, age=0.06) == 0.0 and c.stale and c.integral == held
    assert c.update(0.1, math.nan) == 0.0
    assert c.stale_updates == 3
    assert c.update(0.1, 0.0, age=0.01) != 0.0 and not c.stale


def test_parse_and_bad_gains():
    assert PidGains.parse("pid:3,0.5,0.01") == PidGains(3.0, 0.5, 0.01)
    assert PidGains.parse("pid:3") == PidGains(3.0)
    for bad in ("pd:1", "pid:", "pid:a", "pid:1,2,3,4"):
        with pytest.raises(InvalidInputError):
            PidGains.parse(bad)
    for kw in ({"kp": -1.0}, {"kp": math.inf}, {"kp": 1.0, "u_max": 0.0}):
        with pytest.raises(InvalidInputError):
            PidGains(**kw)
    with pytest.raises(InvalidInputError):
        PositionController(PidGains(1.0), 0.0)
