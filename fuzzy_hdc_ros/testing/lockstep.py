"""The lock-stepped ROS graph of one test (hand-written: rclpy has no lock-step): rclpy's
default context on a random domain, one SingleThreadedExecutor, the test's own ``/clock``,
the devices (:class:`~.hdc_device.HdcDevice`) and the nodes the test adds.

Every node of the context runs on sim time (``-p use_sim_time:=true``), and ``/clock`` is
remapped to a topic of this graph alone (``-r /clock:=<prefix>/clock``), so that no other
graph on the same domain moves its time. :meth:`World.advance` goes from due tick to due
tick; at each one it

1. publishes the tick's instant on ``/clock`` and spins until every sim-time node's clock
   shows it and no callback is ready (the user's timers that came due have run; when only
   the nodes' time sources ran and no node has a sim-time timer, the clock's arrival is
   all there was);
2. runs the tick of every device due then, in this thread (the devices have no tick
   thread): each takes the newest command it holds, steps, and publishes its state;
3. spins until no callback is ready, with every reliable publisher's messages acknowledged
   before each wait, so that what a node publishes in reply (a controller's command) has
   reached its subscribers before the next tick takes it.

So a command computed from tick j's state acts on tick j + 1, on every run and at any load.
Every wait is bounded (:data:`LIMIT_S`).
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable
from typing import Any

from fuzzy_hdc_ros.testing import graph

#: the ROS time of the graph's first instant (ns; ROS time 0 means "no clock yet")
START_NS = 1_000_000_000
#: wall seconds a step may wait for the graph before it fails
LIMIT_S = 30.0
#: ... and after which the clock is published again (``/clock`` is taken best effort)
AGAIN_S = 0.5
#: callbacks one settling may run before the graph is taken to never go quiet
MAX_CALLBACKS = 100_000


class LockStepError(RuntimeError):
    """The graph did not reach the state a step waits for within its bound."""


def label(test_name: str, size: int = 40) -> str:
    """A ROS name token of ``test_name``: letters, digits and single underscores."""
    out = "".join(c if c.isascii() and c.isalnum() else "_" for c in test_name)
    while "__" in out:
        out = out.replace("__", "_")
    out = out.strip("_")[:size].strip("_") or "test"
    return out if not out[0].isdigit() else f"t_{out}"


class World:
    """One test's graph (see the module). ``name``: the test's name (the namespaces start
    with it). Raises RuntimeError when rclpy's default context is already initialized
    (the graph needs its own arguments). Call :meth:`close` once done."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.duration import Duration
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        if rclpy.ok():
            raise RuntimeError(
                "hdc_device: rclpy's default context is already initialized (rclpy.init() "
                "in the test or a fixture); the fixture initializes it itself, on sim time"
            )
        self.prefix = f"/{label(name)}_{random.randrange(1 << 16):04x}"
        self.clock_topic = f"{self.prefix}/clock"
        self.domain = graph.random_domain()
        args = ["--ros-args", "-p", "use_sim_time:=true", "-r", f"/clock:={self.clock_topic}"]
        self.context = graph.fresh_default_context(self.domain, args)
        self.closed = False
        self.now_ns = START_NS
        self.devices: list[Any] = []
        self._nodes: list[Any] = []
        self._closers: list[Callable[[], Any]] = []
        self._acked = Duration(seconds=LIMIT_S)
        try:
            self.executor = SingleThreadedExecutor(context=self.context)
            self.node = rclpy.create_node(
                "hdc_kit",
                namespace=self.prefix,
                context=self.context,
                parameter_overrides=[Parameter("use_sim_time", value=False)],
                start_parameter_services=False,
            )
            self._clock_msg = Clock()
            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
            self._clock = self.node.create_publisher(Clock, "/clock", qos)
        except BaseException:
            graph.end_default_context(self.context)
            raise

    # ------------------------------------------------------------------ nodes
    def namespace(self) -> str:
        """A new device namespace: the prefix, then ``_2``, ``_3``, ... for later devices."""
        n = len(self.devices)
        return self.prefix if n == 0 else f"{self.prefix}_{n + 1}"

    def add(self, node: Any, close: Callable[[], Any] | None = None) -> None:
        """Spin ``node`` from now on, bring its clock to the graph's time and let it take
        what is latched for it (the graph settles: the transient-local messages the other
        nodes hold reach its subscriptions and their callbacks run before this returns);
        ``close`` runs at :meth:`close` (default: ``node.destroy_node``)."""
        if node.context is not self.context:
            raise ValueError(
                f"node {node.get_fully_qualified_name()} is on another rclpy context: create it "
                "without context= (rclpy's default) or with context=dev.context"
            )
        self.executor.add_node(node)
        self._nodes.append(node)
        self._closers.append(close or node.destroy_node)
        self._show(self.now_ns)
        # _show returns once the clocks show the time, which can be before a latched
        # message for the new subscriptions is delivered: settling waits for its
        # acknowledgement, then runs its callback
        self.settle()

    def add_device(self, device: Any) -> None:
        """A device (``node``, ``sync``, ``next_due_ns``, ``tick``) on the graph."""
        self.add(device.node, close=device.close)
        self.devices.append(device)
        device.sync(self.now_ns)

    # ------------------------------------------------------------------ time
    def advance(self, seconds: float) -> int:
        """Advance the graph by ``seconds`` of model time, tick by tick; the ticks run."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"advance: seconds must be finite and >= 0, got {seconds!r}")
        end = self.now_ns + round(seconds * 1e9)
        ticks = 0
        while True:
            for d in self.devices:
                d.sync(self.now_ns)
            due = {d: d.next_due_ns(self.now_ns) for d in self.devices}
            nxt = min(due.values(), default=end + 1)
            if nxt > end:
                break
            self._show(nxt)
            for d, t in due.items():
                if t == nxt:
                    ticks += d.tick(nxt)
            self.settle()
        if self.now_ns < end:
            self._show(end)
        return ticks

    def _show(self, t_ns: int) -> None:
        """Publish ``t_ns`` on ``/clock``; spin until every sim-time node shows it and the
        graph is quiet."""
        self.now_ns = t_ns
        msg = self._clock_msg
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        end = time.monotonic() + LIMIT_S
        again = time.monotonic() + AGAIN_S
        self._clock.publish(msg)
        while True:
            if self._clock_batch():  # only the time sources ran, and no sim-time timer waits
                if self._shown(t_ns):
                    return
            else:
                self.settle()
                if self._shown(t_ns):
                    return
            now = time.monotonic()
            if now > end:
                behind = [n.get_fully_qualified_name() for n in self._lagging(t_ns)]
                raise LockStepError(
                    f"/clock {t_ns} ns did not reach {', '.join(behind)} within {LIMIT_S:g} s"
                )
            if now > again:
                self._clock.publish(msg)
                again = now + AGAIN_S
            else:
                time.sleep(0.0005)

    def _clock_batch(self) -> bool:
        """Run the callbacks of one executor wait; whether they were the nodes' time
        sources alone (the clock's arrival) and no node has a timer on a sim-time clock: then
        nothing else can have become ready, and the step needs no further wait."""
        from rclpy.clock_type import ClockType
        from rclpy.executors import TimeoutException
        from rclpy.time_source import TimeSource

        alone = True
        while True:
            try:
                handler, entity, _node = self.executor.wait_for_ready_callbacks(timeout_sec=0)
            except TimeoutException:
                break
            handler()
            exc = handler.exception()
            if exc is not None:
                raise exc
            owner = getattr(getattr(entity, "callback", None), "__self__", None)
            alone = alone and isinstance(owner, TimeSource)
        return alone and not any(
            t.clock.clock_type == ClockType.ROS_TIME for n in self._nodes for t in n.timers
        )

    def _lagging(self, t_ns: int) -> list[Any]:
        out = []
        for n in self._nodes:
            clock = n.get_clock()
            if clock.ros_time_is_active and clock.now().nanoseconds != t_ns:
                out.append(n)
        return out

    def _shown(self, t_ns: int) -> bool:
        return not self._lagging(t_ns)

    def settle(self) -> int:
        """Run callbacks until a wait finds none ready, every reliable publisher's messages
        acknowledged before each wait; how many ran."""
        from rclpy.executors import TimeoutException

        ex, ran, batch = self.executor, 0, 0
        publishers = [p for n in self._nodes for p in n.publishers]
        self._wait_acked(publishers)
        while True:
            try:
                handler, _entity, _node = ex.wait_for_ready_callbacks(timeout_sec=0)
            except TimeoutException:  # the wait's batch is done (a fresh one: nothing)
                if batch == 0:
                    return ran
                batch = 0
                self._wait_acked(publishers)  # what the batch published, before the next wait
                continue
            handler()
            exc = handler.exception()
            if exc is not None:
                raise exc
            ran += 1
            batch += 1
            if ran > MAX_CALLBACKS:
                raise LockStepError(f"the graph ran {ran} callbacks in one step and is not quiet")

    def _wait_acked(self, publishers: list[Any]) -> None:
        for p in publishers:
            if not p.wait_for_all_acked(self._acked):
                raise LockStepError(
                    f"{p.topic_name}: a subscriber did not acknowledge within {LIMIT_S:g} s"
                )

    # ------------------------------------------------------------------ teardown
    def close(self) -> None:
        """Stop the executor, close every device and node (the latest first), destroy the
        graph's node and shut the context down; once."""
        if self.closed:
            return
        self.closed = True
        errors: list[BaseException] = []
        try:
            self.executor.shutdown(timeout_sec=1.0)
            for close in reversed(self._closers):
                try:
                    close()
                except Exception as exc:  # close the others first
                    errors.append(exc)
            self.node.destroy_node()
        finally:
            graph.end_default_context(self.context)
        if errors:
            raise errors[0]
