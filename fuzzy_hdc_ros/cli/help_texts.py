"""The help of ``fuzzy-hdc``: what the tool is, each command's description and examples.

One table, used by :mod:`fuzzy_hdc_ros.cli.main` for every sub-command's parser (also those
whose options live in other modules), and the topics of ``fuzzy-hdc help TOPIC``.
"""

from __future__ import annotations

from dataclasses import dataclass

TOOL = """\
fuzzy-hdc: the offline and command-line side of the fuzzy hydraulic differential servo
cylinder (package fuzzy_hdc_ros). Run the fuzzy model without ROS (simulate, figures),
drive a running hdc_node (command), record, inspect, plot and replay its MCAP bags like
ros2 bag (record, info, plot, play), or do all of it at once (demo)."""

TOOL_EPILOG = """\
examples:
  fuzzy-hdc simulate --model hdc --input square:0.5,1 --t-end 2 -o hdc.csv
  fuzzy-hdc command sine:0.8,0.5 --rate 100 --duration 10 -w 1 --final 0
  fuzzy-hdc record -o run --all

more: fuzzy-hdc COMMAND --help, fuzzy-hdc help profiles (input profile syntax),
fuzzy-hdc help completion (shell completion). The node itself is hdc_node
(ros2 run fuzzy_hdc_ros hdc_node, or ros2 launch fuzzy_hdc_ros hdc.launch.py); its position
controller hdc_position_controller, several cylinders (one process per core) hdc_multi."""

COMPLETION = """\
Shell completion (argcomplete) for bash and zsh. Once per shell, or in ~/.bashrc:
  eval "$(register-python-argcomplete fuzzy-hdc)"
register-python-argcomplete comes with the argcomplete package (a dependency of this one);
in a venv use its copy: eval "$(.venv/bin/register-python-argcomplete fuzzy-hdc)".
Then fuzzy-hdc <TAB> lists the commands and fuzzy-hdc simulate --<TAB> the options."""


@dataclass(frozen=True)
class Help:
    """One sub-command: its one-line summary (the command list), description, examples."""

    summary: str
    description: str
    examples: tuple[str, ...]

    def epilog(self) -> str:
        return "examples:\n" + "\n".join(f"  {e}" for e in self.examples)


PROFILES_NOTE = "PROFILE syntax: fuzzy-hdc help profiles"

COMMANDS: dict[str, Help] = {
    "simulate": Help(
        "run a model offline (no ROS graph) and write CSV or MCAP",
        "Integrate the fuzzy model (hdc: the cylinder, the default; dry_friction: the seed "
        "paper's equation (2)) with the fuzzy Euler method and a choice function, from an "
        "input profile, and write the alpha-level bounds as CSV or an MCAP bag with the "
        "node's topics. With --input FILE.mcap it re-simulates a node recording. With "
        "--controller pid and --setpoint PROFILE it closes a position loop as hdc_node does with "
        "controller:=pid (docs/CONTROL.md). " + PROFILES_NOTE + ".",
        (
            "fuzzy-hdc simulate --input sine:0.3,0.5 --t-end 4 -o run.mcap --plot run.png",
            "fuzzy-hdc simulate --model dry_friction --choice friction -K 11 --input sin "
            "-o paper.csv",
            "fuzzy-hdc simulate --params-file config/hdc.yaml --rate-hz 1000 --controller pid:40 "
            "--setpoint step:0.05,0.15,0.1 --t-end 1 -o step.csv   # closed loop",
        ),
    ),
    "figures": Help(
        "reproduce the seed paper's dry-friction experiments",
        "Run the experiments of the seed paper's Section 4 (Figures 1 to 4 and the runs of "
        "its conclusions) and write one PNG per experiment.",
        (
            "fuzzy-hdc figures -o docs/figures",
            "fuzzy-hdc figures -o /tmp/quick --dt 1e-3 --t-end 5 -K 3",
        ),
    ),
    "command": Help(
        "publish a valve-voltage profile (const, step, sine, square, chirp)",
        "Publish std_msgs/msg/Float64 values of an input profile on a topic (default "
        "valve_voltage), like ros2 topic pub -r RATE, until --duration, --times or SIGINT. "
        "Profiles: const:X, step:T,AFTER[,BEFORE], sine:AMP,FREQ[,OFFSET], "
        "square:AMP,FREQ[,OFFSET], chirp:AMP,F0,F1,T[,OFFSET] (Hz, s); " + PROFILES_NOTE + ".",
        (
            "fuzzy-hdc command const:0.5 --times 50 -w 1 --final 0",
            "fuzzy-hdc command square:0.5,1 --rate 100 --duration 10 --final 0",
            "fuzzy-hdc command chirp:0.5,0.1,5,10 --topic /cyl/valve_voltage -w 1",
        ),
    ),
    "demo": Help(
        "the main job: run, record and plot a demonstration",
        "Start hdc_node (the uncertain cylinder of config/hdc_uncertain.yaml) on a ROS domain "
        "of its own with recording, wait for that node, drive it with a valve-voltage "
        "profile, stop it, print the bag's info, plot the bands from the start of motion "
        "and re-simulate the bag offline. Any failure is one line with its cause.",
        (
            "fuzzy-hdc demo -o out/demo",
            "fuzzy-hdc demo -o /tmp/demo --profile square:0.5,1 --duration 3",
        ),
    ),
    "record": Help(
        "record topics to an MCAP bag (rosbag2 format)",
        "Subscribe to topics and write every message to an MCAP bag as rosbag2's MCAP "
        "storage plugin does (a bag directory NAME/metadata.yaml, NAME/NAME_0.mcap; a NAME "
        "ending in .mcap: that single file), until SIGINT (which finalizes the bag).",
        (
            "fuzzy-hdc record -o run --all",
            "fuzzy-hdc record -o run.mcap /position /velocity /applied_valve_voltage",
            "fuzzy-hdc record -o cyl --all --ros-args -r __ns:=/cyl",
        ),
    ),
    "play": Help(
        "republish the messages of a bag with their recorded timing",
        "Publish the messages of a bag (a .mcap file or a bag directory) again with their "
        "recorded timing, like ros2 bag play.",
        (
            "fuzzy-hdc play run",
            "fuzzy-hdc play run.mcap --rate 2 --loop",
            "fuzzy-hdc play run --clock --start-paused",
        ),
    ),
    "info": Help(
        "print a bag's information like ros2 bag info",
        "Print a bag's size, duration, start and end, message counts and topics with their "
        "types and counts, as ros2 bag info does (from the summary; no message is read).",
        ("fuzzy-hdc info run", "fuzzy-hdc info run.mcap --topic-name"),
    ),
    "plot": Help(
        "plot the alpha-level bands of a bag",
        "Plot the alpha-level bands (support to core) of each state, their deviation from "
        "the core midpoint and their support width (log axis), the applied valve voltage and "
        "a closed loop's setpoint of a bag, to a PNG (or any format matplotlib writes). "
        "--overlay draws a second bag on the same clock.",
        (
            "fuzzy-hdc plot run -o run.png",
            "fuzzy-hdc plot out/demo/demo.mcap -o demo.png --start 6 --end 12 --title demo",
            "fuzzy-hdc plot node.mcap --overlay run -o both.png   # one run, two recordings",
        ),
    ),
    "reindex": Help(
        "write a finalized copy of a bag that was not closed (like ros2 bag reindex)",
        "Read a bag that was not closed (a crash, SIGKILL, a full disk) as far as it is intact "
        "and write a finalized copy with summary, statistics and message indexes, like ros2 "
        "bag reindex.",
        (
            "fuzzy-hdc reindex crashed.mcap",
            "fuzzy-hdc reindex crashed.mcap -o fixed.mcap",
        ),
    ),
    "sweep": Help(
        "run every scenario of a sweep spec (Dask), one results table",
        "Run every scenario of a sweep spec offline, on a Dask cluster (local by default) or "
        "in this process, into one results table. The spec is checked in full first; results "
        "already in the store are not computed again; a scenario that fails is a row with its "
        "error. Spec format: docs/SWEEPS.md.",
        (
            "fuzzy-hdc sweep config/sweeps/dry_friction_rules.yaml -o out/sweep",
            "fuzzy-hdc sweep config/sweeps/dry_friction_rules.yaml -o out/sweep --workers 2 --csv",
            "fuzzy-hdc sweep spec.yaml -o out/s --scheduler tcp://127.0.0.1:8786",
        ),
    ),
    "warmup": Help(
        "compile the numba kernels into the JIT cache (once after pip install)",
        "Compile every numba kernel that hdc_node and fuzzy-hdc use into numba's on-disk "
        "cache (next to the installed sources, or NUMBA_CACHE_DIR), and the package's Python "
        "bytecode into its __pycache__ (also under PYTHONDONTWRITEBYTECODE), so that the next "
        "start loads them instead of compiling first. colcon build and pip install . do this "
        "already when numba is importable while the package is built.",
        ("fuzzy-hdc warmup", "NUMBA_CACHE_DIR=/tmp/jit fuzzy-hdc warmup"),
    ),
    "help": Help(
        "explain a topic (profiles, completion) or a command",
        "Print the help of a topic or a command: profiles (the input profile syntax of "
        "command and simulate), completion (shell completion), or COMMAND (= COMMAND --help).",
        ("fuzzy-hdc help profiles", "fuzzy-hdc help completion", "fuzzy-hdc help simulate"),
    ),
}


def topics() -> dict[str, str]:
    """``fuzzy-hdc help TOPIC`` texts."""
    from fuzzy_hdc_ros.solver.signals import SYNTAX

    return {"profiles": SYNTAX, "completion": COMPLETION}
