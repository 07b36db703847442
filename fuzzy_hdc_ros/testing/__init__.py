"""The test kit: a pytest plugin (``fuzzy_hdc``, :mod:`.plugin`: the ``hdc_device``
fixture) that runs the virtual cylinder lock-stepped with the user's own rclpy nodes
(:mod:`.lockstep`, :mod:`.hdc_device`), the bands a test reads (:mod:`.bands`) and
assertions on them (:mod:`.asserts`); docs/TESTING.md has the guide. ``graph`` holds the
rclpy graph utilities of the project's own tests (fresh contexts on random domains, bounded
waits, matching, teardown).

pytest loads the plugin in every session of an environment with this package installed, so
importing this package imports nothing: the names below load on first use
(``from fuzzy_hdc_ros.testing import assert_within``), rclpy when a device starts.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> its module
_WHERE = {
    "Band": "bands",
    "History": "bands",
    "assert_contains": "asserts",
    "assert_settles": "asserts",
    "assert_width_below": "asserts",
    "assert_within": "asserts",
    "hdc_device": "plugin",  # so that ``pytest -p fuzzy_hdc_ros.testing`` finds the fixture
    "settling_time": "asserts",
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
