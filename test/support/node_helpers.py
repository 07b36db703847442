"""Helpers for the node tests: ``HdcNode`` beside a probe on a fresh graph
(fuzzy_hdc_ros.testing.graph), the bounds of a message, and the scheduling the OS reports."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from fuzzy_hdc_ros.testing.graph import ProbeGraph


class Graph(ProbeGraph):
    """``HdcNode`` in namespace ``/t`` (``node``) and a probe there too, on one executor of
    a fresh context (:class:`ProbeGraph`: ``listen``, ``publisher``, ``call``, waits)."""

    def __init__(self, overrides: dict[str, Any] | None = None) -> None:
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.node.node import HdcNode

        super().__init__("probe", namespace="/t")
        params = [Parameter(k, value=v) for k, v in (overrides or {}).items()]
        try:
            self.node = HdcNode(context=self.context, namespace="/t", parameter_overrides=params)
        except BaseException:
            self.close()
            raise
        self.add(self.node, close=self._close_node)

    def _close_node(self) -> None:
        self.node.close()
        self.node.destroy_node()


def bounds(msg: Any) -> Any:
    """(K, 2) array of a bounds message."""
    import numpy as np

    k = msg.layout.dim[0].size
    return np.asarray(msg.data, dtype=float).reshape(k, 2)


def hdc_or_skip() -> Any:
    """The hdc ModelSpec, or skip with the reason."""
    import pytest

    from fuzzy_hdc_ros.models import registry

    try:
        return registry.get("hdc")
    except Exception as exc:
        pytest.skip(f"hdc model is not registered yet ({exc}); runs after the merge")


def nested(x: Any) -> bool:
    """Whether the cuts in ``x`` (``(..., K, 2)``: lower and upper bound per level) are
    ordered and nested, each inside the one below it."""
    import numpy as np

    lo, hi = x[..., 0], x[..., 1]
    return bool(
        np.all(lo <= hi) and np.all(np.diff(lo, axis=-1) >= 0) and np.all(np.diff(hi, axis=-1) <= 0)
    )


def fifo_allowed() -> bool:
    """Whether this process may set SCHED_FIFO (tried in a throwaway thread)."""
    import threading

    ok: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            ok.append(True)
        except (AttributeError, OSError):
            ok.append(False)

    th = threading.Thread(target=probe)
    th.start()
    th.join()
    return ok[0]


def needs_fifo(test: Callable) -> Callable:
    """Skip ``test`` where this process may not use SCHED_FIFO."""
    import pytest

    reason = "this process may not use SCHED_FIFO (no CAP_SYS_NICE/rtprio)"
    return pytest.mark.skipif(not fifo_allowed(), reason=reason)(test)


def sched_policy(tid: int) -> tuple[int, int]:
    """(policy without the reset-on-fork flag, real-time priority) the OS reports for tid."""
    policy = os.sched_getscheduler(tid) & ~os.SCHED_RESET_ON_FORK
    return policy, os.sched_getparam(tid).sched_priority
