"""States against their physical ranges (models/state_ranges.py, models/hdc_limits.py): a
fault in the device's diagnostics and in the simulate summary, and a property test: random
parameter sets within the declared ranges are refused with a named limit or run inside the
physical ranges."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.health import ERROR
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams
from fuzzy_hdc_ros.models.state_ranges import range_fault

HDC = registry.get("hdc")
CYL = {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3}
PERIOD = 1_000_000  # ns
T0 = 1_000 * 1_000_000_000


def _device(values):
    clock = [T0]
    dev = Device(HDC, values, clock=lambda: clock[0], steady=lambda: 0)
    dev.start(lambda *a: None)
    dev.tick(clock[0])
    return dev, clock


def _tick(dev, clock, n):
    for _ in range(n):
        clock[0] += PERIOD
        dev.tick(clock[0])


def test_the_probes_state_at_the_stop_is_a_fault_in_the_diagnostics():
    # the probe state: at the bottom stop, U = -1, pA in [4.6, 14.3] MPa (above the
    # 10 MPa supply with A venting to tank)
    dev, clock = _device(CYL)
    dev.command(topics.VALVE_VOLTAGE, -1.0, clock[0])
    for _ in range(15):  # onto the bottom stop (0.2 s), then 1.3 s at rest there
        _tick(dev, clock, 100)
        dev.command(topics.VALVE_VOLTAGE, -1.0, clock[0])
    assert dev.health().level != ERROR and dev.range_fault is None
    assert dev.stepper.x[0, -1, 0] == 0.0
    x = dev.stepper.x
    x[0] = 0.0
    x[1] = 0.0
    x[2, :, 0], x[2, :, 1] = 4.6e6, 14.3e6
    h = dev.health()
    assert h.level == ERROR and "pressure_a support [4.6e+06, 1.43e+07] Pa" in h.message
    assert "outside its physical range [1e+04, 1.1" in h.message  # supply + friction + 10 %
    assert h.values["range_fault"] == h.message and h.values["range_faults"] == 1
    assert h.values["fault"] == ""  # the model is not held: it runs on with the fault shown
    assert dev.reset()[0] and dev.health().values["range_fault"] == ""


def test_the_running_check_sees_a_state_between_reports():
    dev, _clock = _device(CYL)
    dev.stepper.x[0, 0, 0] = -0.01  # a position below the bottom stop
    fault = dev.check_ranges()
    assert fault is not None and fault.startswith("position support [-0.01, ")
    assert "outside its physical range [0, 0.2] m" in fault


def test_ranges_follow_load_and_motion():
    p = HdcParams()
    lo, hi = HDC.physical_ranges(p, 0.0, [1.0, 0.0])[2]
    assert lo == p.cavitation_pressure
    # at rest without load: the supply (the friction cannot hold more: A_B p0 + F_c + F_s
    # is below A_A p0) and 10 % of the supply
    assert hi == pytest.approx(1.1e7)
    # pulling out with 1e4 N holds pB at (A_A p0 + F) / A_B: above it is out of range
    _, hi_b = HDC.physical_ranges(p, 0.0, [1.0, 1e4])[3]
    held = (8.04e-4 * 1e7 + 1e4) / p.piston_area_b
    assert hi_b > held
    x = np.zeros((4, 2, 2))
    x[0], x[2], x[3] = 0.1, 1e6, held
    assert range_fault(HDC, p, x, [1.0, 1e4], 0.0)[0] is None
    assert "pressure_b" in range_fault(HDC, p, x, [1.0, 0.0], 0.0)[0]
    # a past speed allows the kinetic overshoot, fading at mu / (2 m) = 4.4 1/s
    x[2], x[3] = 1.5e7, 1e6
    assert range_fault(HDC, p, x, [1.0, 0.0], 0.1, (0.5, 0.0))[0] is None
    assert range_fault(HDC, p, x, [1.0, 0.0], 3.0, (0.5, 0.0))[0] is not None


def test_simulate_prints_the_fault_in_its_summary(capsys):
    code = main([
        "simulate", "--model", "hdc", "--params-file", "config/hdc.yaml",
        "--init", "pressure_a=1.5e7", "--input", "const:-1", "--t-end", "0.01",
    ])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 1
    assert "physical ranges: FAULT: pressure_a support [1.5e+07, 1.5e+07] Pa at t = 0 s" in out
    assert err.strip().endswith("outside its physical range [1e+04, 1.1e+07] Pa")
    assert err.count("\n") == 1
    assert main(["simulate", "--model", "hdc", "--input", "const:-1", "--t-end", "0.01"]) == 0
    assert "physical ranges: every state within them" in capsys.readouterr().out


def _log_around(default: float, lo: float | None, hi: float | None, decades: float = 2.0):
    a, b = default / 10**decades, default * 10**decades
    a = a if lo is None else max(a, lo)
    b = b if hi is None else min(b, hi)
    return st.floats(np.log10(a), np.log10(b)).map(lambda e: float(10**e))


def _strategies():
    out = {}
    for f in dataclasses.fields(HdcParams):
        m, d = f.metadata, f.default
        if f.name in ("valve_order", "delta", "eps", "valve_eps", "disturbance_spread"):
            continue
        if isinstance(d, float) and d > 0:
            out[f.name] = _log_around(d, m["min"], m["max"])
    out["valve_leakage"] = st.sampled_from([0.0, 1e-13, 1e-12])
    out["piston_leakage"] = st.sampled_from([0.0, 1.5e-14])
    out["valve_order"] = st.sampled_from([0.0, 1.0, 2.0])
    return out


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.fixed_dictionaries({}, optional=_strategies()),
    st.sampled_from([1.0, -1.0, 0.3]),
    st.sampled_from(["semi-implicit", "explicit"]),
)
def test_random_parameters_are_refused_by_name_or_run_in_range(params, u, method):
    try:
        dev, clock = _device({**CYL, **params, "method": method})
    except InvalidInputError as exc:
        msg = str(exc)
        assert "\n" not in msg
        assert "is unstable" in msg or any(n in msg for n in params) or "initial" in msg, msg
        return
    dev.command(topics.VALVE_VOLTAGE, u, clock[0])
    for _ in range(30):
        _tick(dev, clock, 1)
        assert dev.fault is None
        assert dev.check_ranges() is None, (params, u)
