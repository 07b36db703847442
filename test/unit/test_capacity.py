"""The attainable set's capacity check: what a configuration needs (samples x steps x rate,
counted independently here), what a calibration run measures, the threads the device runs
and the remedies it names when real time is out of reach."""

from __future__ import annotations

import time

import pytest

from fuzzy_hdc_ros.device import capacity
from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.spec import all_specs
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.solver.ensemble import default_threads

DRY = registry.get("dry_friction")
#: the attainable set of dry friction with a fuzzy mu at 100 Hz: its 1e-3 s step is 10 steps
#: per tick; 3 levels of a 2-d box (mu, the signum pick) have 2^2 vertices each
SMALL = {"model": "dry_friction", "solution": "extension", "rate_hz": 100.0,
         "alpha_levels": 3, "mu": [0.3, 0.4, 0.5], "extension_edge_points": 0,
         "extension_refine_samples": 0}  # fmt: skip


def _cfg(**over):
    return configs.build(DRY, all_specs(DRY), {**SMALL, **over})


def test_a_small_design_is_real_time_on_one_thread():
    cap = capacity.measure(_cfg())
    st = _cfg().make_stepper(refine=False)
    assert cap.samples == st.design.size and cap.substeps == 10 and cap.rate_hz == 100.0
    assert cap.needed == st.design.size * 10 * 100.0
    assert cap.measured > 0 and cap.real_time
    assert cap.threads == 1  # one suffices: the other cores stay free
    assert cap.advice().endswith(": real time")
    assert capacity.measure(configs.build(DRY, all_specs(DRY), {"model": "dry_friction"})) is None


def test_a_fixed_thread_count_is_kept():
    assert capacity.measure(_cfg(extension_threads=2)).threads == 2


def test_all_cores_when_one_thread_falls_short(monkeypatch):
    """The choice between one thread and every core, on calibrations of given speeds."""
    runs = []

    def calibrate(cfg, threads):
        runs.append(threads)
        measured = 1e3 if threads == 1 else 1e12  # one thread far too slow, all cores enough
        return capacity.Capacity(100, 10, 100.0, threads, measured)

    monkeypatch.setattr(capacity, "_calibrate", calibrate)
    monkeypatch.setattr(capacity, "default_threads", lambda: 4)
    assert capacity.measure(_cfg()).threads == 4 and runs == [1, 4]


def test_the_advice_names_the_real_time_factor_that_fits_and_smaller_designs():
    cap = capacity.Capacity(1000, 10, 1000.0, 2, 5e6, (("alpha_levels:=3", 100),))
    assert not cap.real_time  # needs 1e7, has 0.7 * 5e6
    text = cap.advice()
    assert "real_time_factor:=0.35" in text  # 0.7 * 5e6 / 1e7
    assert "alpha_levels:=3 (100 samples)" in text  # 1e6 sample-steps/s fit in 3.5e6
    assert "\n" not in text


@pytest.mark.skipif(default_threads() < 2, reason="one core: nothing to choose")
def test_the_device_runs_the_threads_its_capacity_chose():
    dev = Device(DRY, SMALL)
    assert dev.capacity is not None and dev.stepper.n_threads == dev.capacity.threads == 1


def test_an_interrupted_calibration_call_does_not_count(monkeypatch):
    """Calls of about 2 ms with every fourth one interrupted for 40 ms: the rate is that of
    the short calls, as the wrapper times them itself (their mean would be several times
    slower). The bounds come from the wrapper's own clock, so a loaded machine that
    stretches the 2 ms sleeps moves them with it."""
    real = configs.Config.make_stepper
    short: list[float] = []
    every: list[float] = []

    class Interrupted:
        def __init__(self, st):
            self.st, self.calls = st, 0

        def __getattr__(self, name):
            return getattr(self.st, name)

        def advance_held(self, n, held):
            self.calls += 1
            t = time.perf_counter()
            time.sleep(0.04 if self.calls % 4 == 0 else 0.002)
            out = self.st.advance_held(n, held)
            took = time.perf_counter() - t
            every.append(took)
            if self.calls % 4 and self.calls > 1:  # not the warm-up call
                short.append(took)
            return out

    monkeypatch.setattr(configs.Config, "make_stepper",
                        lambda self, **kw: Interrupted(real(self, **kw)))  # fmt: skip
    cap = capacity._calibrate(_cfg(), 1)
    work = cap.samples * cap.substeps
    assert len(every) >= 5  # the warm-up call, three short ones and an interrupted one
    mean = sum(every[1:]) / len(every[1:])
    assert work / (max(short) + 1e-3) < cap.measured <= work / min(short)
    assert cap.measured > 1.5 * work / mean
