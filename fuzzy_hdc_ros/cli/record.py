"""``fuzzy-hdc record [-o NAME] [TOPIC ...] | --all``: record topics to an MCAP bag.

``-o NAME`` writes rosbag2's bag directory, as ``ros2 bag record -o NAME`` does:
``NAME/NAME_0.mcap`` and, when the recording is closed, ``NAME/metadata.yaml``; a NAME
ending in ``.mcap`` writes that one file instead. Without ``-o`` the directory is named like
rosbag2's (``rosbag2_YYYY_MM_DD-HH_MM_SS``). Subscribes raw (serialized) to topics of
installed types, with the QoS adapted to the publishers' offers like rosbag2 (reliable /
transient-local only when all offer it), and writes the publishers' offered profiles to the
bag. ``--ros-args`` apply to the recorder node: a remapped topic is recorded under the name
it was remapped to; with ``use_sim_time`` the log times are ROS time from ``/clock`` and
recording starts at the first ``/clock`` message. SIGINT or SIGTERM closes the bag (summary
and metadata written) and exits 0. An existing bag is refused unless ``-f/--overwrite``.
The final count is what reached the file.
"""

from __future__ import annotations

import argparse
from typing import Any

#: rosbag2's default bag name (``ros2 bag record`` without ``-o``), local time
DEFAULT_NAME = "rosbag2_%Y_%m_%d-%H_%M_%S"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``record`` (names as in ``ros2 bag record``)."""
    from fuzzy_hdc_ros.bag.writer import DEFAULT_COMPRESSION
    from fuzzy_hdc_ros.cli.ros_graph import add_ros_args_option

    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    parser.add_argument(
        "--topics",
        dest="topics_opt",
        nargs="+",
        default=[],
        metavar="TOPIC",
        help="topics to record (same as the positional list)",
    )
    parser.add_argument("-a", "--all", action="store_true", help="record all topics")
    parser.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="NAME",
        help="bag directory to write (NAME/metadata.yaml, NAME/NAME_0.mcap); a NAME ending in "
        ".mcap writes that single file (default: rosbag2_YYYY_MM_DD-HH_MM_SS)",
    )
    parser.add_argument(
        "--compression",
        choices=("zstd", "lz4", "none"),
        default=DEFAULT_COMPRESSION,
        help=f"chunk compression (default {DEFAULT_COMPRESSION}, as rosbag2's MCAP plugin)",
    )
    parser.add_argument(
        "--chunk-size",
        type=int,
        default=768 * 1024,
        help="chunk size in bytes (default 786432, as libmcap)",
    )
    parser.add_argument(
        "-p",
        "--polling-interval",
        type=int,
        default=100,
        metavar="MS",
        help="topic discovery interval in ms (default 100)",
    )
    parser.add_argument(
        "--no-discovery", action="store_true", help="subscribe only to the topics present at start"
    )
    parser.add_argument(
        "--exclude",
        nargs="+",
        default=[],
        metavar="TOPIC",
        help="topics not to record (with --all)",
    )
    parser.add_argument("-f", "--overwrite", action="store_true", help="overwrite an existing bag")
    add_ros_args_option(parser)


def _absolute(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def run(args: argparse.Namespace) -> int:
    """Record until SIGINT/SIGTERM."""
    import time

    from fuzzy_hdc_ros.errors import InvalidInputError

    wanted = {_absolute(t) for t in [*args.topics, *args.topics_opt]}
    if not wanted and not args.all:
        raise InvalidInputError("give topics to record or --all")
    if wanted and args.all:
        raise InvalidInputError("give either topics or --all, not both")
    if args.polling_interval <= 0 or args.chunk_size <= 0:
        raise InvalidInputError("--polling-interval and --chunk-size must be positive")
    out = args.output or time.strftime(DEFAULT_NAME)
    excluded = {_absolute(t) for t in args.exclude}

    from fuzzy_hdc_ros.cli.ros_graph import stop_on_signals

    # from here on SIGINT/SIGTERM stop the recording (also while it starts): the bag is
    # always finalized
    with stop_on_signals() as stop:
        return _record(args, out, wanted, excluded, stop)


def _open(args: argparse.Namespace, out: str) -> Any:
    from fuzzy_hdc_ros.bag.errors import BagExistsError
    from fuzzy_hdc_ros.bag.writer import open_bag
    from fuzzy_hdc_ros.errors import InvalidInputError

    try:
        return open_bag(
            out,
            compression=args.compression,
            chunk_size=args.chunk_size,
            on_error="drop",
            overwrite=args.overwrite,
        )
    except BagExistsError:
        raise InvalidInputError(f"{out} exists (use -f/--overwrite)") from None


def _record(
    args: argparse.Namespace, out: str, wanted: set[str], excluded: set[str], stop: Any
) -> int:
    import sys
    import time

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from fuzzy_hdc_ros.bag import msgdefs
    from fuzzy_hdc_ros.bag.qos import QosProfile
    from fuzzy_hdc_ros.cli.ros_graph import ros_context, use_sim_time

    subs: dict[str, object] = {}  # by the name recorded (the resolved, remapped one)
    skipped: set[str] = set()
    with ros_context("fuzzy_hdc_recorder", args.ros_args) as (ctx, node):
        # the names asked for, as the recorder's subscriptions resolve them (remaps applied)
        wanted_resolved = {node.resolve_topic_name(t) for t in wanted}
        excluded_resolved = {node.resolve_topic_name(t) for t in excluded}
        sim = use_sim_time(node)
        clock = node.get_clock()

        def stamp() -> int:
            return clock.now().nanoseconds if sim else time.time_ns()

        def make_callback(topic: str):
            def callback(data: bytes, info: dict) -> None:
                now = stamp()
                src = None
                if isinstance(info, dict):
                    src = info.get("source_timestamp") or None
                writer.write(topic, data, now, src if src else now)

            return callback

        def discover() -> bool:
            """Subscribe to new topics; False while there is no time yet (sim time)."""
            if sim and clock.now().nanoseconds == 0:
                return False  # no /clock yet: there is no time to record messages with
            for topic, types in node.get_topic_names_and_types():
                if topic in skipped or topic in excluded:
                    continue
                name = node.resolve_topic_name(topic)
                if name in subs or name in excluded_resolved:
                    continue
                if not args.all and name not in wanted_resolved:
                    continue
                type_name = types[0]
                if not msgdefs.is_installed(type_name):
                    print(
                        f"warning: {topic}: type {type_name} is not installed, not recorded",
                        file=sys.stderr,
                    )
                    skipped.add(topic)
                    continue
                offers = [i.qos_profile for i in node.get_publishers_info_by_topic(name)]
                if not offers:
                    continue
                reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
                latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
                request = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE
                    if reliable
                    else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL
                    if latched
                    else DurabilityPolicy.VOLATILE,
                )
                writer.add_topic(name, type_name, [QosProfile.from_rclpy(q) for q in offers])
                subs[name] = node.create_subscription(  # by the graph's name: rcl remaps it
                    msgdefs.import_type(type_name),
                    topic,
                    make_callback(name),
                    request,
                    raw=True,
                )
                print(f"Subscribed to topic '{name}'", file=sys.stderr)
            return True

        def poll() -> None:
            if discover() and args.no_discovery:
                timer.cancel()  # --no-discovery: only the first pass (after /clock)

        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        writer = _open(args, out)
        shown = writer.path if writer.metadata_file is None else writer.metadata_file.parent
        try:
            timer = node.create_timer(args.polling_interval / 1000.0, poll)
            poll()
            print(f"Recording to {shown}; Ctrl-C (SIGINT) or SIGTERM stops.", file=sys.stderr)
            if sim:
                print("use_sim_time: recording starts at the first /clock message", file=sys.stderr)
            while not stop.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown(timeout_sec=0.5)
            writer.close()
    print(
        f"Recorded {writer.flushed} messages on {len(writer.topics)} topics to {shown}",
        file=sys.stderr,
    )
    if writer.failed:
        print(
            f"error: writing failed ({writer.error}); {writer.lost + writer.dropped} messages "
            f"did not reach the file; `fuzzy-hdc reindex {shown}` finalizes what did",
            file=sys.stderr,
        )
        return 1
    return 0
