"""``fuzzy-hdc`` as a process: shell completion through argcomplete, and bad ``simulate``
input as one line on stderr and exit 2, never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from fuzzy_hdc_ros.cli.main import COMMANDS


def _complete(line: str, tmp_path) -> list[str]:
    out = tmp_path / "completions"
    env = {
        **os.environ,
        "_ARGCOMPLETE": "1",
        "_ARGCOMPLETE_IFS": "\n",
        "_ARGCOMPLETE_STDOUT_FILENAME": str(out),
        "COMP_LINE": line,
        "COMP_POINT": str(len(line)),
        "COMP_TYPE": "9",
    }
    code = "from fuzzy_hdc_ros.cli.main import main; main()"
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    return out.read_text().split("\n")


def test_shell_completion_lists_the_commands_and_options(tmp_path):
    pytest.importorskip("argcomplete")
    words = {w.strip() for w in _complete("fuzzy-hdc ", tmp_path)}
    assert set(COMMANDS) <= words
    assert {w.strip() for w in _complete("fuzzy-hdc sim", tmp_path)} == {"simulate"}
    options = {w.strip() for w in _complete("fuzzy-hdc simulate --para", tmp_path)}
    assert options == {"--param", "--params-file"}


BAD = [
    (["-K", "1"], "alpha levels"),
    (["-K", "x"], "invalid int"),
    (["--eps", "0"], "eps must be > 0"),
    (["--eps=-1e-4"], "eps must be > 0"),
    (["--delta", "1.5"], "delta must be in [0, 1]"),
    (["--dt", "nan"], "dt must be"),
    (["--dt", "0"], "dt must be"),
    (["--dt", "inf"], "dt must be"),
    (["--t-end", "-1"], "end time"),
    (["--init", "position=1,0,2,3"], "trapezoid"),
    (["--init", "position=1,2"], "trapezoid"),
    (["--init", "nonsense=1"], "unknown state"),
    (["--choice", "bogus"], "unknown choice"),
    (["--input", "warble:1"], "unknown input profile"),
    (["--param", "mu"], "NAME=VALUE"),
    (["--model", "steam_engine"], "unknown model"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzy_hdc_ros.cli.main",
            "simulate",
            "-q",
            "--t-end",
            "0.01",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
