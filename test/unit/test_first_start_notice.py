"""The first-start notice: what a start says while numba compiles, by the cache state (the
compile is a sleep here; the real first start: test/integration/test_first_start.py)."""

from __future__ import annotations

import time

from fuzzy_hdc_ros.offline import warmup
from fuzzy_hdc_ros.solver import numba_internals


def _notice(monkeypatch, state, seconds: float) -> list[str]:
    monkeypatch.setattr(numba_internals, "kernel_cached", lambda: state)
    monkeypatch.setattr(warmup, "NOTICE_AFTER", 0.2)
    lines: list[str] = []
    with warmup.compile_notice("prog", lines.append):
        time.sleep(seconds)
    return lines


def test_notice_when_the_cache_is_missing(monkeypatch):
    lines = _notice(monkeypatch, (False, "/cache/dir"), 0.0)
    assert len(lines) == 2 and "compiling" in lines[0] and "fuzzy-hdc warmup" in lines[0]
    assert lines[1].startswith("prog: numba kernels ready after") and "/cache/dir" in lines[1]


def test_no_notice_with_a_cache(monkeypatch):
    assert _notice(monkeypatch, (True, "/cache/dir"), 0.3) == []


def test_unknown_cache_state_falls_back_to_elapsed_time(monkeypatch):
    assert _notice(monkeypatch, None, 0.0) == []  # fast: nothing to say
    lines = _notice(monkeypatch, None, 0.6)
    assert len(lines) == 2 and "compiling them if not cached" in lines[0]
    assert "ready after" in lines[1]
