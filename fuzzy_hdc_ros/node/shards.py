"""``hdc_multi --processes N``: the cylinders split over N processes, the first hosting its
share and starting the others as its children (one interpreter each: a tick's Python and its
publishing hold the GIL, so one process runs them on one core at a time).

A child dies with its parent (``PR_SET_PDEATHSIG`` on Linux); the parent stops its children
when it stops (SIGINT, at most :data:`STOP_S` each, then SIGKILL) and stops itself when a
child ends.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.host import usable_cores

#: seconds a child gets to stop after SIGINT before SIGKILL
STOP_S = 10.0
#: ``prctl`` option: the signal a process gets when its parent thread ends (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


def process_count(value: str, count: int) -> int:
    """``--processes``: ``auto`` (one per usable core, at most one per cylinder) or an
    integer >= 1 (at most ``count`` are used)."""
    if value == "auto":
        return max(1, min(count, usable_cores()))
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise InvalidInputError(f"--processes must be auto or an integer >= 1, got {value!r}")
    return min(n, count)


def split(count: int, processes: int) -> list[tuple[int, int]]:
    """``(first, n)`` of each process: cylinders ``first`` .. ``first + n - 1`` (numbered
    from 1), contiguous and as even as possible, the larger shares first."""
    base, extra = divmod(count, processes)
    out, first = [], 1
    for i in range(processes):
        n = base + (i < extra)
        out.append((first, n))
        first += n
    return out


def die_with_parent(parent: int) -> None:
    """SIGTERM when the parent ends (Linux; elsewhere nothing), and an exit now if it has
    ended already (it may have before the call)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:
        raise SystemExit(0)


class Children:
    """The child processes of the parent's other shares. ``commands``: one argv each.
    ``on_exit`` is set (by a watcher thread) when a child ends before :meth:`stop`."""

    def __init__(self, commands: Sequence[Sequence[str]], on_exit: threading.Event) -> None:
        self._stopping = False
        self.codes: list[int | None] = [None] * len(commands)
        self.procs: list[subprocess.Popen] = []
        self._watchers: list[threading.Thread] = []
        try:
            for i, cmd in enumerate(commands):
                proc = subprocess.Popen(list(cmd), stdin=subprocess.DEVNULL)
                self.procs.append(proc)
                t = threading.Thread(target=self._watch, args=(i, proc, on_exit),
                                     name=f"shard{i + 2}", daemon=True)  # fmt: skip
                t.start()
                self._watchers.append(t)
        except BaseException:
            self.stop()
            raise

    def _watch(self, i: int, proc: subprocess.Popen, on_exit: threading.Event) -> None:
        self.codes[i] = proc.wait()
        if not self._stopping:
            on_exit.set()

    def failed(self) -> tuple[int, int] | None:
        """``(index, exit code)`` of the first child that ended with a non-zero code."""
        for i, code in enumerate(self.codes):
            if code:
                return i, code
        return None

    def stop(self) -> None:
        """SIGINT to every child still running, SIGKILL after :data:`STOP_S`."""
        self._stopping = True
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in self.procs:
            try:
                p.wait(timeout=STOP_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=STOP_S)
        for t in self._watchers:
            t.join(timeout=STOP_S)


def child_command(
    own: Sequence[str], ros_args: Sequence[str], first: int, n: int, parent: int
) -> list[str]:
    """The argv of the child that hosts cylinders ``first`` .. ``first + n - 1``: the parent's
    own options (``own``, without the program name), the share after them (argparse takes
    the last ``--count`` and ``--processes``), then the parent's ROS arguments."""
    share = ["--count", str(n), "--first", str(first), "--processes", "1"]
    return [sys.executable, "-m", "fuzzy_hdc_ros.node.multi", *own, *share,
            "--parent", str(parent), *ros_args]  # fmt: skip
