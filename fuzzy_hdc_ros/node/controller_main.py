"""Entry point of ``hdc_position_controller``:
``hdc_position_controller [--ros-args -p kp:=40.0 -r __ns:=/cyl ...]``.

SIGINT and SIGTERM stop it (exit 0; the last U it published stays with the device until the
device's ``command_timeout``); an invalid start configuration exits 2 with the reason.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence


def run(args: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Run the controller until SIGINT/SIGTERM (or ``stop``); returns the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
    from fuzzy_hdc_ros.node.executors import make_executor, signals_set, spin_until_stopped

    stop = stop or threading.Event()
    with signals_set(stop):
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
            spin_until_stopped(executor, stop, ctx)
        finally:
            if node is not None:
                node.destroy_node()
            ctx.try_shutdown()
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_position_controller``."""
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
