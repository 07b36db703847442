"""Reading: reference bags, info output, damaged files, SIGKILL recovery, CLI exit codes."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pytest
from bag_helpers import REFERENCE_NAMES, cli, reference_bag

from fuzzy_hdc_ros.bag.errors import BagFormatError
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.testing.synthetic_bags import write_synthetic_bag

EXPECTED = {  # messages, decodable messages, warned types
    "only_topics": (7, 7, {"rosbag2_interfaces/msg/WriteSplitEvent"}),
    "services": (
        13,
        7,
        {"rosbag2_interfaces/msg/WriteSplitEvent", "example_interfaces/srv/AddTwoInts_Event"},
    ),
    "talker": (20, 20, set()),
    "wbag": (1246, 1246, set()),
    "seek": (5, 0, {"test_msgs/BasicTypes"}),
}


@pytest.mark.parametrize("key", sorted(REFERENCE_NAMES))
def test_reference_bags_open_and_decode(key: str):
    total, decodable, warned = EXPECTED[key]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with BagReader(reference_bag(key)) as r:
            assert r.has_summary and r.message_count == total
            assert sum(t.message_count for t in r.topics.values()) == total
            msgs = list(r.messages())
            raw = list(r.messages(raw=True))
    assert len(msgs) == decodable and len(raw) == total
    texts = [str(w.message) for w in caught]
    for t in warned:
        assert sum(t in x for x in texts) == 1, texts


def test_reference_talker_content():
    with BagReader(reference_bag("talker")) as r:
        data = [m.msg.data for m in r.messages(["/topic"])]
        assert r.topics["/topic"].offered_qos_profiles[0].reliability == "reliable"
    assert data[0] == "Hello, world! 0" and len(data) == 10


@pytest.mark.parametrize("key", sorted(REFERENCE_NAMES))
def test_info_on_reference_bags(key: str, capsys):
    path = reference_bag(key)
    assert cli(["info", str(path)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == "" and lines[1] == f"Files:             {path}"
    assert lines[3] == "Storage id:        mcap"
    assert lines[8].startswith("Messages:          ")
    assert "Topic information: Topic: " in out
    assert "| Serialization Format: cdr" in out


def test_info_service_lines(capsys):
    assert cli(["info", str(reference_bag("services"))]) == 0
    out = capsys.readouterr().out
    assert "Messages:          7\n" in out
    assert "Service:           2\n" in out
    assert (
        "Service: /add_two_ints | Type: example_interfaces/srv/AddTwoInts | "
        "Event Count: 6 | Serialization Format: cdr"
    ) in out
    assert "Topic: /parameter_events | Type: rcl_interfaces/msg/ParameterEvent | Count: 7" in out
    assert "_service_event" not in out


def test_info_of_our_bag(tmp_path: Path, capsys):
    path = tmp_path / "s.mcap"
    write_synthetic_bag(path, duration=0.5, rate_hz=100, k=3)
    assert cli(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "ROS Distro:        jazzy" in out and "Messages:          251" in out
    assert "Duration:          0.490000000s" in out
    assert "Topic: position | Type: std_msgs/msg/Float64MultiArray | Count: 50 |" in out


def _bag(tmp_path: Path) -> Path:
    path = tmp_path / "good.mcap"
    write_synthetic_bag(path, duration=2.0, rate_hz=500, k=5, chunk_size=16384)
    return path


def test_truncated_in_the_middle_recovers_complete_chunks(tmp_path: Path):
    good = _bag(tmp_path)
    with BagReader(good) as r:
        chunks = sorted(r.chunk_indexes, key=lambda c: c.chunk_start_offset)
        total = r.message_count
    assert len(chunks) >= 3
    cut_at = chunks[2].chunk_start_offset + chunks[2].chunk_length // 2
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(good.read_bytes()[:cut_at])
    with pytest.warns(UserWarning, match="no usable summary"):
        r = BagReader(bad)
    with r:
        rec = r.recovery
        assert rec is not None and rec.complete_chunks == 2 and rec.reason == "file is truncated"
        assert rec.lost_bytes == cut_at - chunks[2].chunk_start_offset
        got = list(r.messages(raw=True))
    assert 0 < len(got) == rec.messages < total
    assert "position" in {m.topic for m in got}


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "empty file"),
        (os.urandom(4096), "not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\xff", "truncated inside its header"),
    ],
)
def test_bad_files_give_clear_errors(tmp_path: Path, content: bytes, match: str, capsys):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(BagFormatError, match=match):
        BagReader(path)
    assert cli(["info", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0] and "Traceback" not in err[0]


def test_cli_exit_codes(tmp_path: Path, capsys):
    assert cli(["info", str(tmp_path / "missing.mcap")]) == 2
    assert "cannot open" in capsys.readouterr().err
    assert cli(["info"]) == 2
    good = _bag(tmp_path)
    assert cli(["plot", str(good), "-o", str(tmp_path / "p.png"), "--max-points", "1"]) == 2
    assert cli(["play", str(good), "--rate", "0"]) == 2
    assert cli(["play", str(good), "--remap", "nonsense"]) == 2
    assert cli(["play", str(good), "--topics", "/nope"]) == 2
    assert cli(["record", "-o", str(tmp_path / "r.mcap")]) == 2  # no topics, no --all
    assert cli(["record", "-o", str(good), "--all"]) == 2  # exists, no --overwrite
    assert cli(["plot", str(reference_bag("talker")), "-o", str(tmp_path / "q.png")]) == 2
