"""Shared test set-up: ROS discovery stays on this machine; the package imports from the tree;
every test is in one of the two lanes, marked by its directory (test/unit: ``unit``,
test/integration: ``integration``)."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LANES = ("unit", "integration")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# the first example of a property test may compile numba kernels (an empty JIT cache on a
# fresh machine): no per-example deadline
from hypothesis import settings  # noqa: E402

settings.register_profile("project", deadline=None)
settings.load_profile("project")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark each test with its lane; a test outside test/unit and test/integration is an
    error (the lane says what a test may do: test/unit/conftest.py). Files with a ``slow``
    test run first, each file's tests together and in order, so that ``make test``'s
    workers (one file each at a time) start on the long ones and end on short ones."""
    here = Path(__file__).parent
    stray = []
    for item in items:
        parts = item.path.relative_to(here).parts if item.path.is_relative_to(here) else ()
        lane = parts[0] if len(parts) > 1 else None
        if lane in LANES:
            item.add_marker(lane)
        else:
            stray.append(item.nodeid)
    if stray:
        raise pytest.UsageError(
            f"tests outside test/unit and test/integration: {', '.join(sorted(set(stray)))}"
        )
    long_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in long_files)  # stable: order kept within
