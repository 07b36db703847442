"""The test kit's plugin is found both ways users name it: installed (entry point
``pytest11`` ``fuzzy_hdc``) and as ``pytest -p fuzzy_hdc_ros.testing``."""

from __future__ import annotations

import importlib.metadata

pytest_plugins = ["pytester"]

TEST = "def test_it(hdc_device):\n    assert callable(hdc_device)\n"


def test_the_entry_point_names_the_plugin_module():
    (ep,) = [e for e in importlib.metadata.entry_points(group="pytest11") if e.name == "fuzzy_hdc"]
    assert ep.value == "fuzzy_hdc_ros.testing.plugin"


def test_the_fixture_comes_from_the_plugin_module_and_from_the_package(pytester, monkeypatch):
    """Each of the two module names gives ``hdc_device``; without either there is none
    (autoload off, so that other installed plugins stay out of the inner runs)."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    pytester.makepyfile(test_it=TEST)
    for plugin in ("fuzzy_hdc_ros.testing.plugin", "fuzzy_hdc_ros.testing"):
        pytester.runpytest_subprocess("-p", plugin).assert_outcomes(passed=1)
    pytester.runpytest_subprocess().assert_outcomes(errors=1)
