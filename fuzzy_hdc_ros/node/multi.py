"""``hdc_multi --count N``: N cylinders, each ``HdcNode`` in its own namespace, over one
process per core.

``hdc_multi --count 4 [--processes auto|P] [--prefix /cyl] [--ticks per-node|shared]
[--record-dir DIR] [--controller-node] [--ros-args -p name:=value --params-file F ...]``
starts the nodes ``/cyl1/fuzzy_hdc`` .. ``/cyl4/fuzzy_hdc`` (every ``--ros-args`` parameter
applies to all; a params file needs the key ``/**/fuzzy_hdc`` or ``/**`` to reach namespaced
nodes). ``--processes``: the cylinders split over P processes, contiguous shares, the first
in this process and the others in child processes that stop with it (:mod:`.shards`);
``auto`` (default) is one per usable core, at most one per cylinder; ``1`` keeps them all in
this process. The nodes of a process share one executor. Their diagnostics are named by the
fully qualified node names. Ticks run in one thread per node (``per-node``, default: the
kernel releases the GIL, so two cores run two kernels at once) or in one thread for all the
nodes of a process (``shared``), at SCHED_FIFO priority ``thread_priority`` (the shared
thread: the highest of its nodes'). ``--record-dir`` records instance i to
``DIR/cyl<i>.mcap``; ``--controller-node`` adds an ``hdc_position_controller`` to each
namespace. Do not remap ``__ns``: the namespaces are the instances. SIGINT/SIGTERM stop it
(exit 0); an invalid configuration exits 2 with the reason; a child process that ends on its
own stops the others, with its exit code.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: the ``--ticks`` choices
TICKS = ("per-node", "shared")


def namespaces(count: int, prefix: str = "/cyl", first: int = 1) -> list[str]:
    """``/cyl<first>`` .. ``/cyl<first + count - 1>`` (numbered from 1, as
    ``launch/multi_hdc.launch.py``)."""
    prefix = "/" + prefix.strip("/")
    return [f"{prefix}{i}" for i in range(first, first + count)]


def check_count(count: object) -> None:
    """``--count`` is an integer >= 1 (InvalidInputError otherwise)."""
    from fuzzy_hdc_ros.errors import InvalidInputError

    if not (isinstance(count, int) and count >= 1):
        raise InvalidInputError(f"--count must be an integer >= 1, got {count!r}")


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
        first: int = 1,
    ) -> None:
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.errors import InvalidInputError
        from fuzzy_hdc_ros.node.controller_node import PositionControllerNode
        from fuzzy_hdc_ros.node.node import HdcNode

        check_count(count)
        if ticks not in TICKS:
            raise InvalidInputError(f"--ticks must be one of {', '.join(TICKS)}, got {ticks!r}")
        self.nodes: list[Any] = []
        self.controllers: list[Any] = []
        self._shared: Any = None
        try:
            for ns in namespaces(count, prefix, first):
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
    from fuzzy_hdc_ros.arguments import OneLineParser

    p = OneLineParser(prog="hdc_multi", description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=2, help="number of cylinders (2)")
    p.add_argument(
        "--processes",
        default="auto",
        help="processes to split them over: auto (one per usable core) or a number",
    )
    p.add_argument("--prefix", default="/cyl", help="namespace prefix: /cyl1, /cyl2, ...")
    p.add_argument("--ticks", choices=TICKS, default="per-node", help="tick threads")
    p.add_argument("--record-dir", help="record instance i to DIR/cyl<i>.mcap")
    p.add_argument(
        "--controller-node",
        action="store_true",
        help="also start an hdc_position_controller in each namespace",
    )
    p.add_argument("--first", type=int, default=1, help=argparse.SUPPRESS)  # a child's share
    p.add_argument("--parent", type=int, default=0, help=argparse.SUPPRESS)  # a child's parent
    return p.parse_args(argv[1:cut]), argv[cut:]


def run(args: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Run until SIGINT/SIGTERM (or ``stop``); the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.node import shards
    from fuzzy_hdc_ros.node.executors import make_executor, signals_set, spin_until_stopped
    from fuzzy_hdc_ros.node.main import SWITCH_INTERVAL

    argv = list(sys.argv if args is None else args)
    opts, ros_args = parse_args(argv)
    if opts.parent:
        shards.die_with_parent(opts.parent)
    stop = stop or threading.Event()
    sys.setswitchinterval(SWITCH_INTERVAL)
    with signals_set(stop):
        ctx = rclpy.Context()
        rclpy.init(
            args=argv[:1] + ros_args, context=ctx, signal_handler_options=SignalHandlerOptions.NO
        )
        inst = children = None
        try:
            try:
                check_count(opts.count)
                share = shards.split(opts.count, shards.process_count(opts.processes, opts.count))
                if opts.record_dir:
                    Path(opts.record_dir).mkdir(parents=True, exist_ok=True)
                first, n = opts.first, share[0][1]
                inst = Instances(ctx, n, opts.prefix, opts.ticks, opts.record_dir,
                                 opts.controller_node, first=first)  # fmt: skip
            except (FuzzyHdcError, ValueError, OSError) as exc:
                print(f"hdc_multi: error: {exc}", file=sys.stderr)
                return 2
            lead = inst.nodes[0]
            executor = make_executor(str(lead.get_parameter("executor").value), ctx)
            for node in inst.all_nodes:
                executor.add_node(node)
            own = argv[1 : len(argv) - len(ros_args)]
            children = shards.Children(
                [shards.child_command(own, ros_args, f, k, os.getpid()) for f, k in share[1:]],
                stop,
            )
            cfg = lead.device.cfg
            lead.get_logger().info(
                f"{n} x {cfg.model.name}: K={cfg.k}, {1 / cfg.period:g} Hz, ticks {opts.ticks}, "
                f"namespaces {', '.join(namespaces(n, opts.prefix, first))}"
                + (f"; {len(share) - 1} more process(es) for the others" if share[1:] else "")
            )
            spin_until_stopped(executor, stop, ctx)
        finally:
            if children is not None:
                children.stop()
            if inst is not None:
                inst.close()
            ctx.try_shutdown()
        failed = children.failed() if children is not None else None
        if failed is not None:
            f, k = share[1 + failed[0]]
            names = ", ".join(namespaces(k, opts.prefix, f))
            print(f"hdc_multi: error: the process of {names} exited with code {failed[1]}",
                  file=sys.stderr)  # fmt: skip
            return failed[1] if failed[1] > 0 else 1
        return 0


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_multi``."""
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
