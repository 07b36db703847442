"""Checked bag input: damaged summaries, chunks, indexes and data sections, and a fuzz test.

The expectations come from the intact file read by mcap's own reader and decoded by
``mcap-ros2-support`` (independent of our reader): a value our tools give for a damaged file
must be one the intact file holds, or the damage must have been reported.
"""

from __future__ import annotations

import random
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from bag_helpers import cli
from bag_helpers import small_bag as _small_bag
from bag_helpers import summary_start as _summary_start

from fuzzy_hdc_ros.bag.bands import load_bands
from fuzzy_hdc_ros.bag.errors import BagDamageWarning, BagError
from fuzzy_hdc_ros.bag.integrity import Check
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.interface.topics import STATES


def _flipped(src: Path, dst: Path, offset: int, mask: int = 0x40) -> Path:
    data = bytearray(src.read_bytes())
    data[offset] ^= mask
    dst.write_bytes(data)
    return dst


class Original:
    """What the intact bag holds, read with mcap's reader and decoded by mcap-ros2-support."""

    def __init__(self, path: Path) -> None:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory

        with open(path, "rb") as fh:
            reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            self.topics = {
                c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()
            }
            self.messages = set()
            self.values: dict[tuple[str, int], set[float]] = {}
            for _s, ch, m, decoded in reader.iter_decoded_messages(log_time_order=False):
                self.messages.add((ch.topic, m.log_time, m.publish_time, bytes(m.data)))
                data = decoded.data if isinstance(decoded.data, float) else list(decoded.data)
                if ch.topic in STATES:  # (K, 2) rows: lower and upper of each level
                    for j, value in enumerate(data):
                        self.values.setdefault((ch.topic, j), set()).add(value)
                elif ch.topic == "applied_valve_voltage":
                    self.values.setdefault((ch.topic, 0), set()).add(data)
        with BagReader(path) as ours:
            self.info = _info_lines(path)
            self.count = ours.message_count


def _info_lines(path: Path) -> list[str]:
    from fuzzy_hdc_ros.cli.info import format_info

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with BagReader(path) as r:
            lines = format_info(r, "X").splitlines()
    return [x for x in lines if not x.startswith(("Files:", "Bag size:"))]


def _band_values_are_original(bands, original: Original) -> None:
    for state, b in bands.states.items():
        k = b.lower.shape[1]
        for j in range(k):
            assert set(b.lower[:, j].tolist()) <= original.values[(state, 2 * j)], state
            assert set(b.upper[:, j].tolist()) <= original.values[(state, 2 * j + 1)], state
    if bands.voltage is not None:
        v = original.values[("applied_valve_voltage", 0)]
        assert set(bands.voltage.lower[:, 0].tolist()) <= v
        assert set(bands.voltage.upper[:, 0].tolist()) <= v


# ---------------------------------------------------------------------- targeted damage
def test_intact_bag_is_fully_verified(tmp_path: Path):
    bag = _small_bag(tmp_path / "b.mcap", "zstd")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to warn about
        with BagReader(bag) as r:
            assert r.integrity.summary is Check.OK
            assert r.integrity.data_section is Check.NOT_READ  # only the summary was read
            integrity = r.verify()
    assert integrity.data_section is Check.OK and integrity.ok
    assert integrity.chunks_checked == integrity.chunks_total > 3
    assert integrity.unchecked() == []


def test_corrupted_topic_name_in_summary_is_never_printed(tmp_path: Path, capsys):
    bag = _small_bag(tmp_path / "b.mcap", "zstd")
    data = bag.read_bytes()
    at = data.index(b"velocity", _summary_start(data))  # the channel record in the summary
    bad = _flipped(bag, tmp_path / "bad.mcap", at + 2)  # "ve,ocity"
    assert cli(["info", "-t", str(bad)]) == 0
    out = capsys.readouterr()
    assert out.out.split() == list(Original(bag).topics)
    assert "summary CRC mismatch" in out.err
    assert cli(["info", str(bad)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [x for x in lines if not x.startswith(("Files:", "Bag size:"))] == Original(bag).info


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_flipped_byte_in_a_chunk_is_skipped_not_plotted(tmp_path: Path, compression: str, capsys):
    bag = _small_bag(tmp_path / "b.mcap", compression)
    original = Original(bag)
    with BagReader(bag) as r:
        chunk = r.chunk_indexes[2]
    # the sign and exponent byte of a double inside the chunk's records (uncompressed: a
    # velocity of -1e245 and the like; compressed: garbage)
    bad = _flipped(
        bag, tmp_path / "bad.mcap", chunk.chunk_start_offset + chunk.chunk_length - 2, 0xE0
    )
    with pytest.warns(BagDamageWarning, match=f"chunk at offset {chunk.chunk_start_offset}"):
        bands = load_bands(str(bad), max_points=50)
    _band_values_are_original(bands, original)
    assert bands.integrity.chunks_damaged == 1
    assert 0 < bands.states["velocity"].messages < 80
    assert cli(["plot", str(bad), "-o", str(tmp_path / "p.png")]) == 0
    err = capsys.readouterr().err
    assert "CRC mismatch" in err or "cannot decompress" in err
    with BagReader(bad) as r, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = {(m.topic, m.log_time_ns, m.publish_time_ns, m.data) for m in r.messages(raw=True)}
        assert got < original.messages and r.integrity.chunks_damaged == 1


def test_damaged_message_index_is_not_trusted(tmp_path: Path):
    bag = _small_bag(tmp_path / "b.mcap", "none")
    with BagReader(bag) as r:
        chunk = r.chunk_indexes[1]
        cid = next(c for c, i in r.channels.items() if i.name == "position")
    offset = chunk.message_index_offsets[cid] + 15 + 8  # the first entry's record offset
    bad = _flipped(bag, tmp_path / "bad.mcap", offset, 0x08)  # now points 8 bytes further
    fine = load_bands(str(bag), max_points=40)
    with pytest.warns(BagDamageWarning, match="data-section CRC mismatch"):
        got = load_bands(str(bad), max_points=40)  # the chunks' own records are read
    with BagReader(bad) as r, pytest.warns(BagDamageWarning, match="message index does not match"):
        assert not r.verify().ok  # info --verify names the index
    for s in fine.states:  # nothing lost, nothing changed
        assert np.array_equal(got.states[s].lower, fine.states[s].lower)
        assert np.array_equal(got.states[s].upper, fine.states[s].upper)
    assert got.integrity.data_section is Check.MISMATCH  # the index is in the data section


def test_damage_outside_chunks_is_found_by_the_data_section_crc(tmp_path: Path, capsys):
    bag = _small_bag(tmp_path / "b.mcap", "zstd")
    data = bag.read_bytes()
    at = data.index(b"ros_distro: jazzy")  # the rosbag2 metadata record, outside all chunks
    bad = _flipped(bag, tmp_path / "bad.mcap", at + len("ros_distro: jaz"), 0x20)  # jazZy
    assert cli(["info", str(bad)]) == 0  # the summary alone cannot see it, and says so
    err = capsys.readouterr().err
    assert "not verified: data-section CRC (not all of the data section read)" in err
    assert cli(["info", "--verify", str(bad)]) == 1
    out = capsys.readouterr()
    assert "data-section CRC mismatch" in out.err and "Integrity:" in out.out
    with pytest.warns(BagDamageWarning, match="data-section CRC mismatch"):
        load_bands(str(bad))


def test_summary_without_data_end_and_other_writers(tmp_path: Path):
    """Bags from rosbag2 (libmcap) have no data-section CRC: reported as absent, not as
    damage; chunk and summary CRCs are checked."""
    from bag_helpers import reference_bag

    with BagReader(reference_bag("wbag")) as r:
        integrity = r.verify()
    assert integrity.ok and integrity.summary is Check.OK
    assert integrity.data_section is Check.ABSENT
    assert integrity.chunks_checked == integrity.chunks_total == 1
    assert integrity.unchecked() == ["data-section CRC (none in this file)"]


def test_unchunked_file_is_read_with_crcs(tmp_path: Path):
    from mcap.writer import Writer

    from fuzzy_hdc_ros.bag import msgdefs
    from fuzzy_hdc_ros.interface import cdr

    path = tmp_path / "flat.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh, use_chunking=False, enable_data_crcs=True)
        w.start(profile="ros2", library="test")
        enc, text = msgdefs.message_definition("std_msgs/msg/Float64")
        sid = w.register_schema("std_msgs/msg/Float64", enc, text.encode())
        cid = w.register_channel("/u", "cdr", sid)
        for i in range(5):
            w.add_message(cid, 10 + i, cdr.encode_float64(i / 2), 10 + i)
        w.finish()
    with BagReader(path) as r:
        assert r.has_loose_messages and r.message_count == 5
        got = [cdr.decode_float64(m.data) for m in r.messages(raw=True)]
        assert r.verify().data_section is Check.OK
    assert got == [0.0, 0.5, 1.0, 1.5, 2.0]


# ---------------------------------------------------------------------- fuzz
CASES = 200
SEED = 20261215


def _mutations(rng: random.Random, data: bytes, n: int) -> list[tuple[str, bytes]]:
    """``n`` damaged copies: truncations, and one to three flipped bytes anywhere, in the
    summary or in a chunk."""
    size, summary = len(data), _summary_start(data)
    out = []
    for i in range(n):
        kind = i % 4
        if kind == 0:
            cut = rng.randrange(0, size)
            out.append((f"truncated at {cut}", data[:cut]))
            continue
        b = bytearray(data)
        lo, hi = {1: (0, size), 2: (summary, size), 3: (8, summary)}[kind]
        flips = []
        for _ in range(rng.randint(1, 3)):
            at, mask = rng.randrange(lo, hi), rng.randrange(1, 256)
            b[at] ^= mask
            flips.append(f"{at}^{mask:#x}")
        out.append(("flipped " + ",".join(flips), bytes(b)))
    return out


def _check_case(path: Path, original: Original) -> str:
    """Everything our tools give for the damaged file is original, or damage was reported;
    returns "refused" or "reported" (or "clean" when neither)."""
    try:
        reader = BagReader(path)
    except BagError as exc:  # refused in one line
        assert "\n" not in str(exc)
        return "refused"
    with reader:
        reported = lambda: bool(reader.integrity.damage)  # noqa: E731
        got = set()
        try:
            for m in reader.messages(raw=True):
                got.add((m.topic, m.log_time_ns, m.publish_time_ns, m.data))
        except BagError as exc:
            assert "\n" not in str(exc)
            assert reported() or reader.recovery is not None
        assert got <= original.messages  # nothing altered, nothing invented
        if got != original.messages:
            assert reported()  # and nothing lost silently
        names = {i.name for i in reader.channels.values()}
        assert names <= set(original.topics) or reported()
        if not reported():
            assert reader.message_count == original.count
            lines = _info_lines(path)
            distro_checked = reader.integrity.data_section is not Check.NOT_READ
            for mine, want in zip(lines, original.info, strict=True):
                assert mine == want or (mine.startswith("ROS Distro:") and not distro_checked)
        status = "reported" if reported() else "clean"
    try:
        bands = load_bands(str(path), max_points=30)
    except (BagError, ValueError) as exc:  # ValueError: a malformed CDR message, one line
        assert "\n" not in str(exc)
        return status
    _band_values_are_original(bands, original)
    return status


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_fuzz_truncations_and_flipped_bytes(tmp_path: Path, compression: str):
    """CASES/2 damaged copies per compression (seeded): no traceback, no hang, no silently
    wrong value (a value matches the intact bag or the damage was reported). Every byte of
    our bags is under a CRC or a structural check, so every copy is refused or reported."""
    bag = _small_bag(tmp_path / "b.mcap", compression)
    original = Original(bag)
    rng = random.Random(f"{SEED}-{compression}")
    slowest = 0.0
    outcomes: dict[str, int] = {}
    for i, (what, data) in enumerate(_mutations(rng, bag.read_bytes(), CASES // 2)):
        path = tmp_path / f"case{i}.mcap"
        path.write_bytes(data)
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                status = _check_case(path, original)
            except AssertionError as exc:
                raise AssertionError(f"case {i} ({what}): {exc}") from exc
            assert status != "clean", f"case {i} ({what}): damage not noticed"
            outcomes[status] = outcomes.get(status, 0) + 1
            assert cli(["info", str(path)]) in (0, 2), what
            assert cli(["info", "--verify", str(path)]) in (0, 1, 2), what
        slowest = max(slowest, time.perf_counter() - t)
        path.unlink()
    assert slowest < 20.0  # no case anywhere near a hang
    assert outcomes.get("reported", 0) > CASES // 4  # most damage is survivable
    print(
        f"{CASES // 2} cases ({compression}): {outcomes}, slowest {slowest:.2f} s", file=sys.stderr
    )
