"""Entry point of ``hdc_position_controller``:
``hdc_position_controller [--ros-args -p kp:=40.0 -r __ns:=/cyl ...]``.

SIGINT and SIGTERM stop it (exit 0; the last U it published stays with the device until the
device's ``command_timeout``); an invalid start configuration exits 2 with the reason.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any


def run(args: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Run the controller until SIGINT/SIGTERM (or ``stop``); returns the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
    from fuzzy_hdc_ros.node.executors import make_executor

    stop = stop or threading.Event()
    old: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, lambda signum, frame: stop.set())
    ctx = rclpy.Context()
    rclpy.init(
        args=list(sys.argv if args is None else args),
        context=ctx,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node = None
    try:
        try:
            node = PositionControllerNode(context=ctx)
        except (FuzzyHdcError, ValueError) as exc:
            print(f"hdc_position_controller: error: {exc}", file=sys.stderr)
            return 2
        executor = make_executor(str(node.get_parameter("executor").value), ctx)
        executor.add_node(node)
        try:
            while not stop.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=1.0)
    finally:
        if node is not None:
            node.destroy_node()
        ctx.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    return 0


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_position_controller``."""
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
