"""Bags and real processes: a writer killed with SIGKILL keeps its complete chunks and
``reindex`` finalizes them, the recorder's writer process under a file-size limit and a
writer on a full tmpfs count what reached the file, and ``play`` on a damaged bag warns and
exits 0 (the same checks without processes: test/unit/test_bag_*.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from bag_helpers import (
    cli,
    mcap_reader_set,
    raw_set,
    rosbags_values,
    small_bag,
    small_tmpfs,
    summary_start,
)

from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.reindex import default_output, reindex_bag
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import cdr

REPO = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000


WRITER = r"""
import sys, time
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import cdr
w = BagWriter(sys.argv[1], chunk_size=4096, chunk_interval=None)
w.add_topic("/position", "std_msgs/msg/Float64MultiArray")
layout = cdr.bounds_layout(3)
i = 0
while True:
    w.write("/position", cdr.encode_multiarray(layout, [float(i)] * 6), 10**18 + i * 10**6)
    i += 1
    if i % 50 == 0:
        print(i, flush=True)
        time.sleep(0.01)
"""


def test_sigkill_during_writing_keeps_completed_chunks(tmp_path: Path):
    path = tmp_path / "killed.mcap"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, env=env, text=True
    )
    try:
        written = 0
        while written < 1000:
            line = proc.stdout.readline()
            assert line, "writer exited early"
            written = int(line)
        size_seen = path.stat().st_size
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    with pytest.warns(UserWarning, match="no usable summary"):
        r = BagReader(path)
    with r:
        assert r.recovery.complete_chunks >= 1
        values = [m.msg.data[0] for m in r.messages(["/position"])]
        # messages (not chunks) are counted: every complete chunk is there, in order
        assert values == [float(i) for i in range(len(values))]
        # a 4096-byte chunk holds fewer than 40 of these messages; each was flushed
        assert len(values) >= written - 40 - 50
        assert r.recovery.lost_bytes < 4096 + 200
    assert size_seen > 0


def test_recorder_counts_what_reached_the_file_after_a_write_error(tmp_path: Path):
    """The writer process under a file size limit of 2 MB (writes beyond it fail with
    EFBIG, as on a full disk): its counters are what the file holds."""
    import resource
    import time

    from fuzzy_hdc_ros.device.recording import Recorder

    path = tmp_path / "rec.mcap"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (2_000_000, limit[1]))
    try:  # the writer process is started here and keeps the limit
        rec = Recorder(str(path), "none", {}, interval=0.01)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
    rec.add_topic("/x", "std_msgs/msg/Float64")
    offered = 0
    for i in range(20_000):
        rec.write_group(
            ["/x"] * 5, [cdr.encode_float64(5 * i + j) for j in range(5)], T0 + i * 10**6
        )
        offered += 5
        if i % 500 == 0:
            time.sleep(0.01)
    rec.close()
    assert rec.failure() is not None and "File too large" in rec.failure()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with BagReader(path) as r:
            assert r.message_count == rec.written > 0
            values = [cdr.decode_float64(m.data) for m in r.messages(raw=True)]
    assert values == [float(i) for i in range(rec.written)]
    assert rec.written + rec.dropped == offered


def test_a_real_full_disk_then_reindex(tmp_path: Path):
    """A writer on a 256 KiB tmpfs until the disk is full: its count is what the file holds,
    and reindex (to a disk with room) finalizes exactly that."""
    with small_tmpfs(tmp_path / "small", "256k") as disk:
        path = disk / "full.mcap"
        w = BagWriter(path, chunk_size=8192, on_error="drop", compression="none")
        w.add_topic("/x", "std_msgs/msg/Float64")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            i = 0
            while not w.failed and i < 10**6:
                w.write_batch(["/x"] * 100, [cdr.encode_float64(i + j) for j in range(100)],
                              [T0 + (i + j) * 1000 for j in range(100)])  # fmt: skip
                i += 100
            w.close()
        assert w.failed and "No space left" in str(w.error) and w.flushed > 0
        copy = tmp_path / "copy.mcap"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = reindex_bag(path, copy)
        assert result.messages == w.flushed
    values = rosbags_values(copy)["/x"]
    assert values == [float(i) for i in range(w.flushed)]


KILLED_WRITER = r"""
import sys, time
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import cdr, topics, wire
w = BagWriter(sys.argv[1], chunk_size=8192)
w.add_topic(topics.ALPHA_LEVELS, topics.MULTIARRAY, latched=True)
w.write(topics.ALPHA_LEVELS, wire.alpha_message([0.0, 0.5, 1.0]), 10**18)
w.add_topic("position", topics.MULTIARRAY)
w.add_topic("applied_valve_voltage", topics.FLOAT64)
prefix, i = wire.bounds_prefix(3), 0
while True:
    names, data, times = [], [], []
    for _ in range(20):
        names += ["position", "applied_valve_voltage"]
        data += [prefix + bytes(8) * 5 + cdr.encode_float64(float(i))[4:], wire.float64(i / 10)]
        times += [10**18 + i * 10**6] * 2
        i += 1
    w.write_batch(names, data, times)
    print(w.flushed, flush=True)
    time.sleep(0.002)
"""


def test_reindex_a_sigkilled_recording(tmp_path: Path):
    path = tmp_path / "killed.mcap"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(path)], stdout=subprocess.PIPE, env=env, text=True
    )
    try:
        flushed = 0
        while flushed < 3000:
            line = proc.stdout.readline()
            assert line, "the writer exited early"
            flushed = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    from mcap.reader import make_reader

    with open(path, "rb") as fh:  # not finalized: mcap's own reader finds no summary
        try:
            summary = make_reader(fh).get_summary()
        except Exception:  # mcap raises several kinds here
            summary = None
    assert summary is None
    recovered = raw_set(path)
    assert len(recovered) >= flushed  # at least what the writer knew was in the file
    assert cli(["reindex", str(path)]) == 0
    copy = default_output(path)
    assert mcap_reader_set(copy) == recovered  # nothing the reader recovered is lost
    values = rosbags_values(copy)
    n = len(values["position"])
    volts = values["applied_valve_voltage"]
    assert len(volts) in (n, n - 1)  # a chunk may end between the two messages of a tick
    assert volts == [i / 10 for i in range(len(volts))]  # a contiguous run
    assert [row[-1] for row in values["position"]] == [float(i) for i in range(n)]
    assert values["alpha_levels"] == [[0.0, 0.5, 1.0]]
    with BagReader(copy) as r:  # finalized: read from its summary, every check passes
        assert r.has_summary and r.verify().ok and r.message_count == len(recovered)
        assert r.topics["alpha_levels"].offered_qos_profiles[0].durability == "transient_local"
        assert r.metadata["message_count"] == len(recovered)


def test_play_reads_a_damaged_bag_without_traceback(tmp_path: Path):
    """``play`` on a bag whose summary and one chunk are damaged: warnings, exit 0."""
    import os
    import random as rnd
    import subprocess

    from bag_helpers import cli_command, ros_env

    bag = small_bag(tmp_path / "b.mcap", "zstd")
    with BagReader(bag) as r:
        chunk = r.chunk_indexes[1]
    data = bytearray(bag.read_bytes())
    data[chunk.chunk_start_offset + 100] ^= 0xFF
    data[summary_start(bytes(data)) + 30] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(data)
    env = ros_env(rnd.randint(1, 200))
    proc = subprocess.run(
        cli_command("play", str(bad), "-r", "50"),
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (
        "summary CRC mismatch" in proc.stderr
        and f"chunk at offset {chunk.chunk_start_offset}" in proc.stderr
    )
    assert os.path.getsize(bad) == len(data)
