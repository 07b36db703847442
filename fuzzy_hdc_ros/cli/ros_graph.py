"""rclpy helpers shared by ``record``, ``play`` and ``command``: ``--ros-args``, a private
context, signal handling and the QoS offered on playback."""

from __future__ import annotations

import argparse
import os
import random
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.qos import QosProfile

ROS_ARGS, END_ROS_ARGS = "--ros-args", "--"


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(own arguments, ROS arguments)`` by rcl's rule: ``--ros-args`` opens ROS arguments,
    ``--`` or the end of the line closes them, and there may be several such blocks (the
    markers are dropped)."""
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for arg in argv:
        if arg == ROS_ARGS:
            inside = True
        elif inside and arg == END_ROS_ARGS:
            inside = False
        else:
            (ros if inside else own).append(arg)
    return own, ros


def add_ros_args_option(parser: argparse.ArgumentParser) -> None:
    """Declare ``--ros-args`` (for the help, and as the mark of a command that takes them;
    ``fuzzy-hdc`` splits them off before parsing, :func:`split_ros_args`)."""
    parser.add_argument(
        ROS_ARGS,
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=[],
        metavar="ARG",
        help="ROS arguments as for ros2 run, up to -- or the end: -r OLD:=NEW (remap, also "
        "__node:= and __ns:=), -p NAME:=VALUE (e.g. use_sim_time:=true), --params-file FILE, "
        "--log-level LEVEL",
    )


@contextmanager
def _stderr_held() -> Iterator[list[bytes]]:
    """Hold what C code writes to stderr (fd 2) during the block; afterwards the yielded list
    holds those bytes, for the caller to replay or drop (rcl logs a parse error besides
    raising it)."""
    sys.stderr.flush()
    out: list[bytes] = []
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            out.append(held.read(1 << 20))


def _init_error(exc: BaseException) -> str:
    """A one-line reason for an rclpy.init / node creation failure caused by ``--ros-args``."""
    name = type(exc).__name__
    text = (str(exc).splitlines() or [name])[0]
    if name == "UnknownROSArgsError":
        return "unknown ROS arguments " + text.strip("[]").replace("'", "")
    text = text.removeprefix("failed to initialize rcl: ").split(". Error:")[0]
    return text[:1].lower() + text[1:]


@contextmanager
def ros_context(
    node_name: str, ros_args: Sequence[str] = (), *, unique: bool = True
) -> Iterator[tuple[Any, Any]]:
    """``(context, node)`` on a fresh rclpy context; shut down on exit.

    ``ros_args`` (without the ``--ros-args`` marker) go to ``rclpy.init`` as global arguments,
    so remaps, ``-p`` parameters (``use_sim_time``) and ``--params-file`` apply to the node, as
    they do with ``ros2 run``; bad ones raise InvalidInputError (one line). ``unique``: append
    a random suffix to the node name (``-r __node:=NAME`` still sets the name). rclpy's own
    SIGINT handler is disabled: callers use :func:`stop_on_signals`.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fuzzy_hdc_ros.errors import InvalidInputError

    ctx = rclpy.Context()
    domain = os.environ.get("ROS_DOMAIN_ID")
    kwargs: dict[str, Any] = {}
    if domain is not None and domain.isdigit():
        kwargs["domain_id"] = int(domain)
    args = ["fuzzy-hdc", ROS_ARGS, *ros_args] if ros_args else []
    name = f"{node_name}_{random.randrange(1 << 16):04x}" if unique else node_name
    failure: BaseException | None = None
    with _stderr_held() as held:
        try:
            rclpy.init(
                args=args, context=ctx, signal_handler_options=SignalHandlerOptions.NO, **kwargs
            )
            node = rclpy.create_node(name, context=ctx)
        except Exception as exc:  # rclpy raises RCLError, UnknownROSArgsError, ParameterException
            failure = exc
    if failure is not None:
        ctx.try_shutdown()
        raise InvalidInputError(f"--ros-args: {_init_error(failure)}") from None
    if held[0]:
        sys.stderr.write(held[0].decode(errors="replace"))
        sys.stderr.flush()
    try:
        yield ctx, node
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def use_sim_time(node: Any) -> bool:
    """The node's ``use_sim_time`` parameter (set with ``-p use_sim_time:=true`` or a params
    file)."""
    return bool(node.get_parameter("use_sim_time").value)


@contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """An Event set by SIGINT or SIGTERM while the block runs (previous handlers restored)."""
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def offered_qos(profile: QosProfile, default_depth: int = 10) -> Any:
    """The ``rclpy.qos.QoSProfile`` to offer when playing back a recorded profile (rosbag2:
    default history).

    Reliability and durability are kept (transient-local stays latched); history becomes
    keep-last with the recorded depth when it is known, else ``default_depth``; deadline,
    lifespan and liveliness stay at their defaults unless finite.
    """
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    from fuzzy_hdc_ros.bag.qos import is_infinite

    rel = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
    dura = {
        "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
        "volatile": DurabilityPolicy.VOLATILE,
    }
    keep_last = profile.history == "keep_last" and profile.depth > 0
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=profile.depth if keep_last else default_depth,
        reliability=rel.get(profile.reliability, ReliabilityPolicy.RELIABLE),
        durability=dura.get(profile.durability, DurabilityPolicy.VOLATILE),
    )
    if not is_infinite(profile.lifespan) and profile.lifespan != (0, 0):
        qos.lifespan = Duration(seconds=profile.lifespan[0], nanoseconds=profile.lifespan[1])
    if profile.liveliness == "manual_by_topic":
        qos.liveliness = LivelinessPolicy.MANUAL_BY_TOPIC
    return qos
