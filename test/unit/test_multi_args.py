"""``hdc_multi``'s own options: a typo is one line and exit code 2, as in ``fuzzy-hdc``; what
follows ``--ros-args`` is left to rclpy."""

from __future__ import annotations

import pytest

from fuzzy_hdc_ros.node import multi


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["--procesess", "2"], "hdc_multi: error: unrecognized arguments: --procesess 2"),
        (["--count", "x"], "hdc_multi: error: argument --count: invalid int value: 'x'"),
        (["--ticks", "all"], "hdc_multi: error: argument --ticks: invalid choice: 'all'"),
    ],
)
def test_a_bad_option_is_one_line_and_exit_2(capsys, argv, line):
    with pytest.raises(SystemExit) as exc:
        multi.parse_args(["hdc_multi", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(line), err


def test_ros_arguments_are_not_hdc_multis_options():
    opts, ros = multi.parse_args(["hdc_multi", "--count", "3", "--ros-args", "-p", "x:=1"])
    assert opts.count == 3 and opts.processes == "auto"
    assert ros == ["--ros-args", "-p", "x:=1"]
