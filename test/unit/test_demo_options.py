"""``fuzzy-hdc demo`` refuses bad options in one line before it starts anything."""

import pytest

from fuzzy_hdc_ros.cli.main import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["-d", "0"], "--duration must be > 0, got 0.0"),
        (["-d", "nan"], "--duration must be > 0, got nan"),
        (["--start-timeout", "-1"], "--start-timeout must be > 0, got -1.0"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(["demo", "-o", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err
    assert err == f"fuzzy-hdc demo: error: {message}\n"
    assert not (tmp_path / "out").exists()  # nothing started, nothing written
