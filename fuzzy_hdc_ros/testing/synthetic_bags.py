"""Synthetic bags with the node's topics, written by :class:`~.writer.BagWriter` (tests and
benchmarks; no ROS graph needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.bag.qos import QosProfile
from fuzzy_hdc_ros.bag.writer import DEFAULT_CHUNK_SIZE, DEFAULT_COMPRESSION, BagWriter
from fuzzy_hdc_ros.interface import topics, wire

STATE_SCALE = {"position": 0.1, "velocity": 0.05, "pressure_a": 5e6, "pressure_b": 4e6}
#: ticks per write_batch call
BLOCK = 1000


def bounds_rows(t: np.ndarray, k: int, scale: float, phase: float = 0.0) -> np.ndarray:
    """(n, 2K) nested cuts around a sine: lower non-decreasing, upper non-increasing in r."""
    mid = scale * np.sin(2 * np.pi * 0.2 * t + phase)
    width = scale * 0.2 * (1 + 0.5 * np.cos(2 * np.pi * 0.05 * t))
    r = np.linspace(0.0, 1.0, k)
    half = width[:, None] * (1.0 - r[None, :])
    rows = np.empty((len(t), 2 * k))
    rows[:, 0::2] = mid[:, None] - half
    rows[:, 1::2] = mid[:, None] + half
    return rows


def write_synthetic_bag(
    path: str | Path,
    *,
    duration: float = 10.0,
    rate_hz: float = 1000.0,
    k: int = 11,
    states: tuple[str, ...] = topics.STATES,
    namespace: str = "",
    compression: str = DEFAULT_COMPRESSION,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    voltage: bool = True,
    start_ns: int = 1_700_000_000_000_000_000,
    overwrite: bool = False,
) -> int:
    """Write a bag like the node's; returns the number of messages written."""
    n = round(duration * rate_hz)
    t = np.arange(n) / rate_hz
    times = start_ns + np.round(t * 1e9).astype(np.int64)
    prefix = namespace.rstrip("/") + "/" if namespace else ""
    rows = {s: bounds_rows(t, k, STATE_SCALE.get(s, 1.0), i) for i, s in enumerate(states)}
    u = np.sin(2 * np.pi * 0.2 * t)
    alpha, applied = prefix + topics.ALPHA_LEVELS, prefix + topics.APPLIED_VALVE_VOLTAGE
    count = 0
    with BagWriter(path, compression=compression, chunk_size=chunk_size, overwrite=overwrite) as w:
        w.add_topic(alpha, topics.MULTIARRAY, QosProfile.latched())
        w.write(alpha, wire.alpha_message(np.linspace(0, 1, k)), int(times[0]) if n else start_ns)
        count += 1
        for s in states:
            w.add_topic(prefix + s, topics.MULTIARRAY)
        if voltage:
            w.add_topic(applied, topics.FLOAT64)
        head = wire.bounds_prefix(k)
        names = [prefix + s for s in states] + [applied] * voltage
        for a in range(0, n, BLOCK):  # write_batch: one block of ticks at a time
            b = min(n, a + BLOCK)
            data: list[bytes] = []
            for i in range(a, b):
                data += [head + rows[s][i].tobytes() for s in states]
                if voltage:
                    data.append(wire.float64(u[i]))
            count += w.write_batch(names * (b - a), data, np.repeat(times[a:b], len(names)))
    return count
