"""The node's one output: :meth:`Output.send` publishes serialized messages and records them
in the same call (and :meth:`Output.record` records a received command)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.publisher import Publisher
from rclpy.subscription import Subscription

from fuzzy_hdc_ros.device.config import Config
from fuzzy_hdc_ros.device.outputs import Channel
from fuzzy_hdc_ros.device.recording import Recorder, custom_data


def fast_publish(pub: Publisher) -> Any:
    """The publisher's publish-serialized-bytes call: ``Publisher.handle.publish_raw``
    (``Publisher.publish`` also checks the type and takes the handle's context per call;
    docs/NODE.md has the measurement), else ``Publisher.publish`` of a bytes copy. The node
    stops its tick thread before it destroys the publishers."""
    raw = getattr(pub.handle, "publish_raw", None)  # takes bytes and bytearray
    return raw if callable(raw) else lambda data: pub.publish(bytes(data))


def _kept(msgs: list) -> list[bytes]:
    """Immutable copies of reused buffers (bytes stay themselves: ``bytes(b) is b``)."""
    return [m if type(m) is bytes else bytes(m) for m in msgs]


class Output:
    """Publishers by device topic name (``topic`` of a :class:`Channel`) and an optional
    recorder. Topic names and publish calls are looked up once."""

    def __init__(self, publishers: Mapping[str, Publisher], recorder: Recorder | None) -> None:
        self.recorder = recorder
        self._publish = {name: fast_publish(p) for name, p in publishers.items()}
        self._resolved = {name: p.topic_name for name, p in publishers.items()}
        self._groups: dict[tuple[str, ...], tuple[str, ...]] = {}
        #: a tick's head, published and not yet recorded: (t_ns, names, msgs)
        self._head: tuple[int, tuple[str, ...], list[bytes]] | None = None

    def send(self, t_ns: int, names: Sequence[str], msgs: list) -> None:
        """Publish ``msgs[i]`` on ``names[i]`` and record them all, stamped ``t_ns`` (after
        a head of the same stamp, as one group with it). ``msgs`` may be buffers that the
        caller rewrites afterwards (a tick's, :class:`~.outputs.TickMessages`): they are
        published as they are and copied only for the recorder."""
        self._publish_all(names, msgs)
        rec = self.recorder
        if rec is None:
            return
        msgs = _kept(msgs)
        head = self._head
        if head is not None and head[0] == t_ns:  # the tick's state after its head
            self._head = None
            rec.write_group(self._resolve(head[1] + tuple(names)), head[2] + msgs, t_ns)
            return
        self._flush_head()
        rec.write_group(self._resolve(names), msgs, t_ns)

    def send_head(self, t_ns: int, names: Sequence[str], msgs: list) -> None:
        """Publish a tick's head now; it is recorded with what :meth:`send` gets next (the
        tick's state; alone when the tick published none)."""
        self._publish_all(names, msgs)
        if self.recorder is not None:
            self._flush_head()
            self._head = (t_ns, tuple(names), _kept(msgs))

    def _publish_all(self, names: Sequence[str], msgs: list) -> None:
        publish = self._publish
        for name, msg in zip(names, msgs, strict=True):
            publish[name](msg)

    def record(self, topic: str, data: bytes, t_ns: int) -> None:
        """Record a received message (``topic``: its resolved name)."""
        if self.recorder is not None:
            self._flush_head()
            self.recorder.write(topic, data, t_ns)

    def _flush_head(self) -> None:
        head, self._head = self._head, None
        if head is not None and self.recorder is not None:
            self.recorder.write_group(self._resolve(head[1]), head[2], head[0])

    def _resolve(self, names: Sequence[str]) -> tuple[str, ...]:
        key = tuple(names)
        got = self._groups.get(key)
        if got is None:
            got = self._groups[key] = tuple(self._resolved[n] for n in key)
        return got

    def close(self, final_data: dict[str, str] | None = None) -> str | None:
        """Finalize the recording (idempotent), with ``final_data`` in its ``custom_data``;
        its error, if one was not reported yet."""
        self._flush_head()
        rec, self.recorder = self.recorder, None
        if rec is None:
            return None
        rec.close(final_data)
        err = rec.failure()
        return err if err and not rec.reported else None


def open_recorder(
    cfg: Config,
    channels: Sequence[Channel],
    publishers: Mapping[str, Publisher],
    subscriptions: Sequence[tuple[Channel, Subscription]],
) -> Recorder | None:
    """The recorder of ``record_path`` (None when empty) with every published and received
    topic added; a recorder that could not open carries its ``error``."""
    path = str(cfg.values["record_path"])
    if not path:
        return None
    v = cfg.values
    compression, overwrite = str(v["record_compression"]), bool(v["record_overwrite"])
    rec = Recorder(path, compression, custom_data(cfg), overwrite=overwrite)
    if rec.error:
        return rec
    for c in channels:
        p = publishers[c.topic]
        rec.add_topic(p.topic_name, c.type, p.qos_profile, latched=c.latched)
    for c, s in subscriptions:
        rec.add_topic(s.topic_name, c.type, s.qos_profile)
    return rec
