"""``fuzzy-hdc simulate`` limits: finite numbers, K, the step count, the size of the output
known before anything is allocated, the run-time estimate of a long run."""

from __future__ import annotations

import argparse

import pytest

from fuzzy_hdc_ros.cli import simulate as sim
from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.solver.factory import make_stepper

BAD = [
    (["--t-end", "1e12", "--dt", "1"], "1e+12 steps: more than 1e+10"),
    (["--dt", "1e-300"], "2e+301 steps"),
    (["--dt", "1e-15"], "2e+16 steps"),
    (["-K", "102"], "K must be <= 101"),
    (["-K", "100000"], "K must be <= 101"),
    (["--t-end", "inf"], "--t-end must be finite"),
    (["--t-end", "nan"], "--t-end must be finite"),
    (["--sample-period", "nan"], "--sample-period must be finite"),
    (["--param", "mu=nan"], "mu: every number must be finite"),
    (["--param", "mu=inf"], "mu: every number must be finite"),
    (["--floor", "velocity=inf"], "floor velocity must be finite"),
    (["--v-small", "nan"], "--v-small must be finite"),
    (["--delta", "inf"], "--delta must be finite"),
    (["--eps", "nan"], "--eps must be finite"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_numbers_and_sizes_are_one_line_and_exit_2(args, message, capsys):
    assert main(["simulate", *args, "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def _args(**over) -> argparse.Namespace:
    base = dict(
        t_end=20.0, sample_period=0.01, dt=None, levels=None, eps=None, delta=None, v_small=None
    )
    return argparse.Namespace(**{**base, **over})


def test_the_output_size_is_known_before_the_run_and_too_large_is_refused(tmp_path, capsys):
    st = make_stepper("dry_friction", 11, dt=1e-2)
    p = sim.plan(_args(t_end=2e3), st, outputs=True)
    # 2e5 steps sampled every step: 2e5 + 1 samples of 2 states x 11 cuts x 2 bounds x 8 bytes
    # and one branch byte per state
    assert (p.steps, p.every, p.samples) == (200_000, 1, 200_001)
    assert p.sample_bytes == 200_001 * (2 * 11 * 2 * 8 + 2)
    assert p.file_bytes == 200_001 * 45 * sim.CSV_BYTES_PER_VALUE
    with pytest.raises(InvalidInputError, match=r"GiB\) would be held in memory"):
        sim.plan(_args(t_end=2e5), st, outputs=True)  # 20 000 001 samples: 7 GiB
    # without an output the same run keeps a bounded number of samples
    q = sim.plan(_args(t_end=2e5), st, outputs=False)
    assert q.samples <= sim.SUMMARY_SAMPLES + 1 and q.steps == 20_000_000
    assert q.every * (q.samples - 1) <= q.steps < q.every * q.samples
    # the refused run writes nothing
    out = tmp_path / "big.csv"
    assert main(["simulate", "--t-end", "2e5", "--dt", "1e-2", "-o", str(out), "-q"]) == 2
    assert not out.exists() and "--sample-period to at least" in capsys.readouterr().err


def test_a_file_that_would_not_fit_is_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="free"):
        sim.check_space(str(tmp_path / "x.csv"), 1 << 62)
    sim.check_space(str(tmp_path / "x.csv"), 1024)  # fits


def test_a_long_run_is_announced_with_its_estimate(monkeypatch, capsys):
    args = sim.add_arguments
    parser = argparse.ArgumentParser()
    args(parser)
    ns = parser.parse_args(["--t-end", "1000", "--dt", "1e-4", "-K", "3"])  # 1e7 steps
    est = sim.estimate_seconds(ns, 10_000_000)
    assert est is not None and est > 0
    assert sim.estimate_seconds(ns, sim.TIMED_ABOVE_STEPS) is None  # short runs: not timed
    monkeypatch.setattr(sim, "LONG_RUN_S", 0.0)
    sim.warn_if_long(ns, 10_000_000)
    err = capsys.readouterr().err
    assert "1e+07 steps: this run takes about" in err and "us per step, timed" in err
