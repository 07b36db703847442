"""``fuzzy-hdc play BAG``: republish a bag's messages with their recorded timing.

BAG is a ``.mcap`` file or a bag directory. Publishers offer the recorded QoS (reliability and
durability; transient-local stays latched). Types that are not installed are skipped with a
warning. Topics are chosen as ``ros2 bag play`` chooses them: ``--topics`` and ``-e/--regex``
include (a regex must match the whole name), ``--exclude-topics`` and ``-x/--exclude-regex``
exclude, and ``--clock`` leaves out the bag's own ``/clock``.

The player node ``fuzzy_hdc_player`` (rename it with ``--ros-args -r __node:=NAME``) plays
on a bag clock that starts at the bag's first log time (plus ``--start-offset``) and runs at
``--rate``, from the moment the read-ahead queue (:mod:`.play_queue`, 1000 messages) is
filled: the first message goes out then, and every later one at its recorded distance.
``--clock [HZ]`` publishes that time on ``/clock`` (rosgraph_msgs/Clock, default 40 Hz,
best effort as rclcpp's ClockQoS), also while paused. Without a keyboard, playback is
controlled by the services rosbag2's player offers, as std_srvs types: ``~/pause``,
``~/resume``, ``~/toggle_paused`` (std_srvs/Empty), ``~/is_paused`` (std_srvs/Trigger:
success = paused) and ``~/play_next`` (std_srvs/Trigger: publishes the next message while
paused; message = its topic). ``-p/--start-paused`` starts paused. SIGINT/SIGTERM stop.
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.qos import QosProfile

#: rosbag2's default --clock frequency (Hz) and the highest we accept
DEFAULT_CLOCK_HZ, MAX_CLOCK_HZ = 40.0, 10_000.0
PLAYER_NODE = "fuzzy_hdc_player"
#: sys.setswitchinterval while playing (s)
SWITCH_INTERVAL = 5e-4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``play`` (names as in ``ros2 bag play``)."""
    from fuzzy_hdc_ros.cli.ros_graph import add_ros_args_option

    parser.add_argument(
        "bag_path", metavar="BAG", help="an MCAP bag: a .mcap file or a bag directory"
    )
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="playback rate factor")
    parser.add_argument(
        "--start-offset",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="start this many seconds into the bag",
    )
    parser.add_argument("-l", "--loop", action="store_true", help="play the bag in a loop")
    parser.add_argument(
        "--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics"
    )
    parser.add_argument(
        "-e",
        "--regex",
        default="",
        metavar="REGEX",
        help="play only topics whose whole name matches REGEX (besides --topics)",
    )
    parser.add_argument(
        "-x",
        "--exclude-regex",
        "--exclude",
        dest="exclude_regex",
        default="",
        metavar="REGEX",
        help="do not play topics whose whole name matches REGEX",
    )
    parser.add_argument(
        "--exclude-topics", nargs="+", default=[], metavar="TOPIC", help="do not play these"
    )
    parser.add_argument(
        "-m",
        "--remap",
        nargs="+",
        default=[],
        metavar="OLD:=NEW",
        help="rename topics, e.g. /position:=/replay/position (also: --ros-args -r OLD:=NEW)",
    )
    parser.add_argument(
        "-d",
        "--delay",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="wait this long after creating the publishers",
    )
    parser.add_argument(
        "--clock",
        type=float,
        nargs="?",
        const=DEFAULT_CLOCK_HZ,
        default=0.0,
        metavar="HZ",
        help=f"publish the bag time on /clock at HZ (default {DEFAULT_CLOCK_HZ:g}; put it "
        "after BAG); the bag's own /clock is not played",
    )
    parser.add_argument(
        "-p",
        "--start-paused",
        action="store_true",
        help="start paused; resume with ros2 service call /fuzzy_hdc_player/resume "
        "std_srvs/srv/Empty",
    )
    add_ros_args_option(parser)


def _parse_remaps(items: list[str]) -> dict[str, str]:
    from fuzzy_hdc_ros.errors import InvalidInputError

    out = {}
    for item in items:
        old, sep, new = item.partition(":=")
        if not sep or not old or not new:
            raise InvalidInputError(f"bad remap {item!r} (expected OLD:=NEW)")
        out[old] = new
    return out


def _regex(text: str, option: str) -> Any:
    import re

    from fuzzy_hdc_ros.errors import InvalidInputError

    if not text:
        return None
    try:
        return re.compile(text)
    except re.error as exc:
        raise InvalidInputError(f"{option}: bad regular expression {text!r} ({exc})") from None


def select_topics(
    names: list[str],
    *,
    topics: list[str] | None,
    regex: Any,
    exclude_topics: set[str],
    exclude_regex: Any,
) -> list[str]:
    """The topics to play, by rosbag2's rule (``allow_topic``): an excluded topic or a full
    match of ``exclude_regex`` is out; with ``topics`` or ``regex`` given, a topic must be
    listed or fully match ``regex``; otherwise every topic is in."""
    out = []
    for name in names:
        if name in exclude_topics or (exclude_regex and exclude_regex.fullmatch(name)):
            continue
        if topics is not None or regex is not None:
            listed = topics is not None and name in topics
            if not listed and not (regex is not None and regex.fullmatch(name)):
                continue
        out.append(name)
    return out


def _check(args: argparse.Namespace) -> None:
    from fuzzy_hdc_ros.errors import InvalidInputError

    if not (math.isfinite(args.rate) and args.rate > 0):
        raise InvalidInputError("--rate must be a positive number")
    for option, value in (("--start-offset", args.start_offset), ("--delay", args.delay)):
        if not (math.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{option} must be a finite number >= 0, got {value}")
    if not (math.isfinite(args.clock) and 0 <= args.clock <= MAX_CLOCK_HZ):  # 0: off
        raise InvalidInputError(f"--clock must be in (0, {MAX_CLOCK_HZ:g}] Hz, got {args.clock}")


def run(args: argparse.Namespace) -> int:
    """Play the bag (once, or until stopped with --loop); damaged chunks are skipped with a
    warning."""
    import sys

    _check(args)
    remaps = _parse_remaps(args.remap)
    regex = _regex(args.regex, "--regex")
    exclude_regex = _regex(args.exclude_regex, "--exclude-regex")

    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.cli.bag_output import print_unchecked, warnings_as_lines
    from fuzzy_hdc_ros.errors import InvalidInputError

    with warnings_as_lines(), BagReader(args.bag_path) as reader:
        if args.topics is not None:
            unknown = [t for t in args.topics if t not in reader.topics]
            if unknown:
                raise InvalidInputError(f"topic(s) not in bag: {', '.join(unknown)}")
        from fuzzy_hdc_ros.interface.topics import CLOCK

        excluded = set(args.exclude_topics) | ({CLOCK} if args.clock else set())
        names = select_topics(
            list(reader.topics),
            topics=args.topics,
            regex=regex,
            exclude_topics=excluded,
            exclude_regex=exclude_regex,
        )
        published = _play(args, reader, names, remaps)
        if published is not None:
            print(f"Published {published} messages", file=sys.stderr)
            print_unchecked(reader)
    return 0


def _playable(reader: Any, names: list[str]) -> list[str]:
    import sys

    from fuzzy_hdc_ros.bag import msgdefs

    out = []
    for name in names:
        info = reader.topics[name]
        if msgdefs.is_installed(info.type):
            out.append(name)
        else:
            print(f"warning: {name}: type {info.type} is not installed, skipped", file=sys.stderr)
    return out


def _services(node: Any, clock: Any, last: dict[str, str]) -> list[Any]:
    """rosbag2's player services on std_srvs types (see the module docstring)."""
    from std_srvs.srv import Empty, Trigger

    def call(action):
        def cb(request: Any, response: Any) -> Any:
            action()
            return response

        return cb

    def is_paused(request: Any, response: Any) -> Any:
        response.success = clock.paused
        response.message = "paused" if response.success else "playing"
        return response

    def play_next(request: Any, response: Any) -> Any:
        response.success = clock.play_next()
        response.message = last.get("topic", "") if response.success else "not paused, or at end"
        return response

    return [
        node.create_service(Empty, "~/pause", call(clock.pause)),
        node.create_service(Empty, "~/resume", call(clock.resume)),
        node.create_service(Empty, "~/toggle_paused", call(clock.toggle)),
        node.create_service(Trigger, "~/is_paused", is_paused),
        node.create_service(Trigger, "~/play_next", play_next),
    ]


def _clock_publisher(node: Any, clock: Any, hz: float) -> Any:
    """Publish the bag time on /clock at ``hz`` (a steady-time timer, as rosbag2's wall
    timer), best effort keep-last 1 (rclcpp's ClockQoS)."""
    from rclpy.clock import Clock as RclpyClock
    from rclpy.clock import ClockType
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from fuzzy_hdc_ros.interface import topics

    pub = node.create_publisher(
        Clock, topics.CLOCK, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    )

    def tick() -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(clock.now_ns(), 10**9)
        pub.publish(msg)

    tick()
    return node.create_timer(1.0 / hz, tick, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))


def _play(
    args: argparse.Namespace, reader: Any, names: list[str], remaps: dict[str, str]
) -> int | None:
    """Publish the bag's messages; returns how many (None when there was nothing to play)."""
    import sys
    import threading

    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor

    from fuzzy_hdc_ros.bag import msgdefs
    from fuzzy_hdc_ros.cli.play_clock import PlaybackClock
    from fuzzy_hdc_ros.cli.play_queue import END_OF_PASS, ReadAhead
    from fuzzy_hdc_ros.cli.ros_graph import offered_qos, ros_context, stop_on_signals

    playable = _playable(reader, names)
    if reader.start_ns is None or not playable:
        print("nothing to play", file=sys.stderr)
        return None
    start_ns = reader.start_ns + int(args.start_offset * 1e9)
    published = 0
    clock = PlaybackClock(start_ns, args.rate, paused=True)  # runs once the delay is over
    last: dict[str, str] = {}
    with (
        stop_on_signals() as stop,
        ros_context(PLAYER_NODE, args.ros_args, unique=False) as (ctx, node),
    ):
        pubs = {}
        for name in playable:
            info = reader.topics[name]
            qos = offered_qos(playback_profile(info.offered_qos_profiles))
            target = remaps.get(name, name)
            pubs[name] = node.create_publisher(msgdefs.import_type(info.type), target, qos)
        keep = _services(node, clock, last)
        if args.clock:
            keep.append(_clock_publisher(node, clock, args.clock))
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        done = threading.Event()

        def spin() -> None:
            while not done.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.05)

        spinner = threading.Thread(target=spin, name="fuzzy_hdc_player_spin", daemon=True)
        spinner.start()
        # without --start-offset every chunk is read, so the data-section CRC is checked
        skip_to = start_ns if args.start_offset else None
        ahead = ReadAhead(
            lambda: reader.messages(playable, raw=True, start_ns=skip_to), loop=args.loop
        )
        switch = sys.getswitchinterval()
        # the reading thread gives the GIL back to a publication that is due within 0.5 ms
        sys.setswitchinterval(min(switch, SWITCH_INTERVAL))
        try:
            if args.delay:
                stop.wait(args.delay)
            ahead.wait_filled(stop)  # the clock starts when the first messages are ready
            if args.start_paused:
                print(
                    f"Paused; resume: ros2 service call {node.get_fully_qualified_name()}/resume "
                    "std_srvs/srv/Empty",
                    file=sys.stderr,
                )
            else:
                clock.resume()
            last_ns = start_ns
            in_pass = 0
            while not stop.is_set():
                m = ahead.get(stop)
                if m is None:
                    break
                if m is END_OF_PASS:
                    if not args.loop or in_pass == 0:
                        break
                    in_pass = 0
                    ahead.wait_filled(stop)
                    clock.jump(start_ns)
                    continue
                if not clock.wait_until(m.log_time_ns, stop):
                    break
                pubs[m.topic].publish(m.data)
                last["topic"] = pubs[m.topic].topic_name
                last_ns = max(last_ns, m.log_time_ns)
                published += 1
                in_pass += 1
                clock.published()
            ahead.close()
            clock.finish()
            clock.pause()  # /clock stays at the last message's time while the tail is acked
            clock.jump(last_ns)
            # let reliable subscribers receive the tail before the process exits
            for pub in pubs.values():
                if stop.is_set():
                    break
                pub.wait_for_all_acked(Duration(seconds=2.0))
        finally:
            ahead.close()
            sys.setswitchinterval(switch)
            clock.finish()
            done.set()
            spinner.join(timeout=2.0)
            executor.shutdown(timeout_sec=0.5)
    return published


def playback_profile(profiles: list[QosProfile]) -> QosProfile:
    """The profile to offer on playback (rosbag2 ``adapt_offer_to_recorded_offers``): the
    recorded one when all offers agree on reliability and durability, else (or with none
    recorded) rosbag2's default (reliable, volatile, keep-last 10)."""
    if profiles and all(
        (p.reliability, p.durability) == (profiles[0].reliability, profiles[0].durability)
        for p in profiles
    ):
        return profiles[0]
    from fuzzy_hdc_ros.bag.qos import QosProfile

    return QosProfile()
