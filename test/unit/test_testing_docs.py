"""docs/TESTING.md stays the test kit's reference: its example is the example package's
test file, and it names every public name of fuzzy_hdc_ros.testing and of the device."""

from __future__ import annotations

import re
from pathlib import Path

import fuzzy_hdc_ros.testing as kit
from fuzzy_hdc_ros.testing.hdc_device import HdcDevice

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "TESTING.md").read_text()


def test_the_example_in_the_doc_is_the_example_packages_test():
    block = re.search(r"```python\n(.*?)```", DOC, re.S).group(1)
    assert block == (ROOT / "examples/hdc_p_controller/test/test_controller.py").read_text()


def test_the_doc_names_every_public_name_of_the_kit():
    public = [n for n in vars(HdcDevice) if not n.startswith("_")]
    calls = {"sync", "next_due_ns", "tick", "close"}  # the graph's calls, not the test's
    missing = [f"dev.{n}" for n in public if n not in calls and f"dev.{n}" not in DOC]
    missing += [n for n in kit.__all__ if n not in DOC]
    assert not missing, missing


def test_the_plugin_is_registered_for_pytest():
    setup = (ROOT / "setup.py").read_text()
    assert '"pytest11": ["fuzzy_hdc = fuzzy_hdc_ros.testing.plugin"]' in setup
