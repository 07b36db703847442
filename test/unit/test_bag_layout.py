"""rosbag2's bag directory (``NAME/metadata.yaml`` + ``NAME/NAME_0.mcap``): written by
``open_bag``, read by every bag tool, checked against rosbag2-written directories and with
``rosbags`` (which reads a directory through its metadata.yaml) and mcap's own reader."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest
import yaml
from bag_helpers import cli, reference_dir, writer_sink

from fuzzy_hdc_ros.bag.errors import BagError, BagExistsError
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.writer import BagWriter, open_bag

T0 = 1_700_000_000_000_000_000
#: rosbag2_storage's YAML::convert<BagMetadata>::encode and <FileInformation>, in order
BAG_KEYS = [
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
]
TOPIC_KEYS = [
    "name",
    "type",
    "serialization_format",
    "offered_qos_profiles",
    "type_description_hash",
]
FILE_KEYS = ["path", "starting_time", "duration", "message_count"]


def _directories() -> Path:
    return reference_dir() / "directories"


def _write(name: Path, n: int = 30, **options) -> list[float]:
    """A bag with /u (Float64, i / 10) and a latched /levels; returns the /u values."""
    from std_msgs.msg import Float64, Float64MultiArray

    values = [i / 10 for i in range(n)]
    with open_bag(name, chunk_size=512, **options) as w:
        w.add_topic("/levels", "std_msgs/msg/Float64MultiArray", latched=True)
        w.write("/levels", Float64MultiArray(data=[0.0, 1.0]), T0)
        for i, v in enumerate(values):
            w.write("/u", Float64(data=v), T0 + (i + 1) * 10_000_000)
    return values


def test_directory_layout_and_metadata_yaml_as_rosbag2_writes_them(tmp_path: Path):
    from mcap.reader import make_reader

    bag = tmp_path / "run"
    _write(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    text = (bag / "metadata.yaml").read_text()
    # as rosbag2's own metadata.yaml files: the top key, two-space nesting of mappings, no
    # final newline (PyYAML's block layout, which yaml-cpp and rosbags read)
    assert text.startswith(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
    )
    assert not text.endswith("\n")
    assert "&id" not in text and "*id" not in text  # no YAML anchors or aliases
    doc = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert list(doc) == BAG_KEYS
    assert doc["message_count"] == 31
    assert doc["starting_time"]["nanoseconds_since_epoch"] == T0
    assert doc["duration"]["nanoseconds"] == 30 * 10_000_000
    assert doc["relative_file_paths"] == ["run_0.mcap"]
    assert [list(f) for f in doc["files"]] == [FILE_KEYS]
    assert doc["files"][0]["path"] == "run_0.mcap" and doc["files"][0]["message_count"] == 31
    assert doc["compression_format"] == "" and doc["compression_mode"] == ""
    assert doc["custom_data"] is None and doc["ros_distro"] == "jazzy"
    topics = {t["topic_metadata"]["name"]: t for t in doc["topics_with_message_count"]}
    assert {n: t["message_count"] for n, t in topics.items()} == {"/levels": 1, "/u": 30}
    for t in topics.values():
        assert list(t) == ["topic_metadata", "message_count"]
        assert list(t["topic_metadata"]) == TOPIC_KEYS
    (qos,) = topics["/levels"]["topic_metadata"]["offered_qos_profiles"]  # version 9: a list
    assert qos["durability"] == "transient_local" and qos["history"] == "keep_last"
    # the same metadata as the rosbag2 record inside the MCAP file (read by mcap's reader)
    with open(bag / "run_0.mcap", "rb") as fh:
        (meta,) = [m for m in make_reader(fh).iter_metadata() if m.name == "rosbag2"]
    assert yaml.safe_load(meta.metadata["serialized_metadata"]) == doc


def test_our_key_order_is_that_of_a_rosbag2_written_metadata_yaml():
    """The reference directories were written by rosbag2 (versions 6 and 8): the keys they
    share with ours come in the same order."""
    for d in sorted(_directories().iterdir()):
        ref = yaml.safe_load((d / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert [k for k in BAG_KEYS if k in ref] == list(ref), d.name
        for t in ref["topics_with_message_count"]:
            keys = list(t["topic_metadata"])
            assert [k for k in TOPIC_KEYS if k in keys] == keys, d.name
        assert [list(f) for f in ref["files"]] == [FILE_KEYS] * len(ref["files"])


def test_rosbags_and_mcap_read_a_written_directory(tmp_path: Path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "run"
    values = _write(bag, compression="zstd")
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:  # rosbags' rosbag2 reader: metadata.yaml, then the file
        assert reader.message_count == 31
        assert {c.topic: c.msgcount for c in reader.connections} == {"/levels": 1, "/u": 30}
        got = [
            store.deserialize_cdr(raw, c.msgtype).data
            for c, _t, raw in reader.messages()
            if c.topic == "/u"
        ]
    assert got == values
    inside = [m.ros_msg.data for m in read_ros2_messages(str(bag / "run_0.mcap"), ["/u"])]
    assert inside == values


def test_every_reader_of_ours_takes_the_directory(tmp_path: Path, capsys):
    bag = tmp_path / "run"
    values = _write(bag)
    with BagReader(bag) as r:
        assert r.path == bag / "run_0.mcap" and r.directory == bag
        assert [m.msg.data for m in r.messages(["/u"])] == values
        assert r.bag_size == sum(p.stat().st_size for p in bag.iterdir())
    assert cli(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "Files:             run_0.mcap" in out and "Messages:          31" in out
    assert cli(["info", "--verify", str(bag)]) == 0
    copy = tmp_path / "copy"
    assert cli(["reindex", str(bag), "-o", str(copy)]) == 0
    with BagReader(copy) as r:
        assert [m.msg.data for m in r.messages(["/u"])] == values


def test_reference_directories_written_by_rosbag2_open(capsys):
    for d, name, count in [
        ("test_bag_for_seek", "test_bag_for_seek_0.mcap", 5),
        ("bag_with_topics_and_service_events", "bag_with_topics_and_service_events.mcap", 10),
    ]:
        path = _directories() / d
        with BagReader(path) as r:
            assert r.path.name == name and r.message_count == count
            want = yaml.safe_load((path / "metadata.yaml").read_text())
            assert r.directory_metadata == want["rosbag2_bagfile_information"]
        assert cli(["info", str(path)]) == 0
        assert f"Files:             {name}" in capsys.readouterr().out


def test_killed_recording_without_metadata_yaml_is_read_and_reindexed(tmp_path: Path, capsys):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "killed"
    values = _write(bag, n=200)
    (bag / "metadata.yaml").unlink()
    data = (bag / "killed_0.mcap").read_bytes()
    (bag / "killed_0.mcap").write_bytes(data[: len(data) * 2 // 3])  # no summary any more
    with pytest.warns(UserWarning, match="no metadata.yaml"), BagReader(bag) as r:
        assert not r.has_summary and r.directory == bag
    assert cli(["reindex", str(bag)]) == 0
    assert "no metadata.yaml" in capsys.readouterr().err
    out = tmp_path / "killed.reindexed"  # the default: a directory beside it
    assert (out / "metadata.yaml").is_file() and (out / "killed.reindexed_0.mcap").is_file()
    with Reader(out) as reader:
        got = [c.topic for c, _t, _raw in reader.messages()]
    with BagReader(out) as r:
        recovered = [m.msg.data for m in r.messages(["/u"])]
    assert len(got) == len(recovered) + 1 and 0 < len(recovered) < len(values)
    assert recovered == values[: len(recovered)]


@pytest.mark.parametrize(
    ("setup", "match"),
    [
        ("empty", "no metadata.yaml and no .mcap file"),
        ("two", "2 .mcap files"),
        ("sqlite3", "storage 'sqlite3', not mcap"),
        ("split", r"split bag \(2 files\)"),
        ("missing", "missing"),
        ("file_compressed", "compression_mode 'file'"),
        ("garbage", "not a rosbag2 metadata file"),
    ],
)
def test_directories_we_cannot_read_are_one_line_errors(tmp_path: Path, capsys, setup, match):
    bag = tmp_path / "b"
    if setup in ("empty", "two"):
        bag.mkdir()
        if setup == "two":
            _write(tmp_path / "x.mcap")
            for n in ("b_0.mcap", "b_1.mcap"):
                shutil.copy(tmp_path / "x.mcap", bag / n)
    else:
        _write(bag)
        meta = bag / "metadata.yaml"
        doc = yaml.safe_load(meta.read_text())
        info = doc["rosbag2_bagfile_information"]
        change = {
            "sqlite3": {"storage_identifier": "sqlite3"},
            "split": {"relative_file_paths": ["b_0.mcap", "b_1.mcap"]},
            "missing": {"relative_file_paths": ["gone_0.mcap"]},
            "file_compressed": {"compression_mode": "file"},
        }
        info.update(change.get(setup, {}))
        text = yaml.safe_dump(doc, sort_keys=False)
        meta.write_text("rosbag2_bagfile_information: [unclosed" if setup == "garbage" else text)
    with pytest.raises(BagError, match=match):
        BagReader(bag)
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert cli(["info", str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0], err


def test_existing_directories_are_refused_or_reused_only_when_they_hold_a_bag(tmp_path: Path):
    bag = tmp_path / "run"
    _write(bag)
    with pytest.raises(BagExistsError, match="exists already"):
        open_bag(bag)
    values = _write(bag, n=3, overwrite=True)  # a bag's files only: replaced
    with BagReader(bag) as r:
        assert [m.msg.data for m in r.messages(["/u"])] == values
    (bag / "notes.txt").write_text("mine")
    with pytest.raises(BagError, match="not this bag's"):
        open_bag(bag, overwrite=True)
    assert (bag / "notes.txt").read_text() == "mine" and (bag / "run_0.mcap").exists()
    with pytest.raises(BagError, match="not a bag name"):
        open_bag(tmp_path / "..")


def test_a_mcap_name_is_one_file_and_the_default_compression_is_none(tmp_path: Path):
    """rosbag2_storage_mcap (Jazzy) writes uncompressed chunks unless told otherwise."""
    from mcap.reader import make_reader

    from fuzzy_hdc_ros.cli.main import build_parser
    from fuzzy_hdc_ros.device.spec import all_specs
    from fuzzy_hdc_ros.models import registry

    one = tmp_path / "one.mcap"
    _write(one)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.mcap"]
    with open(one, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert len(chunks) > 1 and {c.compression for c in chunks} == {""}
    with BagWriter(tmp_path / "w.mcap") as w:
        assert w.compression == "none"
    args = build_parser().parse_args(["record", "-a"])
    assert args.compression == "none" and args.output is None
    spec = {s.name: s for s in all_specs(registry.get("dry_friction"))}["record_compression"]
    assert spec.default == "none"


def test_simulate_input_takes_a_directory(tmp_path: Path, capsys):
    """A device run recorded into a bag directory re-simulates exactly (as from the file)."""
    from fuzzy_hdc_ros.device.device import Device
    from fuzzy_hdc_ros.interface import topics
    from fuzzy_hdc_ros.models import registry

    model = registry.get("dry_friction")
    types = {
        **{s: topics.MULTIARRAY for s in model.state_names},
        topics.ALPHA_LEVELS: topics.MULTIARRAY,
        topics.MODEL_CONFIG: topics.STRING,
        topics.APPLIED_VALVE_VOLTAGE: topics.FLOAT64,
        topics.JOINT_STATES: topics.JOINT_STATE,
    }
    now = [T0]
    bag = tmp_path / "dev"
    with open_bag(bag) as w:
        for name, type_name in types.items():
            w.add_topic(f"/{name}", type_name)

        params = {"model": "dry_friction", "rate_hz": 100.0, "dt": 1e-4, "alpha_levels": 3}
        dev = Device(model, params, clock=lambda: now[0], steady=lambda: now[0] - T0)
        dev.start(writer_sink(w))
        for i in range(40):
            if i == 10:
                dev.command(topics.VALVE_VOLTAGE, 0.7, now[0])
            now[0] += 10_000_000
            dev.tick(now[0])
    assert cli(["simulate", "--input", str(bag), "-o", str(tmp_path / "re.csv")]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "re-simulated" in line and line.endswith("max |difference| = 0"), line
