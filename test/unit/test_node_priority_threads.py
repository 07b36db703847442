"""Real-time scheduling without a node: a thread the tick thread starts gets normal
scheduling back, and a real-time thread always rests between passes."""

from __future__ import annotations

import os
import threading

from node_helpers import needs_fifo
from node_helpers import sched_policy as _policy

from fuzzy_hdc_ros.node import realtime


@needs_fifo
def test_a_thread_started_by_a_real_time_thread_gets_normal_scheduling():
    """The attainable set's worker pool is started from the tick thread: it must not
    inherit SCHED_FIFO."""
    seen: dict[str, tuple[int, int]] = {}

    def child() -> None:
        seen["child"] = _policy(threading.get_native_id())

    def parent() -> None:
        got = realtime.configure_sched_fifo(3)
        seen["parent"] = _policy(got.native_id)
        th = threading.Thread(target=child)
        th.start()
        th.join()

    th = threading.Thread(target=parent)
    th.start()
    th.join()
    assert seen == {"parent": (os.SCHED_FIFO, 3), "child": (os.SCHED_OTHER, 0)}


def test_a_real_time_thread_always_rests_between_passes():
    """A normal thread sleeps until the next tick; a real-time one also when it is behind
    (at least MIN_REST_S, and a tenth of the pass it ran)."""
    assert realtime.rest_s(0.0, 0.05, realtime=False) == 0.0
    assert realtime.rest_s(0.0007, 0.0003, realtime=False) == 0.0007
    assert realtime.rest_s(0.0007, 0.0003, realtime=True) == 0.0007  # on time: unchanged
    assert realtime.rest_s(0.0, 0.0, realtime=True) >= realtime.MIN_REST_S > 0
    assert realtime.rest_s(0.0, 2.0, realtime=True) >= 0.2
