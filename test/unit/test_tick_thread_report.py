"""The tick thread's scheduling is logged once: by the thread that starts it when it is known
in time (the tick thread goes on to its first tick meanwhile), by the tick thread itself when
its starter stopped waiting for it."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from fuzzy_hdc_ros.node import realtime, ticks
from fuzzy_hdc_ros.node.ticks import Ticked, TickThread


class _Device:
    fault = None
    stopping = False

    def __init__(self) -> None:
        self.passes = 0

    def now(self) -> int:
        return time.monotonic_ns()

    def tick(self, now: int, poll: object = None) -> None:
        self.passes += 1

    def wait_s(self, now: int) -> float:
        return 0.005


class _Clock:
    sim_active = False

    def __init__(self) -> None:
        self.wake = threading.Event()


class _Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str, str]] = []

    def _add(self, level: str, msg: str) -> None:
        self.lines.append((level, msg, threading.current_thread().name))

    def warn(self, msg: str) -> None:
        self._add("warn", msg)

    def info(self, msg: str) -> None:
        self._add("info", msg)

    def error(self, msg: str) -> None:
        self._add("error", msg)


REFUSED = "Could not enable FIFO RT scheduling policy (refused for the test)"


def _refusing(delay_s: float):
    def configure(priority: int) -> realtime.Scheduling:
        time.sleep(delay_s)
        return realtime.of_thread(warning=REFUSED)

    return configure


def _run(monkeypatch: pytest.MonkeyPatch, delay_s: float, join_s: float) -> tuple[_Log, _Device]:
    monkeypatch.setattr(realtime, "configure_sched_fifo", _refusing(delay_s))
    monkeypatch.setattr(ticks, "JOIN_S", join_s)
    log, device = _Log(), _Device()
    thread = TickThread([Ticked(device, _Clock(), threading.RLock(), None, log)], priority=50)
    try:
        end = time.monotonic() + 5.0
        while (not log.lines or device.passes < 3) and time.monotonic() < end:
            time.sleep(0.01)
    finally:
        thread.stop()
    return log, device


def test_the_starter_logs_a_scheduling_known_in_time(monkeypatch):
    log, device = _run(monkeypatch, delay_s=0.0, join_s=5.0)
    assert log.lines == [("warn", REFUSED, threading.current_thread().name)]
    assert device.passes >= 3


def test_the_tick_thread_logs_it_when_its_starter_stopped_waiting(monkeypatch):
    log, device = _run(monkeypatch, delay_s=0.3, join_s=0.01)
    assert log.lines == [("warn", REFUSED, "hdc_ticks")]
    assert device.passes >= 3


def _os_names() -> set[str]:
    tasks = Path("/proc/self/task")
    names = set()
    for t in tasks.iterdir():
        try:
            names.add((t / "comm").read_text().strip())
        except OSError:  # a thread that ended meanwhile
            continue
    return names


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_the_tick_thread_has_its_os_name(monkeypatch):
    """``top -H`` and the benchmarks find the tick thread by its OS name."""
    monkeypatch.setattr(realtime, "configure_sched_fifo", _refusing(0.0))
    assert ticks.TICK_THREAD not in _os_names()
    thread = TickThread([Ticked(_Device(), _Clock(), threading.RLock(), None, _Log())])
    try:
        end = time.monotonic() + 5.0
        while ticks.TICK_THREAD not in _os_names() and time.monotonic() < end:
            time.sleep(0.01)
        assert ticks.TICK_THREAD in _os_names()
    finally:
        thread.stop()
    assert ticks.TICK_THREAD not in _os_names()
