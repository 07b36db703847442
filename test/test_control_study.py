"""The control study's structure: a case that cannot run here is reported pending with the
reason (the extension method lands later), and a run's numbers describe the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_hdc_ros.offline.studies import control as study


def test_extension_case_is_pending_until_its_config_and_method_exist():
    ext = [c for c in study.CASES if c.solution == "extension"]
    assert len(ext) == 1
    assert study.FLOOR.missing() is None
    why = ext[0].missing()
    if why is not None:  # this checkout has no uncertain config or no extension method
        assert "config/hdc_uncertain.yaml" in why or "--solution" in why
        table = study.band_table({(ext[0].name, "step"): why})
        assert "pending" in table and why in table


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
