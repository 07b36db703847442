"""Helpers for the node tests: a fresh context per test, the node and a test node in one
executor, and waiting without timing assertions (generous limits only)."""

from __future__ import annotations

import os
import random
import time
from collections.abc import Callable
from typing import Any

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


class Graph:
    """``HdcNode`` (namespace ``/t``) and a probe node on one SingleThreadedExecutor."""

    def __init__(self, overrides: dict[str, Any] | None = None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from fuzzy_hdc_ros.node.node import HdcNode

        self.domain = random.randint(1, 200)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        params = [Parameter(k, value=v) for k, v in (overrides or {}).items()]
        self.node = HdcNode(context=self.ctx, namespace="/t", parameter_overrides=params)
        self.probe = rclpy.create_node(
            f"probe_{random.randrange(1 << 16)}", context=self.ctx, namespace="/t"
        )
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.got: dict[str, list] = {}

    def listen(self, topic: str, msg_type: type, qos: Any = 50) -> list:
        box: list = []
        self.got[topic] = box
        self.probe.create_subscription(msg_type, topic, box.append, qos)
        return box

    def spin_until(self, cond: Callable[[], bool], limit: float = 20.0) -> bool:
        end = time.monotonic() + limit
        while time.monotonic() < end:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return cond()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def publisher(self, msg_type: type, topic: str) -> Any:
        pub = self.probe.create_publisher(msg_type, topic, 10)
        assert self.spin_until(lambda: pub.get_subscription_count() >= 1)
        return pub

    def call(self, srv_type: type, name: str, request: Any) -> Any:
        client = self.probe.create_client(srv_type, name)
        assert self.spin_until(client.service_is_ready)
        future = client.call_async(request)
        assert self.spin_until(future.done)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.close()
        self.node.destroy_node()
        self.probe.destroy_node()
        self.ctx.try_shutdown()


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
