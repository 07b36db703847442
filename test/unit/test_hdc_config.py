"""config/hdc.yaml and its loader: same names and values as the code."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_hdc_ros.device.params_file import default_path, read_params_file
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.hdc import HdcParams, check_initial, default_initial
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.integrate import initial_state


def test_default_file_matches_dataclass_and_initial_state():
    cfg = read_params_file()
    assert cfg.node == "/**" and cfg.model == "hdc"
    fields = {f.name: f.default for f in dataclasses.fields(HdcParams)}
    assert set(cfg.params) == set(fields)  # every parameter documented in the file
    for name, value in cfg.params.items():
        assert isinstance(value, float) and value == pytest.approx(fields[name], rel=1e-12)
    model = registry.get("hdc")
    params = model.make_params(cfg.params)
    ref = default_initial(params)
    assert set(cfg.initial) == set(ref)
    for name, value in cfg.initial.items():
        assert value == pytest.approx(ref[name], rel=1e-7, abs=1e-12)
    check_initial(params, cfg.initial)
    assert initial_state(model, cfg.other["alpha_levels"], cfg.initial).shape == (4, 11, 2)
    assert cfg.other["dt"] == model.default_dt and cfg.other["method"] == model.default_method
    choice.get(cfg.other["choice"])
    assert cfg.floors() == model.default_floors
    assert cfg.other["small_velocity"] == model.default_v_small


def write(tmp_path, text):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


def test_unknown_key_and_named_node(tmp_path):
    text = default_path().read_text()
    bad = text.replace("    stroke: 0.2", "    stroke_length: 0.2")
    with pytest.raises(InvalidInputError, match="stroke_length"):
        read_params_file(write(tmp_path, bad))
    two = "other:\n  ros__parameters:\n    model: hdc\n    mass: 5.0\n" + text
    assert read_params_file(write(tmp_path, two)).params == {"mass": 5.0}
    cfg = read_params_file(write(tmp_path, two), node="fuzzy_hdc")
    assert cfg.params["mass"] == 20.0
    assert read_params_file(write(tmp_path, two), node="missing").params["mass"] == 20.0  # /**
    with pytest.raises(InvalidInputError, match="no entry"):
        read_params_file(write(tmp_path, two.replace("/**:", "fuzzy_hdc:")), node="missing")
    with pytest.raises(InvalidInputError):
        read_params_file(write(tmp_path, "just a string"))
    with pytest.raises(InvalidInputError, match="ros__parameters"):
        read_params_file(write(tmp_path, "fuzzy_hdc:\n  x: 1\n"))
    ok = read_params_file(write(tmp_path, "n:\n  ros__parameters:\n    gain: 1.0\n"),
                          extra_keys=["gain"])  # fmt: skip
    assert ok.other["gain"] == 1.0 and ok.model == "hdc"


def test_bad_value_in_file_rejected(tmp_path):
    text = default_path().read_text().replace("    mass: 20.0", "    mass: -20.0")
    cfg = read_params_file(write(tmp_path, text))
    with pytest.raises(InvalidInputError, match="mass"):
        registry.get("hdc").make_params(cfg.params)
    assert np.isfinite(cfg.params["mass"])
