"""The test kit: a pytest plugin (``fuzzy_hdc``, :mod:`.plugin`: the ``hdc_device``
fixture) that runs the virtual cylinder lock-stepped with the user's own rclpy nodes
(:mod:`.lockstep`, :mod:`.hdc_device`), the bands a test reads (:mod:`.bands`) and
assertions on them (:mod:`.asserts`); docs/TESTING.md has the guide. ``graph`` holds the
rclpy graph utilities of the project's own tests (fresh contexts on random domains, bounded
waits, matching, teardown).

Importing this package imports numpy, not rclpy (rclpy is imported when a device starts).
"""

from fuzzy_hdc_ros.testing.asserts import (
    assert_contains,
    assert_settles,
    assert_width_below,
    assert_within,
    settling_time,
)
from fuzzy_hdc_ros.testing.bands import Band, History

__all__ = [
    "Band",
    "History",
    "assert_contains",
    "assert_settles",
    "assert_width_below",
    "assert_within",
    "settling_time",
]
