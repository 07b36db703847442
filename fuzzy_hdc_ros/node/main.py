"""Entry point of ``hdc_node``: ``hdc_node [--ros-args -p name:=value --params-file F -r ...]``.

SIGINT and SIGTERM stop the executor, finalize the bag and exit 0; an invalid start
configuration (a bad argument, params file, remap, parameter value, or a model that does
not run) prints one line ``hdc_node: error: <reason>`` and exits 2; an argument outside
``--ros-args`` (which rcl ignores) gets a one-line warning. The numba kernels are loaded
(those the node's model and solution use compiled, with a notice, when the JIT cache does
not hold them) once the arguments are accepted, so a bad argument fails at once, and once
the rclpy node exists, so that its DDS participant is discovered meanwhile (a participant
that appears after a subscriber's first announcements may otherwise wait for its next
one, seconds later, to match it). The start runs without garbage collections (see
:func:`_started`).
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager
from typing import Any

#: sys.setswitchinterval of the node process (s)
SWITCH_INTERVAL = 5e-4
PROG = "hdc_node"


@contextlib.contextmanager
def _stderr_held() -> Iterator[list[str]]:
    """Hold what is written to stderr (file descriptor 2, also by C libraries) inside the
    block; the list gets the text. rcl and rclpy log their own line before some errors:
    a start-up error is then our one line only."""
    got: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield got
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            got.append(tmp.read().decode(errors="replace"))


def one_line(exc: BaseException) -> str:
    """An exception as one line: rcl's ', at /path/file.c:NN' trail and newlines dropped."""
    text = " ".join(str(exc).split())
    for marker in (", at /", " at /"):
        if marker in text:
            text = text[: text.index(marker)]
    text = text.removeprefix("failed to initialize rcl: ")
    return text or type(exc).__name__


def _init(args: list[str], ctx: Any) -> str | None:
    """rclpy.init on ``ctx``; the error as one line, or None (rcl's own stderr lines are
    passed on when it succeeds)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    with _stderr_held() as held:
        try:
            rclpy.init(args=args, context=ctx, signal_handler_options=SignalHandlerOptions.NO)
            err = None
        except Exception as exc:  # RCLError: a bad argument, params file or remap
            err = one_line(exc)
    if err is None:
        sys.stderr.write(held[0])
    return err


#: a line writer (the compile notice's) -> the context the device is built in
Prepare = Callable[[Callable[[str], None]], AbstractContextManager[Any]]


def run(
    args: Sequence[str] | None = None,
    stop: threading.Event | None = None,
    prepare: Prepare | None = None,
    started: Callable[[], None] | None = None,
) -> int:
    """Run the node until SIGINT/SIGTERM (or ``stop``); returns the exit code. ``prepare``
    gives the context the device is built in, entered once the arguments are accepted and
    the rclpy node exists (``main``: the kernels are loaded, and compiled with a notice,
    written with the line writer it gets, where needed); ``started`` runs once it is built,
    before it spins."""
    from fuzzy_hdc_ros.node.executors import signals_set

    stop = stop or threading.Event()
    # the tick thread, the executor and the recorder share the GIL: a thread that wants it
    # gets it after at most this long (default 5 ms, five ticks at 1 kHz)
    sys.setswitchinterval(SWITCH_INTERVAL)
    with signals_set(stop):
        return _run(args, stop, prepare, started)


def _run(
    args: Sequence[str] | None,
    stop: threading.Event,
    prepare: Prepare | None,
    started: Callable[[], None] | None,
) -> int:
    import rclpy

    ctx = rclpy.Context()
    node = None
    try:
        argv = list(sys.argv if args is None else args)
        err = _init(argv, ctx)
        if err is not None:
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return 2
        _warn_outside_ros_args(argv)
        from fuzzy_hdc_ros.node.executors import make_executor, spin_until_stopped
        from fuzzy_hdc_ros.node.node import HdcNode
        from fuzzy_hdc_ros.offline.warmup import stderr_writer

        # after the arguments are checked: a bad argument fails before numba loads
        with stderr_writer() as notice, _stderr_held() as held:  # rclpy logs its own
            # line before some errors; the compile notice is not held
            build = (lambda: prepare(notice)) if prepare is not None else None
            try:
                node, err = HdcNode(context=ctx, prepare=build), None
            except Exception as exc:  # a parameter, QoS override or model that cannot start
                err = one_line(exc)
        if err is not None:
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return 2
        sys.stderr.write(held[0])  # the warnings of a start that works
        _warn_unmatched_params_files(node, list(sys.argv if args is None else args))
        executor = make_executor(str(node.get_parameter("executor").value), ctx)
        executor.add_node(node)
        _log_start(node)
        if started is not None:
            started()
        spin_until_stopped(executor, stop, ctx)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        ctx.try_shutdown()
    return 0


def _warn_outside_ros_args(argv: list[str]) -> None:
    """rcl reads ROS arguments only after ``--ros-args``; anything else is ignored: say so."""
    from rclpy.utilities import remove_ros_args

    ignored = remove_ros_args(argv)[1:]
    if ignored:
        shown = " ".join(ignored)
        print(
            f"{PROG}: warning: ignored argument(s) outside --ros-args: {shown} (ROS "
            f"arguments follow --ros-args: {PROG} --ros-args {shown})",
            file=sys.stderr,
            flush=True,
        )


def _warn_unmatched_params_files(node: Any, argv: list[str]) -> None:
    """A params file none of whose entries applies to this node is ignored by rcl: say so."""
    from fuzzy_hdc_ros.device.params_file import params_files, unmatched

    fqn = node.get_fully_qualified_name()
    for path in params_files(argv):
        keys = unmatched(path, fqn)
        if keys is not None:
            node.get_logger().warn(
                f"params file {path} has no entry for {fqn} (its keys: {', '.join(keys)}); "
                "it is ignored: key it '/**:' to apply to every node"
            )


def _log_start(node: Any) -> None:
    log = node.get_logger()
    if node.device is None:
        log.info("lifecycle node: unconfigured (configure, then activate, to run)")
        return
    cfg = node.device.cfg
    what = (
        f"choice {cfg.rule.name}"
        if str(cfg.values.get("solution", "gh")) == "gh"
        else _attainable(node.device.stepper)
    )
    step = "extension_dt" if cfg.extension else "dt"
    log.info(
        f"{cfg.model.name}: K={cfg.k}, {1 / cfg.period:g} Hz ticks of "
        f"{cfg.substeps} x {step}={cfg.dt:g} s, {what}"
    )
    cap = node.device.capacity
    if cap is not None:
        (log.info if cap.real_time else log.warn)(cap.advice())


def _attainable(stepper: Any) -> str:
    """The attainable set's design in a few words (the start log)."""
    live = stepper.live
    more = f", up to {stepper.design.size + live.budget} with the live refinement" if live else ""
    return f"the attainable set ({stepper.design.size} samples{more})"


def _started() -> None:
    """The node is up: what the start allocated (numba's and rclpy's objects, most of the
    heap) moves to the permanent generation, which later collections skip (a full one would
    otherwise walk it while holding the GIL the tick thread needs), and collections resume.
    They are off until here (``main``): the start would run a few hundred of them over its
    growing heap. The few cycles it leaves (garbage of the imports) are kept, once."""
    gc.freeze()
    gc.enable()


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hdc_node``."""
    gc.disable()  # until _started (compiling, in prepare, turns collections on meanwhile)
    from fuzzy_hdc_ros.offline.warmup import prepare  # AMENT_PREFIX_PATH, first-start notice
    from fuzzy_hdc_ros.resources import default_ament_prefix

    default_ament_prefix()
    return run(args, prepare=lambda log: prepare(PROG, log, interrupt_code=0), started=_started)


if __name__ == "__main__":
    sys.exit(main())
