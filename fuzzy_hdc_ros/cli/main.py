"""Entry point of ``fuzzy-hdc``: one sub-command per module, imported lazily."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fuzzy_hdc_ros.errors import DivergenceError, FuzzyHdcError

#: sub-command name -> (module under fuzzy_hdc_ros.cli, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("simulate", "run a model offline (no ROS graph) and write CSV or MCAP"),
    "figures": ("figures", "reproduce the seed paper's dry-friction experiments"),
    "command": ("command", "publish a valve-voltage profile (const, step, sine, square, chirp)"),
    "demo": ("demo", "the main job: run, record and plot a demonstration"),
    "record": ("record", "record topics to an MCAP bag (rosbag2 format)"),
    "play": ("play", "republish the messages of a bag with their recorded timing"),
    "info": ("info", "print a bag's information like ros2 bag info"),
    "plot": ("plot", "plot the alpha-level bands of a bag"),
    "reindex": (
        "reindex",
        "write a finalized copy of a bag that was not closed (like ros2 bag reindex)",
    ),
    "sweep": ("sweep", "run every scenario of a sweep spec (Dask), one results table"),
}


class UsageError(FuzzyHdcError):
    """Bad command-line input: reported in one line, exit code 2."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single line (no usage dump), exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="fuzzy-hdc", description=__doc__)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(f"fuzzy_hdc_ros.cli.{module}")
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run, _prog=sp.prog)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from fuzzy_hdc_ros.cli.ros_graph import split_ros_args

    raw = list(sys.argv[1:] if argv is None else argv)
    own, ros_args = split_ros_args(raw)
    args = build_parser().parse_args(own)
    if "--ros-args" in raw:  # record, play and command declare it (ros_graph.add_ros_args_option)
        if not hasattr(args, "ros_args"):
            print(f"{args._prog}: error: --ros-args is not an option here", file=sys.stderr)
            return 2
        args.ros_args = ros_args
    try:
        return int(args._run(args) or 0)
    except DivergenceError as exc:
        print(f"{args._prog}: error: {exc}", file=sys.stderr)
        return 1
    except (FuzzyHdcError, ValueError, OSError) as exc:
        print(f"{args._prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
