"""The compile notice: printed when numba compiles in the block (seen by numba's compile event),
whatever the cache state, and not when nothing compiles; the progress of ``fuzzy-hdc warmup``
(the real starts: test/integration/test_first_start.py)."""

from __future__ import annotations

import gc
import os
import signal
import threading

import numba
import pytest

from fuzzy_hdc_ros.offline import warmup


def _fresh_function():
    """A jitted function no process has compiled (no cache: it compiles at its first call)."""

    @numba.njit
    def twice(x):
        return 2 * x

    return twice


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="nothing compiles")
def test_the_notice_comes_with_the_first_compile_and_says_how_long_it_took():
    lines: list[str] = []
    f = _fresh_function()
    with warmup.compile_notice("prog", lines.append):
        assert lines == []  # entering says nothing: the cache state is not guessed
        assert f(2) == 4
        assert len(lines) == 1  # said before the block ends, while compiling
        assert _fresh_function()(3) == 6  # a second compile: no second notice
    assert len(lines) == 2, lines
    assert lines[0].startswith("prog: compiling the numba kernels")
    assert "fuzzy-hdc warmup" in lines[0]
    assert lines[1].startswith("prog: numba kernels compiled in ")
    seconds = float(lines[1].removeprefix("prog: numba kernels compiled in ").split()[0])
    assert seconds > 0


def test_no_notice_when_nothing_compiles():
    f = _fresh_function()
    f(1)  # compiled before the block
    lines: list[str] = []
    with warmup.compile_notice("prog", lines.append):
        assert f(5) == 10
    assert lines == []


def test_garbage_collection_is_on_only_while_compiling_at_the_compile_thresholds():
    seen: list[tuple[bool, tuple[int, int, int]]] = []
    f = _fresh_function()
    before = gc.get_threshold()
    gc.disable()
    try:
        with warmup.compile_notice("prog", lambda line: seen.append(_gc_state())):
            f(1)
            after_compile = _gc_state()
        assert not gc.isenabled()
    finally:
        gc.enable()
    assert gc.get_threshold() == before != warmup.COMPILE_THRESHOLDS
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        # the notice is logged from inside the compile
        assert seen[0] == (True, warmup.COMPILE_THRESHOLDS)
        assert after_compile == (False, before)


def _gc_state() -> tuple[bool, tuple[int, int, int]]:
    return gc.isenabled(), gc.get_threshold()


def test_warmup_steps_cover_every_model_and_solution():
    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.solver.factory import SOLUTIONS

    names = [name for name, _ in warmup.steps(bag=True, bytecode=True)]
    expected = [f"model {m}, {s}" for m in registry.names() for s in SOLUTIONS]
    assert names == [*expected, "input profiles", "bag writer", "bytecode"]
    assert [n for n, _ in warmup.steps(bag=False)] == [*expected, "input profiles"]


def test_warmup_progress_names_each_step(capsys, monkeypatch):
    """``load(progress=True)`` draws a tqdm bar on stderr whose description is the step."""
    ran: list[str] = []
    fake = [(f"step {i}", lambda i=i: ran.append(f"step {i}")) for i in range(3)]
    monkeypatch.setattr(warmup, "steps", lambda bag, bytecode: fake)
    assert warmup.load(progress=True) == ["step 0", "step 1", "step 2"]
    assert ran == ["step 0", "step 1", "step 2"]
    err = capsys.readouterr().err
    assert "3/3" in err and "step 2" in err


class _Exited(Exception):
    pass


@pytest.mark.skipif(
    threading.current_thread() is not threading.main_thread(),
    reason="signal handlers are set in the main thread only",
)
def test_a_stop_between_two_compiles_ends_the_next_compile(monkeypatch):
    """A signal while numba compiles ends the process at once; one in the gap between two
    compiles goes to the handler that was there (the node's: it sets its stop flag) and the
    next compile ends the process; the block's end restores that handler."""
    codes: list[int] = []

    def exit_(code: int) -> None:
        codes.append(code)
        raise _Exited

    monkeypatch.setattr(warmup.os, "_exit", exit_)
    seen: list[int] = []
    before = signal.signal(signal.SIGINT, lambda s, f: seen.append(s))
    try:
        lines: list[str] = []
        guard = warmup._SignalExit(0, "prog", lines.append)
        guard.arm(True)
        with pytest.raises(_Exited):
            signal.raise_signal(signal.SIGINT)
        assert codes == [0] and lines == ["prog: stopped while compiling the numba kernels"]
        guard.release()  # (the process would have ended)

        guard = warmup._SignalExit(0, "prog", lines.append)
        guard.arm(True)
        guard.arm(False)  # a gap: the old handler runs, nothing ends
        signal.raise_signal(signal.SIGINT)
        assert seen == [signal.SIGINT] and codes == [0]
        with pytest.raises(_Exited):
            guard.arm(True)  # the next compile
        assert codes == [0, 0] and len(lines) == 2
        guard.release()

        guard = warmup._SignalExit(0, "prog", lines.append)
        guard.arm(True)
        guard.arm(False)
        guard.release()
        signal.raise_signal(signal.SIGINT)
        assert seen == [signal.SIGINT] * 2 and codes == [0, 0]
    finally:
        signal.signal(signal.SIGINT, before)
