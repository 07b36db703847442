"""Damaged bags never re-simulate into wrong numbers (offline/resimulate.py): a byte flipped
in each chunk of a recorded bag in turn gives a one-line refusal naming the damaged span, or,
with --allow-gaps, a difference of 0 on the intact spans and the skipped spans listed."""

from __future__ import annotations

import re

import pytest
from bag_helpers import writer_sink

from fuzzy_hdc_ros.bag.errors import BagFormatError
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.device.device import Device
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.offline.resimulate import resimulate

T0 = 1_700_000_000_000_000_000
PERIOD = 1_000_000  # 1 kHz


def record(path, ticks=240, values=None, chunk_size=6000):
    """A device run of the cylinder written as the node records it, in small chunks; the
    valve command changes every 40 ticks, a load from tick 100."""
    model = registry.get("hdc")
    now = [T0]
    cfg = {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3, **(values or {})}
    dev = Device(model, cfg, clock=lambda: now[0])
    with BagWriter(path, chunk_size=chunk_size, chunk_interval=None) as w:
        for c in dev.outputs:
            w.add_topic(f"/{c.topic}", c.type)

        dev.start(writer_sink(w))
        dev.tick(now[0])
        for i in range(ticks):
            if i % 40 == 0:
                dev.command(topics.VALVE_VOLTAGE, (0.6, -0.4, 1.0, -1.0)[i // 40 % 4], now[0])
            if i == 100:
                dev.command(topics.DISTURBANCE_FORCE, 300.0, now[0])
            now[0] += PERIOD
            assert dev.tick(now[0]) == 1
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    bag = record(tmp_path_factory.mktemp("bag") / "run.mcap")
    res = resimulate(bag)
    assert res.max_abs_diff == 0.0 and res.ticks == 240 and not res.skipped
    with BagReader(bag) as r:
        chunks = [(c.chunk_start_offset, c.chunk_length) for c in r.chunk_indexes]
        (config,) = [c for c, info in r.channels.items() if info.name == "/model_config"]
        holds = [v.offset for v in r.chunks() if v.messages([config])]
    assert len(chunks) >= 10 and len(holds) == 1  # one model_config: the start
    return bag, chunks, [o for o, _ in chunks].index(holds[0])


def _flip(src, dst, at):
    data = bytearray(src.read_bytes())
    data[at] ^= 0xFF
    dst.write_bytes(bytes(data))


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.mark.slow
def test_every_damaged_chunk_is_refused_or_skipped_never_wrong(recorded, tmp_path, capsys):
    bag, chunks, config_chunk = recorded
    resumed = 0
    for n, (offset, length) in enumerate(chunks):
        bad = tmp_path / f"bad{n}.mcap"
        _flip(bag, bad, offset + length // 2)
        code, out, err = _run(capsys, ["simulate", "--input", str(bad)])
        assert code == 2, (n, out, err)
        errors = [line for line in err.splitlines() if "error:" in line]
        assert len(errors) == 1 and f"chunk at offset {offset} damaged" in errors[0], err
        assert re.search(r"log time [\d.e+-]+ \.\. [\d.e+-]+ s of the recording", errors[0])
        assert all(
            line.startswith(("warning: ", "fuzzy-hdc simulate: ")) for line in err.splitlines()
        )
        code, out, err = _run(capsys, ["simulate", "--input", str(bad), "--allow-gaps"])
        if code == 2:  # nothing to go on from: the chunk held the start configuration
            assert err.count("error:") == 1 and f"chunk at offset {offset} damaged" in err
            assert n == config_chunk and "no ticks that can be re-simulated" in err, (n, err)
            continue
        assert n != config_chunk
        assert code == 0, err
        lines = out.strip().splitlines()
        assert lines[0].endswith("max |difference| = 0"), (n, lines)
        skipped = [line for line in lines if line.startswith("skipped ")]
        assert len(skipped) == 1 and f"chunk at offset {offset} damaged" in skipped[0]
        resumed += "resumed at the state recorded" in skipped[0]
    assert resumed >= len(chunks) - 3


def test_a_damaged_first_chunk_names_the_span_of_the_lost_configuration(recorded, tmp_path):
    bag, chunks, config_chunk = recorded
    bad = tmp_path / "first.mcap"
    offset, length = chunks[config_chunk]
    _flip(bag, bad, offset + length // 2)
    with pytest.raises(Exception, match=f"chunk at offset {offset} damaged") as info:
        resimulate(bad, allow_gaps=True)
    assert "no ticks that can be re-simulated" in str(info.value)


def test_the_intact_spans_are_those_of_the_intact_bag(recorded, tmp_path):
    bag, chunks, _ = recorded
    whole = resimulate(bag)
    offset, length = chunks[len(chunks) // 2]
    bad = tmp_path / "mid.mcap"
    _flip(bag, bad, offset + length // 2)
    part = resimulate(bad, allow_gaps=True)
    assert part.max_abs_diff == 0.0 and 0 < part.ticks < whole.ticks
    assert part.compared < whole.compared
    # the re-simulated states are the whole run's at the same model times (the times after
    # the gap counted from the log times)
    ref = {round(t, 9): x for t, x in zip(whole.t, whole.x, strict=True)}
    for t, x in zip(part.t, part.x, strict=True):
        assert (ref[round(t, 9)] == x).all()


def test_a_reindexed_copy_keeps_the_lost_span_and_is_not_re_simulated_across_it(
    recorded, tmp_path, capsys
):
    from fuzzy_hdc_ros.bag.reindex import reindex_bag
    from fuzzy_hdc_ros.cli.reindex import lost_in_time

    bag, chunks, _ = recorded
    offset, length = chunks[len(chunks) // 2]
    bad = tmp_path / "mid.mcap"
    _flip(bag, bad, offset + length // 2)
    with pytest.warns(Warning):
        result = reindex_bag(bad, tmp_path / "copy.mcap")
    assert len(result.lost) == 1 and f"chunk at offset {offset}" in result.lost[0][2]
    assert any("damaged" in line for line in lost_in_time(result))
    copy = tmp_path / "copy.mcap"
    with BagReader(copy) as r:
        assert r.verify().ok  # the copy itself is intact
    code, out, err = _run(capsys, ["simulate", "--input", str(copy)])
    assert code == 2 and f"chunk at offset {offset} of mid.mcap damaged" in err
    code, out, err = _run(capsys, ["simulate", "--input", str(copy), "--allow-gaps"])
    assert code == 0 and out.splitlines()[0].endswith("max |difference| = 0")
    assert "resumed at the state recorded" in out


#: the CDR header and 3 bytes: not a std_msgs/Float64 (which needs 8 after the header)
NOT_A_FLOAT64 = b"\x00\x01\x00\x00\x07\x07\x07"


def test_a_message_that_does_not_decode_is_one_line_naming_its_topic(tmp_path):
    bag = tmp_path / "bad_cdr.mcap"
    with BagWriter(bag) as w:
        w.add_topic("/x", topics.FLOAT64)
        w.write("/x", wire.float64(0.5), T0)
        w.write("/x", NOT_A_FLOAT64, T0 + 1)
    with BagReader(bag) as r:
        read = r.messages()
        assert next(read).msg.data == 0.5  # rclpy's own decoding of the good one
        with pytest.raises(BagFormatError) as caught:
            next(read)
    text = str(caught.value)
    assert "\n" not in text and f"a {topics.FLOAT64} message on /x" in text, text


def test_a_recording_with_an_undecodable_command_is_refused_in_one_line(tmp_path, capsys):
    bag = tmp_path / "bad_command.mcap"
    model = registry.get("hdc")
    now = [T0]
    dev = Device(model, {"model": "hdc", "rate_hz": 1000.0, "alpha_levels": 3}, lambda: now[0])
    with BagWriter(bag) as w:
        for c in dev.outputs:
            w.add_topic(f"/{c.topic}", c.type)
        dev.start(writer_sink(w))
        for i in range(20):
            now[0] += PERIOD
            dev.tick(now[0])
            if i == 10:
                w.write(f"/{topics.APPLIED_VALVE_VOLTAGE}", NOT_A_FLOAT64, now[0])
    with pytest.raises(BagFormatError, match="cannot decode"):
        resimulate(bag)
    code, _out, err = _run(capsys, ["simulate", "--input", str(bag)])
    errors = [line for line in err.splitlines() if "error:" in line]
    assert code == 2 and len(errors) == 1, err
    assert f"{topics.FLOAT64} message on /{topics.APPLIED_VALVE_VOLTAGE}" in errors[0]
