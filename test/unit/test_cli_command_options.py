"""``fuzzy-hdc command``'s input checks (no graph: each is refused before rclpy starts)."""

import pytest
from bag_helpers import cli


@pytest.mark.parametrize(
    "argv",
    [
        ["--rate", "1e9", "--duration", "2"],
        ["--rate", "1e-300"],
        ["--rate", "nan"],
        ["--wait-timeout", "nan"],
        ["--duration", "nan"],
        ["--final", "nan"],
        ["--topic", "bad topic!"],
        ["--ros-args", "-r", "no_separator"],
        ["--ros-args", "--no-such-ros-option"],
        ["--ros-args", "-p", "use_sim_time:=maybe"],
        ["--ros-args", "--params-file", "/no/such/params.yaml"],
    ],
)
def test_bad_options_are_one_line_and_exit_2(argv, capsys):
    assert cli(["command", "const:0.1", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--duration", "-1"], "--duration must be a finite number >= 0, got -1.0"),
        (["-d", "-0.5"], "--duration must be a finite number >= 0, got -0.5"),
        (["--times", "-3"], "--times must be >= 1"),
        (["-w", "-1"], "--wait-matching must be >= 0"),
        (["--final", "-inf"], "--final must be a finite number, got -inf"),
        (["--rate", "-1e3"], "--rate must be in"),
    ],
)
def test_a_negative_value_is_the_options_value_not_the_once_flag(argv, message, capsys):
    """``command`` has a ``-1`` flag (``--once``), so argparse would take ``-1`` (and any
    negative number) for an option; after an option that takes a value it is that value."""
    assert cli(["command", "const:0.1", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fuzzy-hdc command: error: "), err
    assert message in err[0]


def test_negative_values_parse_as_numbers_and_the_once_flag_still_works():
    from fuzzy_hdc_ros.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(["command", "const:-0.5", "--final", "-0.25", "-1", "-r", "5"])
    assert args.final == -0.25 and args.once and args.profile == "const:-0.5" and args.rate == 5
    args = parser.parse_args(["command", "const:0", "--final=-1e-3", "--times", "2"])
    assert args.final == -1e-3 and not args.once and args.times == 2


def _command_examples() -> list[tuple[str, list[str]]]:
    from repo_files import REPO, doc_commands

    from fuzzy_hdc_ros.cli import help_texts

    texts = {p: (REPO / p).read_text() for p in ("README.md", "docs/NODE.md", "docs/CONTROL.md")}
    examples = help_texts.COMMANDS["command"].examples
    texts["help_texts"] = help_texts.TOOL_EPILOG + "\n".join(examples)
    return [
        (where, argv)
        for where, text in texts.items()
        for argv in doc_commands(text)
        if argv and argv[0] == "command"
    ]


def test_documented_valve_commands_that_end_stop_the_piston_with_final_0():
    """Every documented ``command`` on the valve voltage that ends by itself (``-d``,
    ``--duration``, ``--times``) publishes ``--final 0`` after it; each parses."""
    from fuzzy_hdc_ros.cli.main import build_parser

    parser = build_parser()
    examples = _command_examples()
    bounded = 0
    for where, argv in examples:
        args = parser.parse_args(argv)
        if args.topic.split("/")[-1] != "valve_voltage":
            continue  # a setpoint or another topic: holding the last value is the point
        if args.duration is not None or args.times is not None:
            bounded += 1
            assert args.final == 0.0, (where, " ".join(argv))
    assert bounded >= 3, examples
