"""The gH solution bit for bit against frozen results of an earlier kernel
(``test/support/data/gh_reference.npz``, written by
``test/support/gh_reference.py --write`` at the commit
named in the file): every rule, method and fallback, fuzzy parameters, valve dynamics,
end stops, divergence, random fuzzy states, and the bytes of every state message of node
runs of the shipped params files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gh_reference import DATA, DEVICE_RUNS, run_case, run_device

REF = np.load(DATA)
META = json.loads(REF["meta"].tobytes())
CASES = META["cases"]


def _same(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Equal arrays, floats compared by their bits (signed zeros and NaN payloads too)."""
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.dtype == want.dtype, what
    if got.dtype == np.float64:
        got, want = got.view(np.uint64), want.view(np.uint64)
    if not np.array_equal(got, want):
        bad = np.argwhere(got != want)
        raise AssertionError(f"{what}: {len(bad)} values differ, first at {bad[0].tolist()}")


def test_the_reference_covers_what_it_claims():
    kinds = {(c["kind"], c["model"]) for c in CASES}
    assert {("simulate", "dry_friction"), ("simulate", "hdc"), ("held", "hdc")} <= kinds
    rules = {c["rule"] for c in CASES}
    assert len(rules) == 7  # the six built-in rules and a user rule
    failures = [json.loads(str(REF[f"case{i}/failure"])) for i in range(len(CASES))]
    assert any(f and not isinstance(f[0], list) for f in failures)  # a run that diverged
    assert any(f and isinstance(f[0], list) and any(f) for f in failures)  # a held tick too
    assert META["commit"]


@pytest.mark.parametrize("i", range(len(CASES)))
def test_case_is_bitwise_the_reference(i):
    case = CASES[i]
    got = run_case(case)
    for key, value in got.items():
        _same(value, REF[f"case{i}/{key}"], f"case {i} ({case['model']}, {case['rule']}) {key}")


@pytest.mark.parametrize("i", range(len(DEVICE_RUNS)))
def test_node_run_emits_the_reference_bytes(i):
    got = run_device(*DEVICE_RUNS[i])
    for key, value in got.items():
        _same(value, REF[f"device{i}/{key}"], f"{DEVICE_RUNS[i][0]} {key}")
