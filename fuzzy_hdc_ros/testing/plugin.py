"""The pytest plugin ``fuzzy_hdc`` (entry point ``pytest11``: installing the package makes
its fixtures available): the fixture :func:`hdc_device`.

Nothing here imports rclpy until a test asks for the fixture.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from fuzzy_hdc_ros.testing.hdc_device import HdcDevice


@pytest.fixture
def hdc_device(request: pytest.FixtureRequest) -> Iterator[Callable[..., HdcDevice]]:
    """``hdc_device(params_file=None, **parameters)`` starts a virtual cylinder in this
    process, in a namespace of this test's own (``dev.namespace``), on sim time, and
    returns it (:class:`~fuzzy_hdc_ros.testing.hdc_device.HdcDevice`)::

        def test_controller_settles(hdc_device):
            dev = hdc_device(params_file="config/hdc_uncertain.yaml", rate_hz=1000.0)
            dev.add_node(MyController(namespace=dev.namespace))
            dev.advance(2.0)
            assert abs(dev.state("position").core() - 0.15) < 0.002

    ``params_file``: a path, or a file of this package such as ``config/hdc.yaml``;
    ``parameters``: device parameters by name. The devices of one test share one graph and
    one sim time (``advance`` on any of them steps them all). At the end of the test, also a
    failed one, every device, every added node, the executor and rclpy's default context
    are shut down and the bags finalized.
    """
    from fuzzy_hdc_ros.resources import default_ament_prefix

    default_ament_prefix()  # a venv install: rmw and message definitions under sys.prefix
    from fuzzy_hdc_ros.testing.hdc_device import HdcDevice
    from fuzzy_hdc_ros.testing.lockstep import World

    worlds: list[World] = []
    test_dir = Path(str(request.path)).parent

    def start(params_file: str | Path | None = None, **parameters: Any) -> HdcDevice:
        if not worlds:
            worlds.append(World(request.node.name))
        return HdcDevice(worlds[0], params_file, parameters, test_dir=test_dir)

    try:
        yield start
    finally:
        for w in worlds:
            w.close()
