"""What numba's import is spared (:func:`~fuzzy_hdc_ros.solver.numba_internals.quiet_imports`):
scipy unless it is imported already, coverage unless it is imported already or this process
is measured by coverage (the processes themselves: test/integration/test_first_start.py)."""

from __future__ import annotations

import types

from fuzzy_hdc_ros.solver.numba_internals import COVERAGE_ENV, quiet_imports


def test_scipy_and_coverage_are_hidden_in_a_fresh_process():
    assert quiet_imports({}, {}) == ("scipy", "coverage")


def test_what_is_imported_already_is_not_hidden():
    mod = types.ModuleType("m")
    assert quiet_imports({"scipy": mod}, {}) == ("coverage",)
    assert quiet_imports({"coverage": mod}, {}) == ("scipy",)
    assert quiet_imports({"scipy": mod, "coverage": mod}, {}) == ()


def test_a_process_that_coverage_measures_keeps_numbas_coverage_plugin():
    for key in COVERAGE_ENV:
        assert quiet_imports({}, {key: "/some/.coveragerc"}) == ("scipy",)
        assert quiet_imports({}, {key: ""}) == ("scipy", "coverage")  # set but empty: unset
