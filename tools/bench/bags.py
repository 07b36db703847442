"""Bag benchmarks: writer throughput, ``info`` and ``plot`` times, verification, recovery.

:func:`rows` writes a 10-minute, 1 kHz bag with the four bounds topics at K = 11 (2.4 million
messages) to a temporary directory with :class:`BagWriter` (default, uncompressed chunks as
rosbag2's Jazzy plugin; the same bag with zstd beside it for its throughput and size), then
times ``info`` (summary only), the plot (load + render) and ``info --verify`` (every CRC and
message index); then a 1-minute bag cut short like a killed recording: opening it (the
recovery scan) and ``reindex``. Beside them, the writer alone on the same prebuilt messages:
``write`` one at a time against ``write_batch`` (the same ``add_message`` calls under one
lock for a whole batch), as a ratio in this process.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from tools.bench.registry import Row, Workload


def _writer_rate(path: Path, batch: int, n: int = 100_000) -> float:
    """Messages per second into a bag with the default (uncompressed) chunks: bounds
    messages (K = 11) on four topics, by ``write`` (``batch`` = 0) or by ``write_batch``
    calls of ``batch`` messages."""
    from fuzzy_hdc_ros.bag.writer import BagWriter

    rng = np.random.default_rng(1)
    topics = [f"/s{i % 4}" for i in range(n)]
    data = [bytes(60) + rng.standard_normal(22).tobytes() for _ in range(n)]
    times = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) // 4 * 1_000_000
    with BagWriter(path) as w:
        for i in range(4):
            w.add_topic(f"/s{i}", "std_msgs/msg/Float64MultiArray")
        t = time.perf_counter()
        if batch:
            for a in range(0, n, batch):
                w.write_batch(topics[a : a + batch], data[a : a + batch], times[a : a + batch])
        else:
            for topic, d, ti in zip(topics, data, times.tolist(), strict=True):
                w.write(topic, d, ti)
        w.close()
        return n / (time.perf_counter() - t)


def rows(duration: float = 600.0, rate_hz: float = 1000.0, k: int = 11) -> list[Row]:
    from fuzzy_hdc_ros.bag.bands import load_bands
    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.bag.writer import DEFAULT_COMPRESSION
    from fuzzy_hdc_ros.cli.info import format_info
    from fuzzy_hdc_ros.offline.plotting import plot_bands
    from fuzzy_hdc_ros.testing.synthetic_bags import write_synthetic_bag

    out: list[Row] = []
    tag = f"{duration:g} s, {rate_hz:g} Hz, 4 topics, K={k}"
    with tempfile.TemporaryDirectory(prefix="fuzzy_hdc_bench_") as tmp:
        for compression in ("zstd", DEFAULT_COMPRESSION):  # the default bag is kept
            bag = Path(tmp) / f"bench_{compression}.mcap"
            t = time.perf_counter()
            n = write_synthetic_bag(
                bag, duration=duration, rate_hz=rate_hz, k=k, voltage=False,
                compression=compression,
            )  # fmt: skip
            dt = time.perf_counter() - t
            size = os.path.getsize(bag)
            out.append(
                Row(
                    f"bags.write.{compression}",
                    f"writer throughput ({tag}, {compression})",
                    n / dt,
                    "messages/s",
                )
            )
            out.append(
                Row(f"bags.size.{compression}", f"bag size ({compression})", size / 2**20, "MiB")
            )
            if compression != DEFAULT_COMPRESSION:
                bag.unlink()
        single = _writer_rate(Path(tmp) / "single.mcap", 0)
        batched = _writer_rate(Path(tmp) / "batch.mcap", 700)
        for key, label, rate in (
            ("write", "write, one message per call", single),
            ("write_batch", "write_batch, 700 messages per call", batched),
        ):
            out.append(
                Row(
                    f"bags.alone.{key}",
                    f"writer alone, prebuilt messages, {label}",
                    rate,
                    "messages/s",
                )
            )
        out.append(
            Row("bags.alone.ratio", "writer alone: write_batch over write", batched / single, "x")
        )
        t = time.perf_counter()
        with BagReader(bag) as r:
            format_info(r, str(bag))
        out.append(
            Row(
                "bags.info",
                f"`info` on the {size / 2**20:.0f} MiB bag (summary only)",
                (time.perf_counter() - t) * 1e3,
                "ms",
            )
        )
        t = time.perf_counter()
        data = load_bands(str(bag), max_points=2000)
        t_load = time.perf_counter() - t
        plot_bands(data, Path(tmp) / "bench.png")
        out.append(Row("bags.plot.load", f"plot: load and decode ({tag})", t_load, "s"))
        out.append(Row("bags.plot.total", f"plot: total ({tag})", time.perf_counter() - t, "s"))
        t = time.perf_counter()
        with BagReader(bag) as r:
            r.verify()
        out.append(
            Row(
                "bags.verify",
                f"verify every CRC and index of the {size / 2**20:.0f} MiB bag",
                time.perf_counter() - t,
                "s",
            )
        )
        out += _killed(Path(tmp), rate_hz, k)
    return out


def _killed(tmp: Path, rate_hz: float, k: int) -> list[Row]:
    """A 60 s bag cut at 80 % (a killed recording): open (scan) and reindex times."""
    import warnings

    from fuzzy_hdc_ros.bag.reader import BagReader
    from fuzzy_hdc_ros.bag.reindex import reindex_bag
    from fuzzy_hdc_ros.testing.synthetic_bags import write_synthetic_bag

    full, cut = tmp / "full60.mcap", tmp / "cut60.mcap"
    write_synthetic_bag(full, duration=60.0, rate_hz=rate_hz, k=k, voltage=False)
    data = full.read_bytes()
    cut.write_bytes(data[: len(data) * 4 // 5])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = time.perf_counter()
        with BagReader(cut) as r:
            n = r.message_count
        t_scan = time.perf_counter() - t
        t = time.perf_counter()
        reindex_bag(cut, tmp / "cut60.reindexed.mcap")
        t_reindex = time.perf_counter() - t
    mib = len(data) * 4 // 5 / 2**20
    return [
        Row(
            "bags.killed.open",
            f"open a {mib:.0f} MiB bag without summary (recovery scan, {n} messages)",
            n / t_scan,
            "messages/s",
        ),
        Row(
            "bags.killed.reindex",
            "reindex that bag (scan, read, write the finalized copy)",
            n / t_reindex,
            "messages/s",
        ),
    ]


WORKLOAD = Workload(
    name="bags",
    title="Bags",
    about="A synthetic 10-minute, 1 kHz bag of the four bounds topics at K = 11 (2.4 million "
    "messages) written with `BagWriter` (uncompressed chunks as rosbag2's Jazzy plugin "
    "writes them, and zstd beside it), then `info` (summary only), the plot (load, decode, "
    "render) and `info --verify` (every CRC and message index) on it; a 1-minute bag cut "
    "at 80 % like a killed recording, opened (the recovery scan) and reindexed; and the "
    "writer alone on the same prebuilt messages, one message per call against batches.",
    rows=rows,
)
