"""``fuzzy-hdc help [TOPIC | COMMAND]``: the help topics (profiles, completion) and commands."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from fuzzy_hdc_ros.cli.help_texts import COMMANDS

    names = ["profiles", "completion", *COMMANDS]
    parser.add_argument(
        "topic", nargs="?", choices=names, metavar="TOPIC", help=f"one of {', '.join(names)}"
    )


def run(args: argparse.Namespace) -> int:
    from fuzzy_hdc_ros.cli.help_texts import topics

    texts = topics()
    if args.topic in texts:
        print(texts[args.topic], end="" if texts[args.topic].endswith("\n") else "\n")
        return 0
    parser = args._parser
    if args.topic is None:
        parser.print_help()
        return 0
    parser.parse_args([args.topic, "--help"])  # exits 0 after printing
    return 0
