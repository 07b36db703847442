"""Real-time scheduling of the tick thread (parameter ``thread_priority``).

As ros2_control's controller_manager does for its update loop: the thread that runs the
ticks asks for SCHED_FIFO at the given priority (1 to 99; 0: normal scheduling); when the
OS refuses (no CAP_SYS_NICE or rtprio limit, or not Linux), it gets one warning and goes on
with the scheduling it has. ``SCHED_RESET_ON_FORK`` is asked for too, so that a thread the
tick thread starts (the attainable set's worker pool) gets normal scheduling.

A SCHED_FIFO thread that never sleeps would keep every normal thread off its core: the
tick thread sleeps between passes (:func:`rest_s`), each pass runs at most
``max_catch_up_ticks`` ticks, and Linux's RT throttling (``sched_rt_runtime_us``) is the
backstop (docs/NODE.md, Timing model).
"""

from __future__ import annotations

import os
import sys
import threading
from dataclasses import dataclass

#: the range of ``thread_priority`` (SCHED_FIFO's on Linux; 0: off)
MAX_PRIORITY = 99
#: how to let a process use SCHED_FIFO (as ros2_control's controller_manager docs say)
HOW_TO_ALLOW = (
    "allow it with the capability CAP_SYS_NICE (docker run --cap-add=sys_nice "
    "--ulimit rtprio=99) or an rtprio limit for the user in /etc/security/limits.conf "
    "(e.g. '@realtime hard rtprio 99'), or set thread_priority to 0"
)
#: a real-time thread that is behind sleeps at least this long between passes (s)
MIN_REST_S = 1e-4
#: ... and at least this fraction of the time its pass took: at most about 90 % of a core
REST_FRACTION = 0.1

_NAMES = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH",
                                        "SCHED_IDLE") if hasattr(os, n)}  # fmt: skip


@dataclass(frozen=True)
class Scheduling:
    """What a thread got: its native id, policy name (``SCHED_FIFO``, ``SCHED_OTHER``,
    or ``unknown`` where the OS does not tell), its real-time priority (0: none) and the
    warning when the priority asked for was refused ('' otherwise)."""

    native_id: int
    policy: str
    priority: int
    warning: str = ""

    @property
    def realtime(self) -> bool:
        return self.policy in ("SCHED_FIFO", "SCHED_RR")


def of_thread(native_id: int = 0, warning: str = "") -> Scheduling:
    """The scheduling of thread ``native_id`` (0: the calling thread)."""
    tid = native_id or threading.get_native_id()
    try:
        policy = os.sched_getscheduler(tid) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
        priority = os.sched_getparam(tid).sched_priority
    except (AttributeError, OSError):  # not Linux, or the thread is gone
        return Scheduling(tid, "unknown", 0, warning)
    return Scheduling(tid, _NAMES.get(policy, str(policy)), int(priority), warning)


def configure_sched_fifo(priority: int) -> Scheduling:
    """Set the calling thread to SCHED_FIFO at ``priority`` (0: leave it as it is); what it
    got, with the one-line warning when the OS refused."""
    if priority <= 0:
        return of_thread()
    warning = ""
    try:
        flags = getattr(os, "SCHED_RESET_ON_FORK", 0)
        os.sched_setscheduler(0, os.SCHED_FIFO | flags, os.sched_param(priority))
    except AttributeError:
        warning = f"not available on {sys.platform}"
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        warning = f"error number <{exc.errno}>({reason})" if exc.errno else reason
    if warning:
        warning = (
            f"Could not enable FIFO RT scheduling policy with priority {priority} for the "
            f"tick thread: {warning}; it runs with normal scheduling: {HOW_TO_ALLOW}"
        )
    return of_thread(warning=warning)


def rest_s(wait_s: float, busy_s: float, realtime: bool) -> float:
    """How long the tick thread sleeps after a pass: ``wait_s`` until the next tick is due;
    a real-time thread at least MIN_REST_S and REST_FRACTION of its pass (``busy_s``)."""
    if not realtime:
        return wait_s
    return max(wait_s, MIN_REST_S, REST_FRACTION * busy_s)
