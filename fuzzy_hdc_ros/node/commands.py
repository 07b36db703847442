"""Command intake: the command subscriptions are taken by the tick thread, not the executor.

Each command topic has two subscriptions (:data:`.qos.COMMANDS`: reliable and best-effort,
keep-last 1), so that publishers of either reliability connect. Neither is handed to the
executor (``HdcNode.subscriptions`` leaves them out): at the start of every pass of the tick
thread, :meth:`CommandIntake.poll` takes the one message each subscription holds. The
middleware's keep-last 1 history drops the excess of a flood, so a flood costs the node's
Python threads nothing per message (rclpy's EventsExecutor queues one task per message it is
told about, without bound, when it cannot keep up), and the command a tick applies is the
latest one received.

The subscriptions have no QoS event handlers (rclpy's default ones warn of an incompatible
publisher, which the reliable one of the pair is for every best-effort publisher): a
handler is a waitable of the node that rclpy's Python executor puts in its wait set, and
with it that executor woke at every message on the topic and rebuilt its wait set, holding
the GIL the tick thread needs (docs/NODE.md, Timing model).

A reliable publisher reaches both subscriptions: a copy (same source time stamp and
publication sequence number as the message applied last) is ignored. Of two different
messages the one sent last (source time stamp) wins; a message older than the one applied
last by less than STALE_NS is stale and ignored (publishers on other machines with clocks
further apart are taken in arrival order).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Float64

from fuzzy_hdc_ros.interface import wire
from fuzzy_hdc_ros.node import qos

#: a message older than the last applied one by less than this (source time stamps) is stale
STALE_NS = 500_000_000


class _Input:
    """One command topic: its subscriptions and the key of the message applied last."""

    def __init__(self, topic: str, subscriptions: list[Any]) -> None:
        self.topic = topic
        self.subscriptions = subscriptions
        self.resolved = subscriptions[0].topic_name
        #: (handle, its take_message) of each subscription, looked up once
        self._takes = [(s.handle, s.handle.take_message) for s in subscriptions]
        self.last: tuple[int, int] | None = None
        self.copies = 0
        self.stale = 0

    def take(self) -> bytes | None:
        """The newest message of the subscriptions that is neither a copy nor stale."""
        best: tuple[bytes, tuple[int, int]] | None = None
        for handle, take in self._takes:
            with handle:  # the handle stays valid while it is taken from
                got = take(Float64, True)
            if got is None:
                continue
            data, info = got
            key = (info["source_timestamp"], info["publication_sequence_number"])
            if key == self.last or (best is not None and key == best[1]):
                self.copies += 1
            elif self.last is not None and 0 < self.last[0] - key[0] < STALE_NS:
                self.stale += 1
            elif best is None or key[0] > best[1][0]:
                best = (data, key)
        if best is None:
            return None
        self.last = best[1]
        return best[0]


class CommandIntake:
    """The command subscriptions of ``topics`` on ``node``; :meth:`poll` hands their new
    messages to the device and to ``record(resolved_topic, data, t_ns)``."""

    def __init__(
        self, node: Node, topics: Sequence[str], record: Callable[[str, bytes, int], None]
    ) -> None:
        self._record = record
        self.inputs = [
            _Input(
                topic,
                [
                    node.create_subscription(
                        Float64,
                        topic,
                        _never_called,
                        qos.command_profile(entity_id),
                        raw=True,
                        qos_overriding_options=qos.overriding(entity_id),
                        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
                    )
                    for entity_id, _profile in qos.COMMANDS
                ],
            )
            for topic in topics
        ]

    @property
    def subscriptions(self) -> list[Any]:
        return [s for i in self.inputs for s in i.subscriptions]

    def poll(self, device: Any, now_ns: int) -> int:
        """Take the new command of each topic into ``device.command`` (received at
        ``now_ns``); how many were taken. Call under the device's lock."""
        n = 0
        for i in self.inputs:
            data = i.take()
            if data is not None:
                device.command(i.topic, wire.command_or_none(data), now_ns)
                self._record(i.resolved, data, now_ns)
                n += 1
        return n

    def counts(self) -> dict[str, int]:
        """Copies and stale messages ignored so far (diagnostics)."""
        return {
            "ignored_command_copies": sum(i.copies for i in self.inputs),
            "stale_commands": sum(i.stale for i in self.inputs),
        }


def _never_called(data: bytes) -> None:
    """The callback of the command subscriptions (no executor calls it)."""
