"""``fuzzy-hdc play`` keeps the bag's time from the first message on (issue 26): a bag written by
an independent writer (rosbags' rosbag2 Writer, MCAP storage), 50 messages over 1 s, is
published with the bag's gaps (before: the clock started before the first message was read,
and the messages of that span went out at once).

The subscriber reads the times from the middleware's message info: ``source_timestamp`` (the
publishing writer's stamp at publication: the gaps as published, which the issue bounds) and
``received_timestamp`` (when this process's middleware got it, before the executor hands it
to Python), so neither includes the test's own scheduling on a loaded machine."""

from __future__ import annotations

import random
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import cli_command, probe_graph, ros_env

COUNT, SPAN_S = 50, 1.0
#: the issue's bound on a message's offset from its recorded time, first message on (s): met
#: by 90 % of the messages (a loaded 2-core machine delays a waking thread by a few ms now and
#: then, as it does a plain sleep loop)
TOLERANCE, SHARE = 5e-3, 90
#: the bound on every message (the bug: the first ones went out up to 0.9 s early) (s)
WORST = 50e-3
#: the player's --delay: the subscription matches meanwhile (s)
DELAY = 5.0


def _rosbags_bag(path: Path, topic: str) -> list[int]:
    """50 std_msgs/Float64 (data = index) 20 ms apart, written by rosbags; their log times."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    float64 = store.types["std_msgs/msg/Float64"]
    t0 = 1_700_000_000 * 10**9
    stamps = [t0 + round(i * SPAN_S / COUNT * 1e9) for i in range(COUNT)]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, "std_msgs/msg/Float64", typestore=store)
        for i, t in enumerate(stamps):
            writer.write(conn, t, store.serialize_cdr(float64(data=float(i)), conn.msgtype))
    return stamps


@pytest.mark.slow
def test_play_keeps_the_bags_gaps_from_the_first_message(tmp_path):
    from std_msgs.msg import Float64

    topic = f"/play_timing_{random.randrange(1 << 16)}"
    stamps = _rosbags_bag(tmp_path / "bag", topic)
    domain = random.randint(1, 200)
    got: list[tuple[int, int, float]] = []  # (source stamp, received stamp, data), ns

    def take(msg, info) -> None:
        got.append((info["source_timestamp"], info["received_timestamp"], msg.data))

    with probe_graph(domain) as (node, executor):
        sub = node.create_subscription(Float64, topic, take, COUNT)
        # the player waits DELAY s after creating its publishers, so that this subscription
        # has matched before the first message (messages before the match are not kept)
        proc = subprocess.Popen(
            cli_command("play", str(tmp_path / "bag"), "--delay", str(DELAY)),
            env=ros_env(domain),
            stderr=subprocess.PIPE,
            text=True,
        )
        matched = False
        try:
            end = time.monotonic() + DELAY + 60
            while len(got) < COUNT and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.001)
                matched = matched or (not got and sub.get_publisher_count() > 0)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        err = proc.stderr.read()
    assert matched, f"the player's publisher did not match within {DELAY} s: {err}"
    assert proc.returncode == 0, err
    assert [d for _, _, d in got] == [float(i) for i in range(COUNT)], err
    recorded = (np.array(stamps) - stamps[0]) / 1e9
    for column in (0, 1):  # as published, as received
        t = np.array([row[column] for row in got], dtype=np.int64)
        offset = np.abs((t - t[0]) / 1e9 - recorded)  # each message against its recorded time
        shown = (column, (offset * 1e3).round(2).tolist())
        assert np.percentile(offset, SHARE) <= TOLERANCE, shown
        assert offset.max() <= WORST, shown
