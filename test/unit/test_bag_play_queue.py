"""``fuzzy-hdc play``'s read-ahead queue: order, the end of each pass, loops, a full queue as
the start signal, a reading error raised in the playback, and a bounded close."""

from __future__ import annotations

import threading
import time

import pytest

from fuzzy_hdc_ros.cli.play_queue import END_OF_PASS, ReadAhead


def _take(ahead: ReadAhead, n: int) -> list:
    stop = threading.Event()
    return [ahead.get(stop) for _ in range(n)]


def test_one_pass_in_order_then_its_end_then_nothing():
    ahead = ReadAhead(lambda: iter(range(5)))
    try:
        assert _take(ahead, 7) == [0, 1, 2, 3, 4, END_OF_PASS, None]
    finally:
        ahead.close()


def test_a_loop_reads_the_source_again_after_each_pass():
    passes = []

    def source():
        passes.append(len(passes))
        return iter("ab")

    ahead = ReadAhead(source, loop=True, size=2)
    try:
        assert _take(ahead, 9) == ["a", "b", END_OF_PASS] * 3
    finally:
        ahead.close()
    assert len(passes) >= 3


def test_filled_when_the_queue_is_full_or_holds_the_whole_pass():
    release = threading.Event()

    def slow():
        yield 1
        yield 2
        release.wait(10)  # the third message takes long to read
        yield 3

    ahead = ReadAhead(slow, size=2)
    try:
        stop = threading.Event()
        ahead.wait_filled(stop, limit=10)
        assert ahead.filled()  # two of two slots: playback may start
        assert ahead.get(stop) == 1
        release.set()
        assert [ahead.get(stop) for _ in range(3)] == [2, 3, END_OF_PASS]
    finally:
        release.set()
        ahead.close()
    small = ReadAhead(lambda: iter([7]), size=100)
    try:
        small.wait_filled(threading.Event(), limit=10)
        assert small.filled()  # the whole pass is in: no need to wait for 100 messages
    finally:
        small.close()


def test_wait_filled_gives_up_after_its_limit_once_a_message_is_there():
    never = threading.Event()

    def stuck():
        yield 1
        never.wait(30)
        yield 2

    ahead = ReadAhead(stuck, size=10)
    try:
        t0 = time.monotonic()
        ahead.wait_filled(threading.Event(), limit=0.2)
        assert 0.2 <= time.monotonic() - t0 < 5 and not ahead.filled()
    finally:
        never.set()
        ahead.close()


def test_a_reading_error_is_raised_where_the_playback_takes_it():
    def broken():
        yield 1
        raise OSError("disk gone")

    ahead = ReadAhead(broken)
    try:
        stop = threading.Event()
        assert ahead.get(stop) == 1
        with pytest.raises(OSError, match="disk gone"):
            ahead.get(stop)
    finally:
        ahead.close()


def test_close_stops_a_reader_blocked_on_a_full_queue_and_closes_its_source():
    closed = threading.Event()

    def endless():
        try:
            n = 0
            while True:
                yield n
                n += 1
        finally:
            closed.set()

    ahead = ReadAhead(endless, size=3)
    ahead.wait_filled(threading.Event(), limit=10)
    ahead.close(timeout=5)
    assert not ahead._thread.is_alive() and closed.is_set()
    stop = threading.Event()
    stop.set()
    assert ahead.get(stop) is None
