"""``fuzzy-hdc play`` without a graph: the playback clock (rate, pause, play-next) and the
topic selection (rosbag2's allow-topic rules)."""

from __future__ import annotations

import threading
import time

from fuzzy_hdc_ros.cli.play import select_topics
from fuzzy_hdc_ros.cli.play_clock import PlaybackClock

T0 = 1_700_000_000_000_000_000
MS = 1_000_000


class Steady:
    """A settable steady clock (ns)."""

    def __init__(self) -> None:
        self.t = 0

    def __call__(self) -> int:
        return self.t


def test_clock_runs_at_the_rate_and_stands_still_while_paused():
    steady = Steady()
    clock = PlaybackClock(T0, 2.0, steady_ns=steady)
    steady.t += 100 * MS
    assert clock.now_ns() == T0 + 200 * MS
    clock.pause()
    steady.t += 5_000 * MS
    assert clock.now_ns() == T0 + 200 * MS and clock.paused
    clock.toggle()
    steady.t += 50 * MS
    assert clock.now_ns() == T0 + 300 * MS and not clock.paused
    clock.jump(T0)
    assert clock.now_ns() == T0


def test_play_next_releases_one_message_while_paused_and_nothing_while_playing():
    clock = PlaybackClock(T0, 1.0, paused=True)
    stop = threading.Event()
    assert not clock.play_next(timeout=0.01)  # nobody takes it: withdrawn, releases nothing
    released: list[int] = []

    def loop() -> None:
        for t in (T0 + 5 * MS, T0 + 9 * MS):
            if clock.wait_until(t, stop):
                released.append(t)
                clock.published()

    worker = threading.Thread(target=loop)
    worker.start()
    time.sleep(0.2)
    assert released == []  # paused: the first message waits
    assert clock.play_next(timeout=5.0)
    assert released == [T0 + 5 * MS] and clock.now_ns() == T0 + 5 * MS and clock.paused
    clock.resume()
    assert not clock.play_next(timeout=0.01)  # not paused
    worker.join(timeout=5)
    assert released == [T0 + 5 * MS, T0 + 9 * MS]
    clock.finish()
    clock.pause()
    assert not clock.play_next(timeout=0.01)  # at the end


def test_topic_selection_follows_rosbag2_allow_topic():
    import re

    names = ["/position", "/velocity", "/vel", "/clock", "/a/position"]

    def pick(**kw):
        base = dict(topics=None, regex=None, exclude_topics=set(), exclude_regex=None)
        return select_topics(names, **{**base, **kw})

    assert pick() == names
    # regexes match whole names (std::regex_match), not a part
    assert pick(exclude_regex=re.compile("/vel")) == ["/position", "/velocity", "/clock",
                                                       "/a/position"]  # fmt: skip
    assert pick(exclude_regex=re.compile("/vel.*")) == ["/position", "/clock", "/a/position"]
    assert pick(regex=re.compile(".*position")) == ["/position", "/a/position"]
    assert pick(topics=["/clock"], regex=re.compile("/vel")) == ["/vel", "/clock"]
    assert pick(topics=["/clock", "/vel"], exclude_topics={"/clock"}) == ["/vel"]
