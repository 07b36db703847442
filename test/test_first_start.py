"""The first start without a JIT cache says that it compiles and how long it took; a start
with the cache says nothing and compiles nothing. ``fuzzy-hdc warmup`` fills the cache."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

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


def _env(cache) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def test_kernel_cached_reads_numbas_cache(tmp_path):
    import fuzzy_hdc_ros.solver.kernel  # noqa: F401 - compiled or loaded into the default cache

    code = "from fuzzy_hdc_ros.solver.numba_internals import kernel_cached as k; print(k())"
    empty = subprocess.run([sys.executable, "-c", code], env=_env(tmp_path), capture_output=True,
                           text=True, timeout=120)  # fmt: skip
    if numba_internals.kernel_cached() is None:
        pytest.skip("numba version not checked by numba_internals: public fallback in use")
    assert empty.stdout.startswith("(False, ") and str(tmp_path) in empty.stdout, (
        empty.stdout + empty.stderr
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    warm = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert warm.stdout.startswith("(True, "), warm.stdout + warm.stderr


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_warmup_compiles_once_and_says_so(tmp_path):
    cli = "import sys; from fuzzy_hdc_ros.cli.main import main; sys.exit(main())"
    first = subprocess.run([sys.executable, "-c", cli, "warmup"], env=_env(tmp_path),
                           capture_output=True, text=True, timeout=1100)  # fmt: skip
    assert first.returncode == 0, first.stderr
    said = first.stderr.splitlines()
    assert any("compiling the numba kernels" in ln for ln in said), first.stderr
    assert any("numba kernels ready after" in ln for ln in said), first.stderr
    env = _env(tmp_path) | {"NUMBA_DEBUG_CACHE": "1"}
    out = tmp_path / "run.csv"
    again = subprocess.run(
        [sys.executable, "-c", cli, "simulate", "--t-end", "0.01", "-K", "3", "-o", str(out), "-q"],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert "compiling" not in again.stderr and "ready after" not in again.stderr
    assert "[cache] data saved" not in again.stdout + again.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_node_stopped_while_compiling_exits_cleanly(sig, tmp_path):
    """SIGINT or SIGTERM during the first-start compile: exit code 0, no traceback."""
    env = _env(tmp_path)  # an empty cache: the node compiles for many seconds
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    first = proc.stderr.readline()  # the notice, printed before the compile starts
    assert "compiling the numba kernels" in first, first
    time.sleep(1.0)  # now compiling
    proc.send_signal(sig)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "stopped while loading the numba kernels" in err
    assert "ready after" not in err
