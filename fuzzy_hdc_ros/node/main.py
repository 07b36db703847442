"""Entry point of ``hdc_node``: ``hdc_node [--ros-args -p name:=value --params-file F -r ...]``.

SIGINT and SIGTERM stop the executor, finalize the bag and exit 0; an invalid start
configuration logs the reason and exits 2.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

#: sys.setswitchinterval of the node process (s)
SWITCH_INTERVAL = 5e-4


def run(args: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Run the node until SIGINT/SIGTERM (or ``stop``); returns the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.node.executors import make_executor
    from fuzzy_hdc_ros.node.node import HdcNode

    stop = stop or threading.Event()
    # the tick thread, the executor and the recorder share the GIL: a thread that wants it
    # gets it after at most this long (default 5 ms, five ticks at 1 kHz)
    sys.setswitchinterval(SWITCH_INTERVAL)
    in_main = threading.current_thread() is threading.main_thread()
    old: dict[int, Any] = {}
    if in_main:
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, lambda signum, frame: stop.set())
    ctx = rclpy.Context()
    rclpy.init(
        args=list(sys.argv if args is None else args),
        context=ctx,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node = None
    code = 0
    try:
        try:
            node = HdcNode(context=ctx)
        except (FuzzyHdcError, ValueError) as exc:
            print(f"hdc_node: error: {exc}", file=sys.stderr)
            return 2
        executor = make_executor(str(node.get_parameter("executor").value), ctx)
        executor.add_node(node)
        cfg = node.device.cfg
        node.get_logger().info(
            f"{cfg.model.name}: K={cfg.k}, {1 / cfg.period:g} Hz ticks of "
            f"{cfg.substeps} x dt={cfg.dt:g} s, choice {cfg.rule.name}"
        )
        try:
            while not stop.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=1.0)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        ctx.try_shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    return code


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_node``."""
    from fuzzy_hdc_ros.offline.warmup import prepare  # AMENT_PREFIX_PATH, first-start notice

    prepare("hdc_node", bag=False, interrupt_code=0)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
