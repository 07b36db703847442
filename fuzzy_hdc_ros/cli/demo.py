"""``fuzzy-hdc demo``: the main job in one command that ends by itself.

Compiles the kernels (with the package's compile notice) when there is no JIT cache, then
starts ``hdc_node`` on a ROS domain of its own (no other graph of this machine on it:
:mod:`.demo_node`), recording to MCAP, and waits for *its* node (a token in its
``model_config``). It drives the node with a valve-voltage profile for a few seconds, stops
it with SIGTERM, prints the bag's info, draws the attainable-set bands the node published
from the start of motion on (``demo.png``) and re-simulates the bag offline. The cylinder
runs with ``config/hdc_uncertain.yaml`` (fuzzy friction, bulk modulus and load; solution
``extension``), so the bands come from declared uncertainty; a last offline run draws the
attainable set over the gH bands for the first seconds of the same profile
(``demo_attainable.png``). Any failure is one line with its cause (exit code 2).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fuzzy_hdc_ros.bag.bands import BandData

#: retracts first, then moves over most of the stroke (0 .. 0.2 m, from 0.1 m) without
#: reaching its ends within the default 6 s (the differential cylinder extends faster)
PROFILE = "sine:-0.25,0.5"
#: the uncertain cylinder; everything else is the params file's or the model's default
PARAMS_FILE = "config/hdc_uncertain.yaml"
#: 6 alpha levels: 768 samples (1792 with the live refinement) keep real time at 200 Hz on
#: two cores; the support (alpha = 0) is the same at any K
DEMO_PARAMS = {"rate_hz": 200.0, "alpha_levels": 6}
#: seconds of the offline attainable-set run (vertices of the cuts only: N = 0, see
#: docs/UNCERTAINTY.md for how close that is to larger N)
ATTAINABLE_T_END = 2.0
#: seconds recorded after the last command (the piston settles)
SETTLE_S = 0.5
#: |U| of the first command that moves the piston (the start of motion)
MOVING_U = 1e-3


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", default="out/demo", help="directory for the results")
    p.add_argument("--profile", default=PROFILE, help=f"U profile (default {PROFILE})")
    p.add_argument("-d", "--duration", type=float, default=6.0, help="seconds of driving (6)")
    p.add_argument(
        "--start-timeout",
        type=float,
        default=300.0,
        help="seconds to wait for the node's first message (300)",
    )


def _cli(argv: list[str]) -> int:
    """A ``fuzzy-hdc`` sub-command in this process; its errors propagate (one line above)."""
    from fuzzy_hdc_ros.cli.main import build_parser

    args = build_parser().parse_args(argv)
    return int(args._run(args) or 0)


def demo_bands(bag: str | Path, max_points: int = 2000) -> tuple[BandData, tuple[int, int]]:
    """The bands of ``demo.png``: the node's bag from the start of motion (its first
    recorded ``valve_voltage`` command with |U| > MOVING_U) to SETTLE_S s after its last
    command, time counted from the start of motion; and that window (log times, ns)."""
    from fuzzy_hdc_ros.bag.bands import load_bands
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.interface.topics import VALVE_VOLTAGE

    with BagReader(bag) as reader:
        name = next((n for n in reader.topics if n.endswith(f"/{VALVE_VOLTAGE}")), None)
        sent = [(m.log_time_ns, m.msg.data) for m in reader.messages([name])] if name else []
    times = [t for t, u in sent if abs(u) > MOVING_U]
    if times:
        times.append(sent[-1][0])
    if not times:
        from fuzzy_hdc_ros.cli.demo_node import DemoError

        raise DemoError(
            f"hdc_node recorded no {VALVE_VOLTAGE} command in {bag} (the publisher and the "
            "node did not discover each other in time; run the demo again)"
        )
    window = (times[0], times[-1] + round(SETTLE_S * 1e9))
    return load_bands(str(bag), max_points, times[0], *window), window


def run(args: argparse.Namespace) -> int:
    from fuzzy_hdc_ros.cli.demo_node import DemoError

    for name in ("duration", "start_timeout"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise DemoError(f"--{name.replace('_', '-')} must be > 0, got {v}")
    try:
        return _run(args)
    except (DemoError, KeyboardInterrupt):
        raise
    except Exception as exc:  # any other failure: its cause in one line, not a traceback
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise DemoError(f"{type(exc).__name__}: {text}") from None


def _run(args: argparse.Namespace) -> int:
    import os

    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.cli.demo_node import DemoError, DemoNode, free_domain
    from fuzzy_hdc_ros.cli.info import format_info
    from fuzzy_hdc_ros.offline.plotting import plot_bands
    from fuzzy_hdc_ros.offline.resimulate import resimulate
    from fuzzy_hdc_ros.offline.warmup import prepare, run_model
    from fuzzy_hdc_ros.resources import share_file

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    bag, png, attainable = out / "demo.mcap", out / "demo.png", out / "demo_attainable.png"
    params_file = str(share_file(PARAMS_FILE))
    bag.unlink(missing_ok=True)
    with prepare(args._prog, interrupt_code=130):  # the compile notice, once per install
        run_model("hdc", "extension")  # what the demo's node runs, compiled before it starts
    user = os.environ.get("ROS_DOMAIN_ID", "0")
    domain = free_domain(avoid=[int(user)] if user.isdigit() else [])
    over = {**DEMO_PARAMS, "record_path": str(bag.resolve())}
    ros_args = ["--params-file", params_file]
    ros_args += [a for k, v in over.items() for a in ("-p", f"{k}:={v}")]
    print(
        f"demo: starting hdc_node with {PARAMS_FILE} on ROS domain {domain} of its own "
        f"(yours, {user}, is left alone), recording to {bag}",
        flush=True,
    )
    node = DemoNode(ros_args)
    try:
        node.wait_started(args.start_timeout)
        print(
            f"demo: node is up; driving valve_voltage with {args.profile} for {args.duration:g} s",
            flush=True,
        )
        _cli(["command", args.profile, "-d", str(args.duration), "-r", "50", "-w", "1",
              "--final", "0", "-q"])  # fmt: skip
        import time

        time.sleep(SETTLE_S + 0.2)
    finally:
        rc = node.stop()
    if rc != 0:
        raise DemoError(f"hdc_node exited with code {rc} ({node.cause()})")
    if not bag.exists():
        raise DemoError(f"hdc_node wrote no bag at {bag} ({node.cause()})")
    print("demo: hdc_node stopped cleanly (SIGTERM, exit code 0)\n")
    with BagReader(bag) as reader:
        print(format_info(reader, str(bag)))
    data, _ = demo_bands(bag)
    title = f"hdc_node, {PARAMS_FILE} (attainable set), U = {args.profile}"
    plot_bands(data, png, title=title, xlabel="time since the start of motion [s]")
    print(f"wrote {png}")
    res = resimulate(bag)
    if res.compared == 0 or res.max_abs_diff != 0.0:
        raise DemoError(
            f"the re-simulation of {bag} does not reproduce it ({res.compared} bounds messages "
            f"compared, max |difference| {res.max_abs_diff:.3g})"
        )
    print(
        f"demo: offline re-simulation of {res.ticks} recorded ticks reproduces "
        f"{res.compared} bounds messages with max |difference| = {res.max_abs_diff:.3g}"
    )
    print(
        f"demo: the attainable set of {PARAMS_FILE} over the gH bands for the first "
        f"{ATTAINABLE_T_END:g} s of {args.profile}",
        flush=True,
    )
    run = ["simulate", "--params-file", params_file, "--input", args.profile, "--solution", "gh"]
    run += ["--t-end", str(ATTAINABLE_T_END), "--samples", "0", "--overlay-extension"]
    _cli([*run, "--plot", str(attainable), "-q"])
    print(f"demo: results in {out}/ (demo.mcap, demo.png, demo_attainable.png)")
    return 0
