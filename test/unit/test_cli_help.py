"""``fuzzy-hdc`` help habits: --version, a tool description, every command's description
and examples (each example parses), the profile syntax in one place, shell completion."""

from __future__ import annotations

import argparse
import math
import re
import shlex
from importlib.metadata import version

import pytest

from fuzzy_hdc_ros.cli import help_texts
from fuzzy_hdc_ros.cli.main import COMMANDS, build_parser, main
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.solver import signals


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_version_comes_from_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.split() == ["fuzzy-hdc", version("fuzzy_hdc_ros")]


def test_top_level_help_describes_the_tool():
    parser = build_parser()
    assert parser.description == help_texts.TOOL
    assert "Entry point" not in parser.format_help()  # not the module's docstring
    assert set(_subparsers(parser)) == set(COMMANDS) == set(help_texts.COMMANDS)


def test_every_command_has_a_description_and_examples_that_parse():
    parser = build_parser()
    for name, sp in _subparsers(parser).items():
        text = help_texts.COMMANDS[name]
        assert len(sp.description) > 40, name
        assert 2 <= len(text.examples) <= 3, name
        assert sp.epilog == text.epilog()
        for example in text.examples:
            argv = shlex.split(example, comments=True)
            while re.fullmatch(r"[A-Z_]+=\S*", argv[0]):  # VAR=value before the command
                argv = argv[1:]
            assert argv[0] == "fuzzy-hdc" and argv[1] == name, example
            ns = parser.parse_args(argv[1:])
            assert ns.command == name, example


def test_command_help_lists_every_profile_kind():
    sp = _subparsers(build_parser())["command"]
    profile = next(a for a in sp._actions if a.dest == "profile")
    for kind in ("const:", "step:", "sine:", "square:", "chirp:"):
        assert kind in profile.help
    assert "help profiles" in sp.description


def test_profile_syntax_is_in_one_place_and_its_examples_parse(capsys):
    assert main(["help", "profiles"]) == 0
    assert capsys.readouterr().out == signals.SYNTAX
    for kind in signals._KINDS:
        assert f"\n  {kind}:" in signals.SYNTAX, kind
    examples = signals.SYNTAX.split("Examples:")[1].split()
    assert len(examples) >= 5
    for text in examples:
        signals.parse(text)


def test_sine_needs_amplitude_and_frequency():
    with pytest.raises(InvalidInputError, match="amplitude,frequency"):
        signals.parse("sine:0.4")
    paper = signals.parse("sin")
    for t in (0.3, 1.0, 2.5):  # sin t, the seed paper's input
        assert paper(t) == pytest.approx(math.sin(t), abs=1e-15)
    s = signals.parse("sine:0.4,2")
    assert s(0.125) == pytest.approx(0.4 * math.sin(2 * math.pi * 2 * 0.125), abs=1e-15)


def test_help_command_prints_a_command_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["help", "simulate"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out
