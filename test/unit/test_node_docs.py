"""docs/NODE.md's parameter table matches the declarations (name, default, applies), and
docs/INTERFACE.md's QoS table the profiles of node/qos.py."""

from __future__ import annotations

import re
from pathlib import Path

from fuzzy_hdc_ros.device.spec import all_specs, markdown_table
from fuzzy_hdc_ros.models import registry

DOC = Path(__file__).resolve().parents[2] / "docs" / "NODE.md"


def _rows(text: str) -> dict[str, tuple[str, str]]:
    out = {}
    for line in text.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if len(cells) == 5 and cells[0].startswith("`"):
            out[cells[0]] = (cells[1], cells[3])
    return out


def test_parameter_table_is_current():
    want = _rows(markdown_table(registry.get("dry_friction")))
    have = _rows(DOC.read_text())
    assert len(want) == len(all_specs(registry.get("dry_friction")))  # no row lost
    for name, (default, applies) in want.items():
        assert name in have, f"{name} missing in docs/NODE.md"
        if name != "`model`":
            assert have[name] == (default, applies), name


def test_the_qos_table_of_the_interface_is_current():
    from fuzzy_hdc_ros.node.qos import markdown_table as qos_table

    doc = (DOC.parent / "INTERFACE.md").read_text()
    assert qos_table(registry.get("hdc")) in doc
