"""The control study's structure: every choice rule with both configs and the extension method
with the uncertain one, the extension closed loop, the enclosure, and that a run's numbers
describe the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.offline.studies import control as study
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import factory
from fuzzy_hdc_ros.solver.extension import ExtensionStepper


def test_uncertain_cases_cover_every_rule_and_the_extension_method():
    unc = [c for c in study.CASES if c.params_file == study.UNCERTAIN]
    assert {c.rule for c in unc if c.solution == "gH"} == set(choices.names())
    assert [c for c in unc if c.solution == "extension"] == [study.EXTENSION]
    assert all(c.missing() is None for c in study.CASES)
    # the crisp rows are still there, with their profiles
    assert {c.rule for c in study.CASES if c.params_file == "config/hdc.yaml"} == set(
        choices.names()
    )
    assert study.FLOOR.profiles == study.PROFILES
    # N = 0: the cut box vertices alone; 5 fuzzy parameters and 2 signum picks, 2^7 per level
    pf = read_params_file(study.UNCERTAIN)
    st = factory.make_stepper("hdc", 11, None, study.DT, "semi-implicit", pf.params,
                              pf.initial, **study.EXTENSION.stepper_options())  # fmt: skip
    try:
        assert isinstance(st, ExtensionStepper) and st.design.size == 11 * 2**7
    finally:
        st.close()
    why = study.Case("x", None, "extension", "config/none.yaml").missing()
    table = study.band_table({("x", "step"): why})
    assert "pending" in table and "config/none.yaml" in table


def test_extension_closed_loop_without_uncertainty_is_the_crisp_loop():
    """config/hdc.yaml (crisp parameters and state): the samples differ only in the picks of
    the fuzzy signs, so the envelope's core tracks as the gH loop of rule certain (whose band
    stays below a nanometre) and settles within 10 % of the first-order prediction. The two
    integrate the same loop with different steps (Euler at 1e-5 s, the samples' Strang step at
    1e-4 s, each within 1e-4 of the position's range of the stiff reference: docs/HDC.md), so
    their cores agree to that: 2e-5 m over the 50 mm step."""
    sp = "step:0.05,0.15,0.1"
    ext = study.run(study.Case("ext", None, "extension", "config/hdc.yaml"), sp, 0.3, k=2)
    crisp = study.run(study.Case("certain", "certain"), sp, 0.3, k=2)
    assert crisp.solution.width("position").max() < 1e-9
    assert ext.solution.t == pytest.approx(crisp.solution.t)
    y_ext = ext.solution.core_mid("position")
    assert np.max(np.abs(y_ext - crisp.solution.core_mid("position"))) < 2e-5
    kv = study.velocity_gains()[0]
    knee = 1 / study.KP
    predicted = (0.05 - knee) / kv + math.log(knee / study.BAND) / (kv * study.KP)
    m = study.metrics(ext, 0.2, study.T_STEP)
    assert m["settle_s"] == pytest.approx(predicted, rel=0.1)
    assert ext.u.max() == 1.0  # the 50 mm error saturates U, as in the crisp loop
    assert np.max(np.abs(ext.u - crisp.u)) < 1e-4


def test_uncertain_rows_and_the_enclosure():
    """A short uncertain step: the extension envelope is wider than without uncertainty,
    contains itself, and the gH rows are compared with it tick by tick."""
    sp, t_end = "step:0.05,0.15,0.1", 0.08
    ext = study.run(study.EXTENSION, sp, t_end, k=3)
    floor = study.run(study.Case("floor", "floor", "gH", study.UNCERTAIN), sp, t_end, k=3)
    me = study.metrics(ext, 0.06, study.T_STEP)
    assert me["width_end_mm"] > 0.1  # the parameters' spread, above the crisp 0.03 mm
    assert me["core_width_end_mm"] <= me["width_end_mm"]
    assert me["err_band_lo_mm"] <= me["core_band_lo_mm"] <= me["core_band_hi_mm"]
    assert me["core_band_hi_mm"] <= me["err_band_hi_mm"]
    self_gap = study.enclosure(ext, ext)
    assert self_gap["contain@0"] == 1.0 and self_gap["ratio@0"] == pytest.approx(1.0)
    g = study.enclosure(floor, ext)
    lo, up = floor.solution.state("position")[1:, 0].T, ext.solution.state("position")[1:, 0].T
    inside = (lo[0] <= up[0]) & (up[1] <= lo[1])
    assert g["contain@0"] == pytest.approx(inside.mean(), abs=0.05)
    table = study.enclosure_table({("floor", "step"): g, ("x", "sine"): None})
    assert table.count("\n") == 3 and "ended early" in table


def test_metrics_of_a_step_run():
    res = study.run(study.FLOOR, "step:0.05,0.15,0.1", 0.6, k=3)
    m = study.metrics(res, 0.5, study.T_STEP)
    y = res.solution.core_mid("position")
    t_in = study.T_STEP + m["settle_s"]
    after = res.solution.t >= t_in
    assert np.all(np.abs(y[after] - 0.15) <= study.BAND)
    assert np.abs(y[res.solution.t >= t_in - 2e-3][0] - 0.15) > study.BAND or m["settle_s"] == 0
    assert m["width_max_mm"] == pytest.approx(0.1, rel=0.05)  # the position floor, 1e-4 m
    # the error band over the support holds the core error and is as wide as the support
    assert m["err_band_lo_mm"] < -m["core_err_max_mm"] or m["err_band_lo_mm"] < 0
    assert m["err_band_hi_mm"] - m["err_band_lo_mm"] >= 0.95 * m["width_end_mm"]
    assert not m["failure"] and math.isnan(study.metrics(res, 0.5, None)["settle_s"])


def test_first_order_prediction_meets_the_knee():
    kv, kp = 0.5, 40.0
    t = np.array([0.0, (0.05 - 1 / kp) / kv, 10.0])
    y = study.first_order_step(t, 0.05, kp, kv)
    assert y[0] == 0.0 and y[1] == pytest.approx(0.05 - 1 / kp) and y[2] == pytest.approx(0.05)
