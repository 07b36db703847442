"""The unit lane: a test here starts no process, creates no rclpy context and opens no
network socket, in its fixtures too. Each of these fails the test at once (LaneError), so
a test that needs one of them goes to test/integration."""

from __future__ import annotations

import _posixsubprocess
import contextlib
import os
import socket
import subprocess
from collections.abc import Iterator

import pytest


class LaneError(RuntimeError):
    """A unit test did what only an integration test may do."""


def _refused(what: str):
    def refuse(*_args, **_kwargs):
        raise LaneError(f"a unit test {what}: move it to test/integration")

    return refuse


def _local_only(method):
    def guarded(self, address, *args):
        if self.family in (socket.AF_INET, socket.AF_INET6):
            raise LaneError(f"a unit test opened a network socket ({address}): move it to "
                            "test/integration")  # fmt: skip
        return method(self, address, *args)

    return guarded


@contextlib.contextmanager
def _unit_lane() -> Iterator[None]:
    import rclpy.context

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(subprocess.Popen, "_execute_child", _refused("started a process"))
        mp.setattr(_posixsubprocess, "fork_exec", _refused("started a process"))
        for name in ("fork", "forkpty", "posix_spawn", "posix_spawnp", "system"):
            mp.setattr(os, name, _refused("started a process"))
        mp.setattr(rclpy.context.Context, "init", _refused("initialized an rclpy context"))
        mp.setattr(socket.socket, "connect", _local_only(socket.socket.connect))
        mp.setattr(socket.socket, "bind", _local_only(socket.socket.bind))
        yield


def pytest_sessionstart(session: pytest.Session) -> None:
    """matplotlib builds its font cache on first use by running ``fc-list``: build it here,
    outside the lane's guard, so that a fresh machine's first plot is no process start."""
    import matplotlib.font_manager  # noqa: F401


# setup, call and teardown of each test here (module and session fixtures are set up and
# torn down inside these phases too)
@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    with _unit_lane():
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    with _unit_lane():
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None):
    with _unit_lane():
        return (yield)
