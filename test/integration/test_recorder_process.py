"""The node's Recorder and its writer process: order and times of what a tick hands over, a
bag finalized when the recording process is killed, an unknown topic and a type conflict
reported, a full queue dropped and counted."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from fuzzy_hdc_ros.testing.graph import wait_until


def test_recorder_keeps_order_and_times_of_groups_and_single_messages(tmp_path):
    import os

    from mcap.reader import make_reader

    from fuzzy_hdc_ros.device.recording import RECORDER_THREAD, Recorder

    rec = Recorder(str(tmp_path / "r.mcap"), "zstd", {"k": "v"}, interval=0.01)
    assert rec.ok and rec.error is None
    for name in ("/a", "/b", "/c"):
        rec.add_topic(name, "std_msgs/msg/Float64")
    sent = []
    for i in range(3000):  # ticks as groups, with single messages in between
        t = 1_000_000_000 + i * 1_000_000
        group = [("/a", b"\0\1\0\0" + struct.pack("<d", i)), ("/b", struct.pack("<4xd", -i))]
        rec.write_group([g[0] for g in group], [g[1] for g in group], t)
        sent += [(topic, data, t) for topic, data in group]
        if i % 100 == 0:
            rec.write("/c", struct.pack("<4xd", 0.5 * i), t + 1)
            sent.append(("/c", struct.pack("<4xd", 0.5 * i), t + 1))
    tasks = Path("/proc/self/task")
    if tasks.is_dir():  # the writer thread has its OS name (set when it starts)

        def named() -> bool:
            return RECORDER_THREAD in {(tasks / t / "comm").read_text().strip()
                                       for t in os.listdir(tasks)}  # fmt: skip

        assert wait_until(named, 5.0)
    rec.close()  # hands over what is queued
    assert rec.written == len(sent) and rec.dropped == 0 and rec.failure() is None
    with open(tmp_path / "r.mcap", "rb") as fh:  # mcap's reader, in file order
        got = [
            (c.topic, m.data, m.log_time)
            for _s, c, m in make_reader(fh).iter_messages(log_time_order=False)
        ]
    assert got == sent


_KILLED_RECORDER = """
import os, signal, struct, sys, time
from fuzzy_hdc_ros.device.recording import Recorder
rec = Recorder(sys.argv[1], "none", {}, interval=0.01)
rec.add_topic("/a", "std_msgs/msg/Float64")
for i in range(2000):
    rec.write_group(["/a"], [struct.pack("<4xd", i)], 10**9 + i * 10**6)
end = time.monotonic() + 60
while rec._sent < 2000 and time.monotonic() < end:  # until all are in the writer's pipe
    time.sleep(0.01)
print(rec._proc.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


@pytest.mark.slow
def test_recorder_bag_is_finalized_when_the_node_process_is_killed(tmp_path):
    """The bag is written by a process of its own: a SIGKILL of the process that records
    leaves a finalized bag (summary, every message handed over), not one to reindex."""
    import os
    import subprocess
    import sys

    from mcap.reader import make_reader

    bag = tmp_path / "killed.mcap"
    res = subprocess.run(
        [sys.executable, "-c", _KILLED_RECORDER, str(bag)], capture_output=True, timeout=120
    )
    assert res.returncode == -9, res.stderr.decode()
    writer_pid = int(res.stdout)
    assert writer_pid != os.getpid()
    # the writer process sees the end of its pipe, closes the bag and ends
    wait_until(lambda: not Path(f"/proc/{writer_pid}").exists(), 30.0, step=0.05)
    with open(bag, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_summary() is not None
        got = [struct.unpack("<4xd", m.data)[0] for _s, _c, m in reader.iter_messages()]
    assert got == [float(i) for i in range(2000)]


@pytest.mark.slow
def test_recorder_reports_an_unknown_topic_and_a_type_conflict(tmp_path):
    from mcap.reader import make_reader

    from fuzzy_hdc_ros.device.recording import Recorder

    msg = struct.pack("<4xd", 1.0)
    rec = Recorder(str(tmp_path / "r.mcap"), "none", {}, interval=60.0)
    rec.add_topic("/a", "std_msgs/msg/Float64")
    rec.write_group(["/a"], [msg], 1)
    rec.write_group(["/a", "/nope"], [msg, msg], 2)  # never added: the group is dropped
    rec.write_group(["/a"], [msg], 3)
    rec.close()
    assert rec.written == 2 and rec.dropped == 2 and "unknown topic /nope" in rec.failure()
    conflict = Recorder(str(tmp_path / "c.mcap"), "none", {}, interval=60.0)
    conflict.add_topic("/a", "std_msgs/msg/Float64")
    conflict.add_topic("/a", "std_msgs/msg/String")  # the writer process refuses it
    conflict.write_group(["/a"], [msg], 1)
    conflict.close()
    assert "already has type std_msgs/msg/Float64" in conflict.failure()
    assert conflict.written == 1 and conflict.dropped == 0
    with open(tmp_path / "c.mcap", "rb") as fh:
        assert [c.topic for _s, c, _m in make_reader(fh).iter_messages()] == ["/a"]


def test_recorder_drops_and_counts_beyond_its_queue(tmp_path):
    from fuzzy_hdc_ros.device.recording import Recorder

    rec = Recorder(str(tmp_path / "r.mcap"), "none", {}, interval=60.0, max_queued=2)
    rec.add_topic("/a", "std_msgs/msg/Float64")
    msg = struct.pack("<4xd", 1.0)
    for t in range(4):  # the writer thread sleeps for a minute: the queue fills up
        rec.write_group(["/a", "/a", "/a"], [msg] * 3, 10 + t)
    assert rec.queued == 2 and rec.dropped == 6
    rec.close()  # writes what is queued
    assert rec.written == 6 and rec.dropped == 6
    bad = Recorder(str(tmp_path / "no" / "dir" / "r.mcap"), "zstd", {})
    assert not bad.ok and "cannot record" in bad.error
    bad.write_group(["/a"], [msg], 1)  # never raises, counts
    assert bad.dropped == 1
    bad.close()
