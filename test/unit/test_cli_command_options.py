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
