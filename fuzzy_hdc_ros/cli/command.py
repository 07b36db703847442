"""``fuzzy-hdc command PROFILE``: publish a valve-voltage profile like ``ros2 topic pub``.

PROFILE is one of ``const:X``, ``step:T,AFTER[,BEFORE]``, ``sine:AMP,FREQ[,OFFSET]``,
``square:AMP,FREQ[,OFFSET]``, ``chirp:AMP,F0,F1,T[,OFFSET]`` (Hz, s), evaluated at the time
since the first message. ``--rate`` messages per second until ``--duration`` s or
``--times`` messages (default: until SIGINT/SIGTERM, exit 0). ``--wait-matching`` waits
for a subscriber first (as ``ros2 topic pub -w 1``). ``--ros-args`` apply to the publishing
node (``-r valve_voltage:=/cyl/valve_voltage``, ``-r __ns:=/cyl``, ``--params-file``); with
``-p use_sim_time:=true`` the profile time, the rate and ``--duration`` follow ROS time from
``/clock`` (e.g. the node's ``publish_clock``), and publishing starts at the first ``/clock``.
"""

from __future__ import annotations

import argparse
import math

from fuzzy_hdc_ros.errors import FuzzyHdcError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "profile",
        help="U profile: const:X, step:T,AFTER[,BEFORE], sine:AMP,FREQ[,OFFSET], "
        "square:AMP,FREQ[,OFFSET], chirp:AMP,F0,F1,T[,OFFSET] (Hz, s; fuzzy-hdc help profiles)",
    )
    parser.add_argument(
        "-t",
        "--topic",
        default="valve_voltage",
        help="topic (std_msgs/msg/Float64; default valve_voltage)",
    )
    parser.add_argument(
        "-r", "--rate", type=float, default=50.0, help="messages per second (default 50)"
    )
    stop = parser.add_mutually_exclusive_group()
    stop.add_argument("-d", "--duration", type=float, help="stop after this many seconds")
    stop.add_argument("--times", type=int, help="stop after this many messages")
    stop.add_argument("-1", "--once", action="store_true", help="publish one message")
    parser.add_argument(
        "-w",
        "--wait-matching",
        type=int,
        default=0,
        metavar="N",
        help="wait for N matching subscribers before publishing (default 0)",
    )
    parser.add_argument(
        "--wait-timeout",
        type=float,
        default=30.0,
        help="give up waiting for subscribers after this many s (default 30)",
    )
    parser.add_argument(
        "--final",
        type=float,
        default=None,
        metavar="U",
        help="publish this value once at the end (e.g. 0 to stop the piston)",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="do not echo the values")
    from fuzzy_hdc_ros.cli.ros_graph import add_ros_args_option

    add_ros_args_option(parser)


#: bounds of --rate (messages per second) and of the waits (s)
MIN_RATE, MAX_RATE = 1e-3, 1e5


def _check(args: argparse.Namespace) -> None:
    """Every number finite and within its bounds, the topic a valid ROS name."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    from fuzzy_hdc_ros.errors import InvalidInputError

    if not (math.isfinite(args.rate) and MIN_RATE <= args.rate <= MAX_RATE):
        raise InvalidInputError(f"--rate must be in [{MIN_RATE:g}, {MAX_RATE:g}], got {args.rate}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= 0):
        raise InvalidInputError(f"--duration must be a finite number >= 0, got {args.duration}")
    if not (math.isfinite(args.wait_timeout) and args.wait_timeout >= 0):
        raise InvalidInputError(
            f"--wait-timeout must be a finite number >= 0, got {args.wait_timeout}"
        )
    if args.final is not None and not math.isfinite(args.final):
        raise InvalidInputError(f"--final must be a finite number, got {args.final}")
    if args.times is not None and args.times < 1:
        raise InvalidInputError("--times must be >= 1")
    if args.wait_matching < 0:
        raise InvalidInputError("--wait-matching must be >= 0")
    try:
        validate_topic_name(args.topic)
    except InvalidTopicNameException as exc:
        reason = str(exc).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
        raise InvalidInputError(f"invalid topic name {args.topic!r}: {reason}") from None


class NoSubscriberError(FuzzyHdcError):
    """No matching subscriber (or no /clock) within ``--wait-timeout``: one line, exit 2."""


#: how often the wait for subscribers looks at the graph (s)
MATCH_POLL = 0.005


def run(args: argparse.Namespace) -> int:
    """Publish until done or SIGINT/SIGTERM; 0 on success. No subscriber within
    ``--wait-timeout``: :class:`NoSubscriberError`.

    The profile is evaluated once before the wait (its first call loads the compiled
    signal), so that the first message leaves as soon as the subscribers match, and the
    profile's clock starts with it. The publisher is reliable: a subscriber matched when a
    message is sent gets it. ``--duration`` counts wall time (ROS time with
    ``use_sim_time``); a publisher that falls behind its rate skips the missed slots.
    """
    import time

    from fuzzy_hdc_ros.solver.signals import parse

    signal_ = parse(args.profile)
    _check(args)
    limit = 1 if args.once else args.times
    first = signal_(0.0)

    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64

    from fuzzy_hdc_ros.cli.ros_graph import ros_context, stop_on_signals, use_sim_time

    def publish(t: float, u: float) -> None:
        pub.publish(Float64(data=u))
        if not args.quiet:
            print(f"t={t:.4f} {pub.topic_name} {u:.6g}", flush=True)

    with stop_on_signals() as stop, ros_context("fuzzy_hdc_command", args.ros_args) as (ctx, node):
        pub = node.create_publisher(Float64, args.topic, 10)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        ros_clock = node.get_clock() if use_sim_time(node) else None

        def now() -> float:
            """The profile's time base: steady wall time, or ROS time with use_sim_time."""
            if ros_clock is None:
                return time.monotonic()
            return ros_clock.now().nanoseconds / 1e9

        try:
            end = time.monotonic() + args.wait_timeout
            while pub.get_subscription_count() < args.wait_matching or (
                ros_clock is not None and ros_clock.now().nanoseconds == 0
            ):
                if stop.is_set():
                    return 0
                if time.monotonic() > end:
                    what = (
                        f"no subscriber on {pub.topic_name}"
                        if pub.get_subscription_count() < args.wait_matching
                        else "no /clock message (use_sim_time)"
                    )
                    raise NoSubscriberError(f"{what} after {args.wait_timeout:g} s")
                executor.spin_once(timeout_sec=MATCH_POLL)
            period = 1.0 / args.rate
            t0 = now()
            publish(0.0, first)
            n = sent = 1  # the next schedule slot, the messages sent
            while not stop.is_set() and ctx.ok() and (limit is None or sent < limit):
                due = t0 + n * period
                wait = due - now()
                if wait > 0:
                    # with sim time a /clock message ends the spin early, so the wait follows it
                    executor.spin_once(timeout_sec=min(wait, 0.05))
                    continue
                elapsed = now() - t0
                if args.duration is not None and elapsed > args.duration:
                    break
                t = n * period
                publish(t, signal_(t))
                sent += 1
                # behind the schedule: skip the slots already past instead of bursting
                n = max(n + 1, int(elapsed / period) + 1)
            if args.final is not None:
                pub.publish(Float64(data=float(args.final)))
            pub.wait_for_all_acked(Duration(seconds=1.0))  # let the last messages leave
        finally:
            executor.shutdown(timeout_sec=0.5)
    return 0
