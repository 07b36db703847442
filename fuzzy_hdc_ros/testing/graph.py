"""Utilities for tests on a live rclpy graph: a fresh ``Context`` on a random domain with
localhost discovery, spinning until a condition holds, waiting until publishers and
subscriptions match, and a teardown that ends with ``try_shutdown``.

Every wait has a limit and returns the condition's last value (the test asserts it with its
own message); only :class:`ProbeGraph`'s ``publisher`` and ``call`` raise ``TimeoutError``,
because they cannot return what they were asked for. rclpy is imported on first use.
"""

from __future__ import annotations

import os
import random
import time
from collections.abc import Callable, Mapping
from typing import Any

#: domain ids drawn for a test graph (other graphs may run on this machine)
DOMAINS = (1, 200)
#: seconds a wait gives its condition unless told otherwise
LIMIT = 30.0
#: seconds one ``spin_once`` waits for work
STEP = 0.02
#: how far DDS discovery reaches (rcl reads it at init)
DISCOVERY = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def random_domain() -> int:
    """A domain id from :data:`DOMAINS`."""
    return random.randint(*DOMAINS)


def process_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment (``base``, default ``os.environ``) for a process on ``domain_id`` with
    localhost discovery."""
    env = dict(os.environ if base is None else base)
    env.update(DISCOVERY, ROS_DOMAIN_ID=str(domain_id))
    return env


def fresh_context(domain_id: int | None = None, args: list[str] | None = None) -> Any:
    """A new, initialized rclpy ``Context`` on ``domain_id`` (a random one by default),
    discovering on this machine only; ``args`` as for ``rclpy.init`` (``--ros-args ...``)."""
    import rclpy

    os.environ.update(DISCOVERY)
    ctx = rclpy.Context()
    domain = random_domain() if domain_id is None else domain_id
    rclpy.init(args=args, context=ctx, domain_id=domain)
    return ctx


def wait_until(cond: Callable[[], Any], limit: float = LIMIT, step: float = 0.01) -> bool:
    """Poll ``cond`` every ``step`` s until it holds or ``limit`` s pass (for conditions
    outside an executor: a process, a thread, a file); returns whether it holds."""
    end = time.monotonic() + limit
    while not cond():
        if time.monotonic() >= end:
            return bool(cond())
        time.sleep(step)
    return True


def spin_until(executor: Any, cond: Callable[[], Any], limit: float = LIMIT) -> bool:
    """Spin ``executor`` until ``cond`` holds or ``limit`` s pass; returns whether it holds."""
    end = time.monotonic() + limit
    while not cond():
        if time.monotonic() >= end:
            return bool(cond())
        executor.spin_once(timeout_sec=STEP)
    return True


def spin_for(executor: Any, seconds: float) -> None:
    """Spin ``executor`` for ``seconds``: the window of a check that something does *not*
    happen (a paused device publishes nothing, a stopped clock runs no tick)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(STEP, max(end - time.monotonic(), 0.0)))


def spin_until_quiet(executor: Any, box: list, quiet: float = 0.5, limit: float = LIMIT) -> bool:
    """Spin until nothing has been appended to ``box`` for ``quiet`` s (what was in flight
    has arrived; a loaded machine delivers it late), at most ``limit`` s."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        n = len(box)
        left = min(quiet, max(end - time.monotonic(), 0.0))
        spin_until(executor, lambda n=n: len(box) > n, left)
        if len(box) == n:
            return True
    return False


def matched(endpoint: Any) -> int:
    """How many endpoints ``endpoint`` has matched: subscriptions of a publisher, publishers
    of a subscription."""
    count = getattr(endpoint, "get_subscription_count", None) or endpoint.get_publisher_count
    return count()


def wait_matched(executor: Any, *endpoints: Any, count: int = 1, limit: float = LIMIT) -> bool:
    """Spin until every publisher and subscription in ``endpoints`` has matched at least
    ``count`` peers (publish only then: DDS drops what goes out before)."""
    return spin_until(executor, lambda: all(matched(e) >= count for e in endpoints), limit)


def wait_acked(*publishers: Any, limit: float = LIMIT) -> bool:
    """Until every message of reliable ``publishers`` is acknowledged by every matched
    subscription (their middleware holds it; the taking process may not have run its
    callback yet)."""
    from rclpy.duration import Duration

    end = time.monotonic() + limit
    return all(
        p.wait_for_all_acked(Duration(seconds=max(end - time.monotonic(), 0.0))) for p in publishers
    )


def call(executor: Any, client: Any, request: Any, limit: float = LIMIT) -> Any:
    """The response of ``client`` to ``request`` (the service discovered first), or None
    when there is none within ``limit`` s."""
    end = time.monotonic() + limit
    if not spin_until(executor, client.service_is_ready, limit):
        return None
    future = client.call_async(request)
    if not spin_until(executor, future.done, max(end - time.monotonic(), 0.0)):
        client.remove_pending_request(future)
        return None
    return future.result()


class ProbeGraph:
    """A fresh context (:func:`fresh_context`), a probe node on it and a
    SingleThreadedExecutor spinning the probe and the nodes :meth:`add` gives it.

    Use it as a context manager or call :meth:`close`; the executor is not used after
    that.
    """

    def __init__(
        self, name: str = "probe", *, domain_id: int | None = None, namespace: str | None = None
    ) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain = random_domain() if domain_id is None else domain_id
        self.context = fresh_context(self.domain)
        self.probe = rclpy.create_node(
            f"{name}_{random.randrange(1 << 16)}",
            context=self.context,
            namespace=namespace,
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.probe)
        self.got: dict[str, list] = {}
        self._closers: list[Callable[[], Any]] = []
        self.closed = False

    def __enter__(self) -> ProbeGraph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def add(self, *nodes: Any, close: Callable[[], Any] | None = None) -> None:
        """Spin ``nodes`` too; ``close`` (their own clean-up) runs in :meth:`close`, after
        the executor has stopped and before the context shuts down."""
        for node in nodes:
            self.executor.add_node(node)
        if close is not None:
            self._closers.append(close)

    def spin_until(self, cond: Callable[[], Any], limit: float = LIMIT) -> bool:
        return spin_until(self.executor, cond, limit)

    def spin_for(self, seconds: float) -> None:
        spin_for(self.executor, seconds)

    def wait_matched(self, *endpoints: Any, count: int = 1, limit: float = LIMIT) -> bool:
        return wait_matched(self.executor, *endpoints, count=count, limit=limit)

    def listen(self, topic: str, msg_type: type, qos: Any = 50) -> list:
        """A list that the probe's new subscription to ``topic`` appends every message to
        (also in ``got[topic]``)."""
        box: list = []
        self.got[topic] = box
        self.probe.create_subscription(msg_type, topic, box.append, qos)
        return box

    def publisher(
        self, msg_type: type, topic: str, qos: Any = 10, *, subscribers: int = 1,
        limit: float = LIMIT,
    ) -> Any:  # fmt: skip
        """A probe publisher on ``topic``, returned once ``subscribers`` subscriptions
        matched it."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        if not self.wait_matched(pub, count=subscribers, limit=limit):
            raise TimeoutError(f"{topic}: {matched(pub)} of {subscribers} subscriptions matched")
        return pub

    def call(self, srv_type: type, name: str, request: Any, limit: float = LIMIT) -> Any:
        """The response of service ``name`` to ``request``."""
        client = self.probe.create_client(srv_type, name)
        try:
            response = call(self.executor, client, request, limit)
        finally:
            self.probe.destroy_client(client)
        if response is None:
            raise TimeoutError(f"{name}: no response within {limit} s")
        return response

    def close(self) -> None:
        """Stop the executor, run the clean-ups of :meth:`add`, destroy the probe and shut
        the context down (``try_shutdown``); once."""
        if self.closed:
            return
        self.closed = True
        try:
            self.executor.shutdown(timeout_sec=1.0)
            for close in reversed(self._closers):
                close()
            self.probe.destroy_node()
        finally:
            self.context.try_shutdown()
