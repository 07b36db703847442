"""The device stays alive: physical magnitudes, the trial tick before a start, a change or a
reset is accepted, bounded substeps (ROS-free, fake clocks)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.limits import MAGNITUDE, TRIAL_STEPS, input_cases
from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry

DF = registry.get("dry_friction")
HDC = registry.get("hdc")
LIGHT = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 5}
CYL = {"model": "hdc", "rate_hz": 1000.0, "dt": 1e-5, "alpha_levels": 3}
P = 10_000_000
T0 = 1_000 * 1_000_000_000


class Applied:
    """Collects the applied valve voltage of every tick."""

    def __init__(self) -> None:
        self.u: list[float] = []

    def emit(self, t_ns, names, msgs) -> None:
        for name, data in zip(names, msgs, strict=True):
            if name == topics.APPLIED_VALVE_VOLTAGE:
                self.u.append(struct.unpack_from("<d", data, 4)[0])


def _device(model=DF, base=LIGHT, **over):
    clock = [T0]
    dev = Device(model, {**base, **over}, clock=lambda: clock[0], steady=lambda: 0)
    out = Applied()
    dev.start(out.emit)
    dev.tick(clock[0])
    return dev, out, clock


def _run(dev, clock, n, period=P):
    for _ in range(n):
        clock[0] += period
        dev.tick(clock[0])


def test_initial_values_beyond_physical_magnitudes_are_rejected():
    dev, _out, _clock = _device(HDC, CYL)
    for name, value in (
        ("initial_velocity", 1e308),
        ("initial_pressure_a", 1e308),
        ("initial_pressure_b", [1e5, 2e5, 3e5, 2e10]),
    ):
        ch = dev.set_parameters({name: value})
        assert not ch.ok and "no physical sense" in ch.reason and name in ch.reason, ch.reason
    assert dev.settings.pending() == set()
    with pytest.raises(InvalidInputError, match="initial_velocity"):
        Device(HDC, {**CYL, "initial_velocity": -2e3})
    assert MAGNITUDE["Pa"] >= 1e9  # hydraulic pressures of up to 1 GPa are allowed


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"mass": 1e-300}, "mass must be in [0.001, 1e+06] kg"),  # the model's range
        ({"bulk_modulus": 1e30}, "bulk_modulus must be in [1e+06, 1e+12] Pa"),
        # each within its range, but the run leaves physical sense within one tick (the trial)
        ({"valve_flow_gain": 1e10}, "rejected: within one tick (U = 0.3)"),  # the held command
        ({"mass": 1e-3, "bulk_modulus": 1e12}, "rejected: within one tick"),  # too stiff for dt
    ],
)
def test_changes_without_physical_sense_are_rejected_and_the_run_goes_on(changes, word):
    dev, out, clock = _device(HDC, CYL, command_timeout=0.0)
    dev.command(topics.VALVE_VOLTAGE, 0.3, clock[0])
    _run(dev, clock, 5, 1_000_000)
    before = dev.cfg
    ch = dev.set_parameters(changes)
    assert not ch.ok and word in ch.reason, ch.reason
    assert "\n" not in ch.reason
    assert dev.cfg is before
    assert all(dev.settings.values[k] == before.values[k] for k in changes)
    _run(dev, clock, 5, 1_000_000)
    assert dev.fault is None and len(out.u) == 10 and np.all(np.isfinite(dev.stepper.x))


def test_a_sensible_live_change_passes_the_trial_and_applies():
    dev, _out, clock = _device(HDC, CYL)
    _run(dev, clock, 2, 1_000_000)
    assert dev.set_parameters({"mass": 25.0, "bulk_modulus": 1.0e9}).ok
    assert dev.cfg.params.mass == 25.0
    assert dev.set_parameters({"initial_velocity": 0.05}).ok  # waits for the reset
    assert dev.reset()[0] and dev.stepper.x[1, 0, 0] == 0.05


def test_a_start_configuration_that_diverges_is_refused_with_the_reason():
    # explicit Euler of v' = -a v at a dt = 100: the velocity grows 99-fold per step
    with pytest.raises(InvalidInputError, match="start configuration does not run"):
        Device(DF, {**LIGHT, "a": 1e6, "choice": "hukuhara"})


def test_a_reset_that_cannot_run_is_refused_and_changes_nothing():
    dev, out, clock = _device(command_timeout=0.0)
    dev.command(topics.VALVE_VOLTAGE, 0.5, clock[0])
    _run(dev, clock, 3)
    dev.settings.values["a"] = 1e6  # a value that got past the set (as a model change could)
    x, t, cfg = dev.stepper.x.copy(), dev.stepper.t, dev.cfg
    ok, message = dev.reset()
    assert not ok and message.startswith("reset refused: the initial state does not run")
    assert dev.cfg is cfg and dev.stepper.t == t and dev.ticks == 3
    np.testing.assert_array_equal(dev.stepper.x, x)
    _run(dev, clock, 1)
    assert dev.ticks == 4 and out.u[-1] == 0.5  # the run and its command go on


def test_the_trial_is_bounded_and_tries_both_extreme_voltages():
    cases = input_cases([0.2, 50.0], 0.8)
    assert [list(c) for c in cases] == [[0.2, 50.0], [0.8, 50.0], [-0.8, 50.0]]
    # a slow tick (10 000 substeps) is tried for TRIAL_STEPS steps per case only
    cfg = configs.build(DF, all_specs(DF), {**LIGHT, "rate_hz": 1.0})
    assert cfg.substeps == 10_000 > TRIAL_STEPS


def test_substeps_per_tick_are_bounded():
    with pytest.raises(InvalidInputError, match="more than 100000"):
        configs.build(DF, all_specs(DF), {**LIGHT, "rate_hz": 1.0, "dt": 1e-9})
