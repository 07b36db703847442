"""Recording that never lies: counts of what reached the file (full disk), and ``reindex``
of SIGKILLed and truncated bags, checked with mcap's reader and rosbags."""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import subprocess
import sys
import uuid
import warnings
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import cli

from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.reindex import default_output, reindex_bag
from fuzzy_hdc_ros.bag.synthetic import write_synthetic_bag
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import cdr

REPO = Path(__file__).resolve().parents[1]
T0 = 1_700_000_000_000_000_000


def _raw_set(path: Path) -> set[tuple[str, int, int, bytes]]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with BagReader(path) as r:
            return {
                (m.topic, m.log_time_ns, m.publish_time_ns, m.data) for m in r.messages(raw=True)
            }


def _mcap_reader_set(path: Path) -> set[tuple[str, int, int, bytes]]:
    """The copy through mcap's own reader (summary required, every CRC checked)."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        got = [
            (c.topic, m.log_time, m.publish_time, bytes(m.data))
            for _s, c, m in reader.iter_messages()
        ]
    assert summary.statistics.message_count == len(got)
    return set(got)


def _rosbags_values(path: Path) -> dict[str, list]:
    """Decoded values per topic, by rosbags (an independent reader and deserializer)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append(np.asarray(msg.data).tolist())
    return out


# ---------------------------------------------------------------------- counts
class _Disk:
    """A file that takes ``budget`` more bytes, the last write partly, then fails (ENOSPC)."""

    def __init__(self, raw, budget: int) -> None:
        self.raw, self.left = raw, budget

    def write(self, data) -> int:
        if self.left <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = self.raw.write(memoryview(data)[: self.left])
        self.left -= n
        return n

    def __getattr__(self, name):
        return getattr(self.raw, name)


@pytest.mark.parametrize("budget", [0, 1, 100, 3000, 5000, 9000, 20000, 33333])
def test_flushed_count_is_what_a_reader_finds_after_a_full_disk(tmp_path: Path, budget: int):
    path = tmp_path / "full.mcap"
    w = BagWriter(path, chunk_size=2048, on_error="drop")
    w.add_topic("/x", "std_msgs/msg/Float64")
    w.sink.file._raw = _Disk(w.sink.file._raw, budget)
    sent = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for block in range(200):
            data = [cdr.encode_float64(block * 10 + i) for i in range(10)]
            sent += w.write_batch(
                ["/x"] * 10, data, [T0 + (block * 10 + i) * 1000 for i in range(10)]
            )
            if w.failed:
                break
        w.close()
    assert w.failed
    assert w.written + w.dropped >= sent and w.flushed + w.lost == w.written
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            reader = BagReader(path)
        except Exception:  # cut inside the header: nothing reached the file
            assert w.flushed == 0
            return
        with reader:
            values = [cdr.decode_float64(m.data) for m in reader.messages(raw=True)]
    assert len(values) == w.flushed  # the counter is what a reader finds
    assert values == [float(i) for i in range(len(values))]  # and they are the first ones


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


@contextlib.contextmanager
def _small_tmpfs(where: Path, size: str):
    where.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({res.stderr.decode().strip() or res.returncode})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def test_a_real_full_disk_then_reindex(tmp_path: Path):
    """A writer on a 256 KiB tmpfs until the disk is full: its count is what the file holds,
    and reindex (to a disk with room) finalizes exactly that."""
    with _small_tmpfs(tmp_path / "small", "256k") as disk:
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
    values = _rosbags_values(copy)["/x"]
    assert values == [float(i) for i in range(w.flushed)]


# ---------------------------------------------------------------------- reindex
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
    recovered = _raw_set(path)
    assert len(recovered) >= flushed  # at least what the writer knew was in the file
    assert cli(["reindex", str(path)]) == 0
    copy = default_output(path)
    assert _mcap_reader_set(copy) == recovered  # nothing the reader recovered is lost
    values = _rosbags_values(copy)
    n = len(values["position"])
    assert values["applied_valve_voltage"] == [i / 10 for i in range(n)]  # a contiguous run
    assert [row[-1] for row in values["position"]] == [float(i) for i in range(n)]
    assert values["alpha_levels"] == [[0.0, 0.5, 1.0]]
    with BagReader(copy) as r:  # finalized: read from its summary, every check passes
        assert r.has_summary and r.verify().ok and r.message_count == len(recovered)
        assert r.topics["alpha_levels"].offered_qos_profiles[0].durability == "transient_local"
        assert r.metadata["message_count"] == len(recovered)


def test_reindex_truncated_copies(tmp_path: Path):
    bag = tmp_path / "good.mcap"
    write_synthetic_bag(bag, duration=0.5, rate_hz=200, k=3, chunk_size=4000)
    data = bag.read_bytes()
    original = _raw_set(bag)
    with BagReader(bag) as r:
        starts = [c.chunk_start_offset for c in r.chunk_indexes]
    cuts = sorted(
        {
            *starts,
            *(s + 1 for s in starts),
            *(s + 57 for s in starts),
            len(data) - 1,
            len(data) - 40,
        }
    )
    seen_counts = set()
    for cut in cuts:
        src = tmp_path / f"cut{cut}.mcap"
        src.write_bytes(data[:cut])
        recovered = _raw_set(src)
        assert recovered <= original
        out = tmp_path / f"cut{cut}.reindexed.mcap"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = reindex_bag(src, out)
        assert result.messages == len(recovered)
        assert _mcap_reader_set(out) == recovered
        seen_counts.add(len(recovered))
    assert len(seen_counts) > len(starts) // 2  # the cuts lost different amounts
    # rosbags opens them too (one in the middle and the one that lost only the summary)
    for cut in (cuts[len(cuts) // 2], len(data) - 40):
        values = _rosbags_values(tmp_path / f"cut{cut}.reindexed.mcap")
        assert sum(map(len, values.values())) == len(_raw_set(tmp_path / f"cut{cut}.mcap"))


def test_reindex_of_an_intact_bag_keeps_everything(tmp_path: Path):
    from fuzzy_hdc_ros.bag.qos import QosProfile

    bag = tmp_path / "b.mcap"
    best_effort = QosProfile(reliability="best_effort", depth=5)
    with BagWriter(bag, custom_data={"fuzzy_hdc.model": "hdc"}, compression="lz4") as w:
        w.add_topic("/p", "std_msgs/msg/Float64", [best_effort, QosProfile()])
        w.add_topic("/s", "std_msgs/msg/String")
        for i in range(50):
            w.write("/p", cdr.encode_float64(i * 0.5), T0 + i, T0 + i - 3)
        from std_msgs.msg import String

        w.write("/s", String(data="hällo"), T0 + 99)
    out = tmp_path / "copy.mcap"
    result = reindex_bag(bag, out)
    assert result.messages == 51 and result.topics == 2 and result.recovery is None
    assert _raw_set(out) == _raw_set(bag)
    with BagReader(bag) as a, BagReader(out) as b:
        assert b.metadata["custom_data"] == {"fuzzy_hdc.model": "hdc"}
        assert b.chunk_indexes[0].compression == "lz4"
        for name in ("/p", "/s"):
            ta, tb = a.topics[name], b.topics[name]
            assert (ta.type, ta.type_hash, ta.schema_text, ta.offered_qos_profiles) == (
                tb.type,
                tb.type_hash,
                tb.schema_text,
                tb.offered_qos_profiles,
            )


def test_reindex_cli_errors_are_one_line_exit_2(tmp_path: Path, capsys):
    bag = tmp_path / "b.mcap"
    write_synthetic_bag(bag, duration=0.1, rate_hz=100, k=2)
    assert cli(["reindex", str(bag)]) == 0
    out = default_output(bag)
    assert out.exists()
    capsys.readouterr()
    assert cli(["reindex", str(bag)]) == 2  # the copy exists
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists (use -f/--overwrite)" in err[0]
    assert cli(["reindex", str(bag), "-f"]) == 0
    assert cli(["reindex", str(bag), "-o", str(bag)]) == 2  # never in place
    missing = tmp_path / f"{uuid.uuid4().hex}.mcap"
    capsys.readouterr()
    assert cli(["reindex", str(missing)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot open" in err[0]
