"""The smaller items of the guard issue: the disturbance clamped as the node clamps it, a
record_path that can never be a bag refused at start, malformed command messages counted
apart, a broken params YAML in one line."""

from __future__ import annotations

import io
import json
import struct

import pytest

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.recorder_process import _Session
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.offline.output import read_csv

HDC = registry.get("hdc")
CYL = {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3}


def _simulate(capsys, tmp_path, disturbance, name):
    out = tmp_path / f"{name}.csv"
    argv = ["simulate", "--model", "hdc", "--input", "const:0.3", "--disturbance", disturbance,
            "--t-end", "0.02", "--sample-period", "0.001", "-o", str(out)]  # fmt: skip
    code = main(argv)
    return code, capsys.readouterr().err, out


def test_probe_disturbance_1e308_is_clamped_like_the_node(capsys, tmp_path):
    code, err, out = _simulate(capsys, tmp_path, "const:1e308", "huge")
    assert code == 0
    assert "--disturbance const:1e308 clamped to const:100000.0" in err
    assert "max_disturbance_force = 100000 N" in err
    code, _, ref = _simulate(capsys, tmp_path, "const:1e5", "limit")
    assert code == 0
    assert (read_csv(out)[1] == read_csv(ref)[1]).all()  # the same run as at the limit


def test_square_and_step_are_clamped_level_by_level_a_sine_beyond_is_refused(capsys, tmp_path):
    code, err, _ = _simulate(capsys, tmp_path, "square:1e5,5,1e5", "sq")
    assert code == 0 and "clamped to square:50000.0,5.0,50000.0" in err  # levels 2e5, 0 -> 1e5, 0
    code, err, _ = _simulate(capsys, tmp_path, "sine:2e5,1", "sine")
    assert code == 2 and err.count("\n") == 1
    assert "reaches 200000 N, beyond max_disturbance_force 100000 N" in err


@pytest.mark.parametrize("kind", ["directory", "device"])
def test_a_record_path_that_cannot_be_a_bag_is_refused_at_start(tmp_path, kind):
    path = str(tmp_path) if kind == "directory" else "/dev/null"
    with pytest.raises(InvalidInputError) as info:
        Device(HDC, {**CYL, "record_path": path})
    msg = str(info.value)
    assert "\n" not in msg and "record_overwrite" not in msg
    if kind == "directory":
        assert f"record_path {path} is a directory" in msg and f"{path}/run.mcap" in msg
    else:
        assert "record_path /dev/null is not a regular file" in msg
    # the writer process's own message gives the right hint too
    session = _Session(io.StringIO())
    session._open(path, "none", {}, False)
    assert session.error is not None and "record_overwrite" not in session.error


def test_the_writer_hint_for_an_existing_bag_is_record_overwrite(tmp_path):
    bag = tmp_path / "old.mcap"
    bag.write_bytes(b"x")
    session = _Session(io.StringIO())
    session._open(str(bag), "none", {}, False)
    assert "record_overwrite: true replaces it" in session.error


def test_malformed_command_messages_have_their_own_counter():
    dev = Device(HDC, CYL, clock=lambda: 10**18, steady=lambda: 0)
    assert wire.command_or_none(b"\x00\x01\x00\x00\x01") is None  # not a Float64
    nan = wire.command_or_none(b"\x00\x01\x00\x00" + struct.pack("<d", float("nan")))
    assert nan is not None and nan != nan  # a NaN command is a command
    assert not dev.command(topics.VALVE_VOLTAGE, None, 0)
    assert not dev.command(topics.VALVE_VOLTAGE, nan, 0)
    h = dev.health()
    assert h.values["malformed_commands"] == 1 and h.values["rejected_commands"] == 1
    assert "1 malformed command message(s) rejected" in h.message
    assert "1 non-finite command(s) rejected" in h.message


def test_a_broken_params_yaml_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("hdc_node:\n  ros__parameters:\n    model: hdc\n    dt: [1e-5\n   bad: : :\n")
    assert main(["simulate", "--model", "hdc", "--params-file", str(bad), "--t-end", "0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"{bad}: not valid YAML: expected ',' or ']', but got ':' at line 5, column 7" in err
    json.dumps(err)  # plain text
