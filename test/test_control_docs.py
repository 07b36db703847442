"""docs/CONTROL.md's parameter table of hdc_position_controller matches its declarations."""

from __future__ import annotations

from pathlib import Path

from fuzzy_hdc_ros.device.control_spec import controller_specs
from fuzzy_hdc_ros.device.spec import specs_table

DOC = Path(__file__).resolve().parents[1] / "docs" / "CONTROL.md"


def test_controller_parameter_table_is_current():
    text = DOC.read_text()
    for row in specs_table(controller_specs()).splitlines():
        assert row in text, f"docs/CONTROL.md lacks or differs in: {row}"
