"""The one place that picks an rclpy executor (rclpy's EventsExecutor is experimental), and
the spin loop and signal handling the entry points share."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


def make_executor(kind: str, ctx: Any) -> Any:
    """``events``: rclpy's C++ EventsExecutor (``rclpy.experimental``; commands reach the
    node faster than with the Python executor, which also competes more with the tick
    thread for the GIL); ``single_threaded``, or events where rclpy has none: rclpy's
    SingleThreadedExecutor."""
    from rclpy.executors import SingleThreadedExecutor

    if kind == "events":
        try:
            from rclpy.experimental.events_executor import EventsExecutor

            return EventsExecutor(context=ctx)
        except (ImportError, AttributeError):
            pass
    return SingleThreadedExecutor(context=ctx)


@contextlib.contextmanager
def signals_set(stop: threading.Event) -> Iterator[None]:
    """SIGINT and SIGTERM set ``stop`` while inside (main thread only; elsewhere nothing is
    installed), and the previous handlers come back on exit."""
    old: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, lambda signum, frame: stop.set())
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def spin_until_stopped(executor: Any, stop: threading.Event, ctx: Any) -> None:
    """Spin ``executor`` until ``stop`` is set or ``ctx`` shuts down, then shut it down."""
    try:
        while not stop.is_set() and ctx.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown(timeout_sec=1.0)
