"""docs/CONTROL.md: the parameter table of hdc_position_controller matches its declarations;
its fuzzy-hdc commands are accepted by the CLI as written."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest
from repo_files import doc_commands

from fuzzy_hdc_ros.cli.main import build_parser
from fuzzy_hdc_ros.cli.simulate_control import _values
from fuzzy_hdc_ros.device.control_spec import controller_specs
from fuzzy_hdc_ros.device.spec import specs_table

DOC = Path(__file__).resolve().parents[2] / "docs" / "CONTROL.md"


def test_controller_parameter_table_is_current():
    text = DOC.read_text()
    for row in specs_table(controller_specs()).splitlines():
        assert row in text, f"docs/CONTROL.md lacks or differs in: {row}"


def test_documented_fuzzy_hdc_commands_parse(monkeypatch):
    monkeypatch.chdir(DOC.parents[1])  # the doc's paths are relative to the repository
    lines = doc_commands(DOC.read_text())
    assert sum("--controller" in w for w in lines) >= 2
    for words in lines:
        try:
            args = build_parser().parse_args(words)
        except SystemExit as exc:
            pytest.fail(f"docs/CONTROL.md: `fuzzy-hdc {shlex.join(words)}` refused ({exc.code})")
        if "--controller" in words:  # the closed-loop options are read as the CLI reads them
            assert _values(args)["pid.setpoint"] == args.setpoint
