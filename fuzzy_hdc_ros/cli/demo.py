"""``fuzzy-hdc demo``: the main job in one command that ends by itself.

Starts ``hdc_node`` (cylinder model, recording to MCAP), waits for its first state message,
drives it with a valve-voltage profile for a few seconds, stops it with SIGINT, then prints
the bag's info, plots its alpha-bands and re-simulates it offline. The cylinder runs with
``config/hdc_uncertain.yaml`` (fuzzy friction, bulk modulus and load), so the bands come from
declared uncertainty; a last offline run draws the attainable set over the gH bands for the
first seconds of the same profile (``demo_attainable.png``).
"""

from __future__ import annotations

import argparse

PROFILE = "sine:0.4,0.5"
#: the uncertain cylinder; everything else is the params file's or the model's default
PARAMS_FILE = "config/hdc_uncertain.yaml"
DEMO_PARAMS = {"rate_hz": 200.0}
#: seconds of the offline attainable-set run (vertices of the cuts only: N = 0, see
#: docs/UNCERTAINTY.md for how close that is to larger N)
ATTAINABLE_T_END = 2.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", default="out/demo", help="directory for the results")
    p.add_argument("--profile", default=PROFILE, help=f"U profile (default {PROFILE})")
    p.add_argument("-d", "--duration", type=float, default=6.0, help="seconds of driving (6)")
    p.add_argument(
        "--start-timeout",
        type=float,
        default=300.0,
        help="seconds to wait for the node's first message (JIT compile; 300)",
    )


def _wait_first_state(stop, timeout: float) -> bool:
    """Spin until a ``position`` message arrives (the node has compiled and ticks)."""
    import time

    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from fuzzy_hdc_ros.cli.ros_graph import ros_context

    got = []
    with ros_context("fuzzy_hdc_demo_wait") as (ctx, node):
        node.create_subscription(Float64MultiArray, "position", got.append, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        end = time.monotonic() + timeout
        while not got and not stop() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
        ex.shutdown(timeout_sec=0.5)
    return bool(got)


def run(args: argparse.Namespace) -> int:
    import os
    import random
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from fuzzy_hdc_ros.bag.info import format_info
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.cli.main import main as cli
    from fuzzy_hdc_ros.errors import FuzzyHdcError
    from fuzzy_hdc_ros.interface.topics import VALVE_VOLTAGE
    from fuzzy_hdc_ros.offline.resimulate import resimulate
    from fuzzy_hdc_ros.resources import share_file

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    bag, png, attainable = out / "demo.mcap", out / "demo.png", out / "demo_attainable.png"
    params_file = str(share_file(PARAMS_FILE))
    bag.unlink(missing_ok=True)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 200)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ros_args = [
        a for k, v in {**DEMO_PARAMS, "record_path": str(bag)}.items() for a in ("-p", f"{k}:={v}")
    ]
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args"]
    cmd += ["--params-file", params_file, *ros_args]
    print(f"demo: starting hdc_node (domain {os.environ['ROS_DOMAIN_ID']}), recording to {bag}")
    node = subprocess.Popen(cmd)
    try:
        if not _wait_first_state(lambda: node.poll() is not None, args.start_timeout):
            raise FuzzyHdcError("hdc_node published no state (see its log above)")
        print(
            f"demo: node is up; driving valve_voltage with {args.profile} for {args.duration:g} s"
        )
        rc = cli(
            [
                "command",
                args.profile,
                "-d",
                str(args.duration),
                "-r",
                "50",
                "-w",
                "1",
                "--final",
                "0",
                "-q",
            ]
        )
        if rc != 0:
            raise FuzzyHdcError("could not publish the valve-voltage profile")
        time.sleep(0.5)
    finally:
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
            try:
                node.wait(timeout=30)
            except subprocess.TimeoutExpired:
                node.kill()
                node.wait()
    if node.returncode != 0:
        raise FuzzyHdcError(f"hdc_node exited with code {node.returncode}")
    print("demo: hdc_node stopped cleanly (SIGINT, exit code 0)\n")
    with BagReader(bag) as reader:
        print(format_info(reader, str(bag)))
        info = reader.topics.get(f"/{VALVE_VOLTAGE}")
        commands = info.message_count if info is not None else 0
    if commands == 0:
        raise FuzzyHdcError(
            f"hdc_node recorded no {VALVE_VOLTAGE} command (the publisher and the node did "
            "not discover each other in time; run the demo again)"
        )
    cli(["plot", str(bag), "-o", str(png)])
    res = resimulate(bag)
    if res.compared == 0 or res.max_abs_diff != 0.0:
        raise FuzzyHdcError(
            f"the re-simulation of {bag} does not reproduce it ({res.compared} bounds messages "
            f"compared, max |difference| {res.max_abs_diff:.3g})"
        )
    print(
        f"demo: offline re-simulation of {res.ticks} recorded ticks reproduces "
        f"{res.compared} bounds messages with max |difference| = {res.max_abs_diff:.3g}"
    )
    print(
        f"demo: the attainable set of {PARAMS_FILE} over the gH bands for the first "
        f"{ATTAINABLE_T_END:g} s of {args.profile}"
    )
    run = ["simulate", "--params-file", params_file, "--input", args.profile]
    run += ["--t-end", str(ATTAINABLE_T_END), "--samples", "0", "--overlay-extension"]
    rc = cli([*run, "--plot", str(attainable), "-q"])
    if rc != 0:
        raise FuzzyHdcError("the offline attainable-set run failed")
    print(f"demo: results in {out}/ (demo.mcap, demo.png, demo_attainable.png)")
    return 0
