"""A steady tick of the device as the node runs it (config/hdc.yaml at 1 kHz, K = 11, every
tick published through :class:`~fuzzy_hdc_ros.node.output.Output`) keeps nothing that
outlives it (measured with tracemalloc) and builds no message (it publishes the same
buffers every tick). The reused buffers carry the same bytes as the immutable messages of
a device without reuse, and the recorder gets copies that later ticks leave alone."""

from __future__ import annotations

import tracemalloc

import numpy as np
import yaml
from repo_files import REPO

from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.device.params_file import flatten
from fuzzy_hdc_ros.interface import topics
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.node.output import Output

T0 = 1_000 * 1_000_000_000
#: the measured ticks: anything a tick kept would leave at least one block per tick behind;
#: numba's dispatcher still fills caches of its own for a while after the warm-up (some
#: tens of blocks in all)
TICKS = 2000


class _Publisher:
    """What Output uses of an rclpy publisher: ``handle.publish_raw`` and ``topic_name``;
    it keeps the last object published, or with ``copy`` the bytes of each as published."""

    def __init__(self, name: str, copy: bool) -> None:
        self.sent: list[bytes] = []
        self.types: set[type] = set()
        self.last = None
        self.copy = copy
        self.handle = self
        self.topic_name = f"/fuzzy_hdc/{name}"

    def publish_raw(self, data) -> None:
        self.last = data
        if self.copy:
            self.types.add(type(data))
            self.sent.append(bytes(data))


class _Recorder:
    def __init__(self) -> None:
        self.groups: list = []

    def write_group(self, names, data, t_ns) -> None:
        self.groups.append((names, data, t_ns))


def _values() -> dict:
    doc = yaml.safe_load((REPO / "config" / "hdc.yaml").read_text())
    values = flatten(next(iter(doc.values()))["ros__parameters"])
    values.update(rate_hz=1000.0, command_timeout=0.0, publish_every=1)
    return values


def _node_device(copy: bool, recorder=None, reuse: bool = True):
    t = [T0]
    dev = Device(registry.get("hdc"), _values(), clock=lambda: t[0], steady=lambda: t[0])
    pubs = {c.topic: _Publisher(c.topic, copy) for c in dev.outputs}
    out = Output(pubs, recorder)
    dev.start(out.send, out.send_head, reuse=reuse)
    period = round(dev.cfg.period * 1e9)

    def run(n: int) -> None:
        for i in range(n):
            t[0] += period
            assert _tick(dev, t[0], 0.4 * np.sin(i * 1e-3)) == 1, dev.fault

    dev.tick(t[0])
    return dev, pubs, run


def _tick(dev: Device, now_ns: int, u: float) -> int:
    """A command, then the tick (the lines :func:`_ours` keeps)."""
    dev.command(topics.VALVE_VOLTAGE, u, now_ns)
    return dev.tick(now_ns)


_TICK_LINES = range(_tick.__code__.co_firstlineno + 2, _tick.__code__.co_firstlineno + 4)


def _ours(snapshot: tracemalloc.Snapshot) -> tracemalloc.Snapshot:
    """The blocks allocated inside :func:`_tick` (not by threads that other tests of the
    same process left running: tracemalloc traces everything)."""
    keep = [tracemalloc.Filter(True, __file__, n, all_frames=True) for n in _TICK_LINES]
    return snapshot.filter_traces(keep)


def _grown(after: tracemalloc.Snapshot, before: tracemalloc.Snapshot) -> tuple[int, int, str]:
    """(bytes, blocks) allocated inside the ticks between the two and still alive, and the
    three lines that allocated most of them (for the failure message)."""
    now, then = _ours(after), _ours(before)
    diff = now.compare_to(then, "filename")
    top = sorted(now.compare_to(then, "lineno"), key=lambda d: -d.count_diff)
    where = "; ".join(f"{d.traceback[0]}: {d.count_diff} blocks" for d in top[:3])
    return sum(d.size_diff for d in diff), sum(d.count_diff for d in diff), where


def test_a_steady_tick_keeps_nothing_and_builds_no_message():
    dev, pubs, run = _node_device(copy=False)
    run(3000)  # warm-up: every buffer, cache and free list in place
    ticked = (*dev._messages.head_topics, *dev._messages.state_topics)
    published = [pubs[name].last for name in ticked]
    tracemalloc.start(32)
    try:
        run(50)
        before = tracemalloc.take_snapshot()
        run(TICKS)
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    size, blocks, where = _grown(after, before)
    assert blocks < TICKS / 4, f"{blocks} blocks ({size} B) left behind by {TICKS} ticks: {where}"
    # every tick published the same objects: the device's buffers, patched in place
    now = [pubs[name].last for name in ticked]
    assert all(type(m) is bytearray for m in now)
    assert all(a is b for a, b in zip(published, now, strict=True))


def test_reused_buffers_carry_the_bytes_of_immutable_messages():
    dev, pubs, run = _node_device(copy=True)
    _ref, ref_pubs, ref_run = _node_device(copy=True, reuse=False)
    run(40)
    ref_run(40)
    ticked = (*dev._messages.state_topics, *dev._messages.head_topics)
    for name, pub in pubs.items():
        want = ref_pubs[name]
        assert pub.sent == want.sent and len(want.sent) >= 40 * (name in ticked), name
        assert want.types <= {bytes}  # without reuse: immutable bytes
        if name in ticked:
            assert pub.types == {bytearray}  # with reuse: the device's buffers


def test_the_recorder_gets_copies_that_later_ticks_leave_alone():
    rec = _Recorder()
    dev, pubs, run = _node_device(copy=False, recorder=rec)
    _ref, ref_pubs, ref_run = _node_device(copy=True, reuse=False)
    run(30)
    ref_run(30)
    resolved = {p.topic_name: name for name, p in pubs.items()}
    recorded: dict[str, list] = {}
    for names, data, _t in rec.groups:
        for name, m in zip(names, data, strict=True):
            assert type(m) is bytes
            recorded.setdefault(resolved[name], []).append(m)
    for name in (*dev._messages.state_topics, *dev._messages.head_topics):
        assert recorded[name] == ref_pubs[name].sent, name  # every tick's own bytes
