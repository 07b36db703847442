"""``hdc_multi --count N``: N cylinders in one process, each ``HdcNode`` in its own namespace.

``hdc_multi --count 4 [--prefix /cyl] [--ticks per-node|shared] [--record-dir DIR]
[--controller-node] [--ros-args -p name:=value --params-file F ...]`` starts the nodes
``/cyl1/fuzzy_hdc`` .. ``/cyl4/fuzzy_hdc`` (every ``--ros-args`` parameter applies to all;
a params file needs the key ``/**/fuzzy_hdc`` or ``/**`` to reach namespaced nodes) on one
executor. Their diagnostics are named by the fully qualified node names. Ticks run in one
thread per node (``per-node``, default: the kernel releases the GIL, so two cores run two
kernels at once) or in one thread for all (``shared``), at SCHED_FIFO priority
``thread_priority`` (the shared thread: the highest of its nodes'). ``--record-dir``
records instance i to ``DIR/cyl<i>.mcap``; ``--controller-node`` adds an
``hdc_position_controller`` to each namespace. Do not remap ``__ns``: the namespaces are
the instances. SIGINT/SIGTERM stop it (exit 0); an invalid configuration exits 2 with the
reason.
"""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: the ``--ticks`` choices
TICKS = ("per-node", "shared")


def namespaces(count: int, prefix: str = "/cyl") -> list[str]:
    """``/cyl1`` .. ``/cyl<count>`` (numbered from 1, as ``launch/multi_hdc.launch.py``)."""
    prefix = "/" + prefix.strip("/")
    return [f"{prefix}{i}" for i in range(1, count + 1)]


class Instances:
    """``count`` HdcNodes (and optionally controllers) in ``ctx``; :meth:`close` stops
    them. Raises InvalidInputError (after closing what was built) for a bad configuration."""

    def __init__(
        self,
        ctx: Any,
        count: int,
        prefix: str = "/cyl",
        ticks: str = "per-node",
        record_dir: str | None = None,
        controller_node: bool = False,
        overrides: Sequence[Any] = (),
    ) -> None:
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.errors import InvalidInputError
        from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
        from fuzzy_hdc_ros.node.node import HdcNode

        if not (isinstance(count, int) and count >= 1):
            raise InvalidInputError(f"--count must be an integer >= 1, got {count!r}")
        if ticks not in TICKS:
            raise InvalidInputError(f"--ticks must be one of {', '.join(TICKS)}, got {ticks!r}")
        self.nodes: list[Any] = []
        self.controllers: list[Any] = []
        self._shared: Any = None
        try:
            for ns in namespaces(count, prefix):
                over = list(overrides)
                if record_dir:
                    path = Path(record_dir) / f"{ns.strip('/').replace('/', '_')}.mcap"
                    over.append(Parameter("record_path", value=str(path)))
                self.nodes.append(
                    HdcNode(
                        context=ctx,
                        namespace=ns,
                        tick_thread=ticks == "per-node",
                        parameter_overrides=over,
                    )
                )
                if controller_node:
                    self.controllers.append(PositionControllerNode(context=ctx, namespace=ns))
        except Exception:
            self.close()
            raise
        if ticks == "shared":  # one thread for every device, at their highest priority
            from fuzzy_hdc_ros.node.ticks import TickThread

            priority = max(int(n.device.cfg.values["thread_priority"]) for n in self.nodes)
            self._shared = TickThread([n.runtime.ticked() for n in self.nodes], priority)
            for n in self.nodes:
                n.runtime.tick_scheduling = self._shared.scheduling

    @property
    def all_nodes(self) -> list[Any]:
        return [*self.nodes, *self.controllers]

    def close(self) -> None:
        """Stop the ticks, finalize the bags, destroy the nodes (idempotent)."""
        if self._shared is not None:
            self._shared.stop()
            self._shared = None
        for n in self.nodes:
            n.close()
        for n in self.all_nodes:
            n.destroy_node()
        self.nodes, self.controllers = [], []


def parse_args(argv: Sequence[str]) -> tuple[argparse.Namespace, list[str]]:
    """Our options (before ``--ros-args``) and the ROS arguments."""
    argv = list(argv)
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    p = argparse.ArgumentParser(prog="hdc_multi", description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=2, help="number of cylinders (2)")
    p.add_argument("--prefix", default="/cyl", help="namespace prefix: /cyl1, /cyl2, ...")
    p.add_argument("--ticks", choices=TICKS, default="per-node", help="tick threads")
    p.add_argument("--record-dir", help="record instance i to DIR/cyl<i>.mcap")
    p.add_argument(
        "--controller-node",
        action="store_true",
        help="also start an hdc_position_controller in each namespace",
    )
    return p.parse_args(argv[1:cut]), argv[cut:]


def run(args: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Run until SIGINT/SIGTERM (or ``stop``); the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.node.executors import make_executor, signals_set, spin_until_stopped
    from fuzzy_hdc_ros.node.main import SWITCH_INTERVAL

    argv = list(sys.argv if args is None else args)
    opts, ros_args = parse_args(argv)
    stop = stop or threading.Event()
    sys.setswitchinterval(SWITCH_INTERVAL)
    with signals_set(stop):
        ctx = rclpy.Context()
        rclpy.init(
            args=argv[:1] + ros_args, context=ctx, signal_handler_options=SignalHandlerOptions.NO
        )
        inst = None
        try:
            try:
                if opts.record_dir:
                    Path(opts.record_dir).mkdir(parents=True, exist_ok=True)
                inst = Instances(
                    ctx, opts.count, opts.prefix, opts.ticks, opts.record_dir, opts.controller_node
                )
            except (FuzzyHdcError, ValueError, OSError) as exc:
                print(f"hdc_multi: error: {exc}", file=sys.stderr)
                return 2
            first = inst.nodes[0]
            executor = make_executor(str(first.get_parameter("executor").value), ctx)
            for n in inst.all_nodes:
                executor.add_node(n)
            cfg = first.device.cfg
            first.get_logger().info(
                f"{opts.count} x {cfg.model.name}: K={cfg.k}, {1 / cfg.period:g} Hz, "
                f"ticks {opts.ticks}, namespaces {', '.join(namespaces(opts.count, opts.prefix))}"
            )
            spin_until_stopped(executor, stop, ctx)
        finally:
            if inst is not None:
                inst.close()
            ctx.try_shutdown()
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_multi``."""
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
