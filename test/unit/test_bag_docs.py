"""The bag commands in README.md and docs/BAGS.md are accepted by the CLI as written (every
option exists and every value parses; a run of the README's block is in docs/BAGS.md)."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest
from repo_files import doc_commands

from fuzzy_hdc_ros.cli.main import build_parser
from fuzzy_hdc_ros.cli.ros_graph import split_ros_args

ROOT = Path(__file__).resolve().parents[2]
BAG_COMMANDS = {"record", "play", "info", "plot", "reindex", "command", "simulate"}


def _commands(doc: str) -> list[str]:
    """The doc's bag commands (``simulate`` only with ``--input``), as the arguments after
    ``fuzzy-hdc``."""
    return [
        shlex.join(words)
        for words in doc_commands((ROOT / doc).read_text())
        if words[0] in BAG_COMMANDS and (words[0] != "simulate" or "--input" in words)
    ]


CASES = [(doc, c) for doc in ("README.md", "docs/BAGS.md") for c in _commands(doc)]


def test_the_docs_have_bag_commands():
    docs = {doc for doc, _ in CASES}
    assert docs == {"README.md", "docs/BAGS.md"}
    used = {shlex.split(c)[0] for _, c in CASES}
    assert {"record", "play", "info", "plot", "reindex"} <= used


@pytest.mark.parametrize(("doc", "line"), CASES)
def test_documented_bag_command_parses(doc: str, line: str):
    own, ros_args = split_ros_args(shlex.split(line))
    try:
        args = build_parser().parse_args(own)
    except SystemExit as exc:
        pytest.fail(f"{doc}: `fuzzy-hdc {line}` is refused (exit {exc.code})")
    if ros_args:
        assert hasattr(args, "ros_args"), f"{doc}: {line}: --ros-args not taken"


def test_ros_args_are_split_as_rcl_does():
    argv = ["play", "b", "--ros-args", "-r", "a:=b", "--", "-l", "--ros-args", "-p", "x:=1"]
    assert split_ros_args(argv) == (["play", "b", "-l"], ["-r", "a:=b", "-p", "x:=1"])
    assert split_ros_args(["info", "b"]) == (["info", "b"], [])
