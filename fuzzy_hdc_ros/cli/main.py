# PYTHON_ARGCOMPLETE_OK
"""Entry point of ``fuzzy-hdc``: one sub-command per module, imported lazily.

Help texts (descriptions, examples) come from :mod:`.help_texts`; shell completion from
argcomplete (``fuzzy-hdc help completion``). Commands that run numba kernels first go
through :func:`fuzzy_hdc_ros.offline.warmup.prepare` (the first-start notice).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import textwrap
from collections.abc import Sequence

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.cli import help_texts
from fuzzy_hdc_ros.errors import DivergenceError, FuzzyHdcError

#: sub-command name -> (module under fuzzy_hdc_ros.cli, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    name: (module, help_texts.COMMANDS[name].summary)
    for name, module in (
        ("simulate", "simulate"),
        ("figures", "figures"),
        ("command", "command"),
        ("demo", "demo"),
        ("record", "record"),
        ("play", "play"),
        ("info", "info"),
        ("plot", "plot"),
        ("reindex", "reindex"),
        ("sweep", "sweep"),
        ("warmup", "warmup"),
        ("help", "help"),
    )
}
#: sub-commands that run numba kernels in this process (the others start faster without)
JIT_COMMANDS = frozenset({"simulate", "figures"})
#: width of the wrapped descriptions
WIDTH = 88


class UsageError(FuzzyHdcError):
    """Bad command-line input: reported in one line, exit code 2."""


def version() -> str:
    """The installed package's version (its metadata), or ``unknown`` when not installed."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("fuzzy_hdc_ros")
    except PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="fuzzy-hdc",
        description=help_texts.TOOL,
        epilog=help_texts.TOOL_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=OneLineParser, title="commands"
    )
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        text = help_texts.COMMANDS.get(name)
        sp = sub.add_parser(
            name,
            help=help_text,
            description=textwrap.fill(text.description if text else help_text, WIDTH),
            epilog=text.epilog() if text else None,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod = importlib.import_module(f"fuzzy_hdc_ros.cli.{module}")
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run, _prog=sp.prog)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from fuzzy_hdc_ros.cli.ros_graph import split_ros_args
    from fuzzy_hdc_ros.resources import default_ament_prefix

    default_ament_prefix()
    parser = build_parser()
    try:
        import argcomplete

        argcomplete.autocomplete(parser)  # returns at once unless the shell asks (_ARGCOMPLETE)
    except ImportError:
        pass
    raw = list(sys.argv[1:] if argv is None else argv)
    own, ros_args = split_ros_args(raw)
    args = parser.parse_args(own)
    args._parser = parser
    if "--ros-args" in raw:  # record, play and command declare it (ros_graph.add_ros_args_option)
        if not hasattr(args, "ros_args"):
            print(f"{args._prog}: error: --ros-args is not an option here", file=sys.stderr)
            return 2
        args.ros_args = ros_args
    try:
        if args.command in JIT_COMMANDS:
            from fuzzy_hdc_ros.offline.warmup import prepare

            with prepare(args._prog, interrupt_code=130):
                code = int(args._run(args) or 0)
        else:
            code = int(args._run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:
        return closed_pipe()
    except DivergenceError as exc:
        print(f"{args._prog}: error: {exc}", file=sys.stderr)
        return 1
    except (FuzzyHdcError, ValueError, OSError) as exc:
        print(f"{args._prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def closed_pipe() -> int:
    """stdout's reader went away (``fuzzy-hdc info BAG | head -1``): stop quietly, as a
    command killed by SIGPIPE does (exit code 128 + SIGPIPE); what is left in the buffer goes
    to /dev/null, so that the flush at exit raises nothing."""
    import os
    import signal

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
