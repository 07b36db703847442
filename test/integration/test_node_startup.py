"""``hdc_node`` start-up errors: every bad configuration is one line on stderr and exit code
2 (no traceback); unknown parameters and misspelt params-file keys are warnings naming the
closest known key. Each case is a real process."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bag_helpers import ros_env

REPO = Path(__file__).resolve().parents[2]
#: processes started at once (the machine has two cores)
BATCH = 6


def _node(*ros_args: str) -> list[str]:
    return [sys.executable, "-m", "fuzzy_hdc_ros.node.main", "--ros-args", *ros_args]


def _bad_cases(tmp: Path) -> list[tuple[list[str], str]]:
    broken = tmp / "broken.yaml"
    broken.write_text("/**:\n  ros__parameters: [1,\n")
    df = ("-p", "model:=dry_friction")
    return [
        (["-p", "alpha_levels:=1"], "alpha_levels"),
        (["-p", "alpha_levels:=1000"], "alpha_levels"),
        (["-p", "dt:=-1"], "dt"),
        (["-p", "dt:=abc"], "dt"),
        (["-p", "rate_hz:=0"], "rate_hz"),
        ([*df, "-p", "rate_hz:=300.0", "-p", "dt:=1e-4"], "integer"),
        ([*df, "-p", "rate_hz:=1.0", "-p", "dt:=1e-9"], "more than 100000"),
        (["--params-file", str(broken)], "params file"),
        (["--params-file", str(tmp / "missing.yaml")], "params file"),
        (["-r", "__ns:=bad//ns"], "remap"),
        (["-r", "__node:=bad-name"], "remap"),
        (["--log-level", "bogus"], "log level"),
        (["-p"], "-p"),
        (["-p", "model:=nope"], "unknown model"),
        (["-p", "choice:=zzz"], "choice"),
        (["-p", "executor:=x"], "executor"),
        (["-p", "record_compression:=gzip"], "record_compression"),
        (["-p", "diagnostics_period:=0.0"], "diagnostics_period"),
        (["-p", "use_sim_time:=3"], "use_sim_time"),
        (["-p", "initial_position:=abc"], "initial_position"),
        (["-p", "initial_velocity:=[1.0,2.0]"], "initial_velocity"),
        (["-p", "initial_position:=0.5"], "stroke"),
        (["-p", "initial_velocity:=1e308"], "no physical sense"),
        (["-p", "initial_pressure_a:=1e308"], "no physical sense"),
        (["-p", "mass:=1e-300"], "mass"),
        (["-p", "valve_flow_gain:=1e10"], "does not run"),
        ([*df, "-p", "a:=1e6"], "does not run"),
        (["-p", "qos_overrides./valve_voltage.subscription_reliable.reliability:=foo"], "foo"),
    ]


@pytest.mark.slow
def test_every_bad_start_up_is_one_line_and_exit_2(tmp_path):
    cases = _bad_cases(tmp_path)
    env = ros_env(random.randint(1, 200))
    results = []
    for i in range(0, len(cases), BATCH):
        procs = [
            (
                args,
                word,
                subprocess.Popen(
                    _node(*args), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
                ),
            )
            for args, word in cases[i : i + BATCH]
        ]
        for args, word, p in procs:
            try:
                _out, err = p.communicate(timeout=120)
            except subprocess.TimeoutExpired:
                p.kill()
                _out, err = p.communicate()
            results.append((args, word, p.returncode, err.decode(errors="replace")))
    bad = []
    for args, word, code, err in results:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        ok = (
            code == 2
            and len(lines) == 1
            and lines[0].startswith("hdc_node: error: ")
            and word in lines[0]
            and "Traceback" not in err
        )
        if not ok:
            bad.append((args, code, err[-600:]))
    assert not bad, bad


@pytest.mark.parametrize("how", ["params_file", "override"])
def test_a_misspelt_key_is_a_warning_with_the_closest_name(tmp_path, how):
    if how == "params_file":
        f = tmp_path / "p.yaml"
        f.write_text(
            "/**:\n  ros__parameters:\n    model: dry_friction\n    rate_hzz: 50.0\n"
            "    initial_velocity: 0.5\n"
        )
        args = ["--params-file", str(f)]
    else:
        args = ["-p", "model:=dry_friction", "-p", "rate_hzz:=50.0"]
    env = ros_env(random.randint(1, 200))
    proc = subprocess.Popen(
        _node(*args), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        end = time.monotonic() + 90
        seen = ""
        while time.monotonic() < end and "Hz ticks" not in seen and proc.poll() is None:
            seen += proc.stderr.readline()
    finally:
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
    err = seen + (rest or "")
    assert proc.returncode == 0, err
    assert "unknown parameter 'rate_hzz' ignored (did you mean 'rate_hz'?)" in err
    assert "100 Hz ticks" in err  # the misspelt value did not apply
