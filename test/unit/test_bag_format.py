"""The bag format as written: definitions, QoS, metadata, third-party readers, write errors."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzy_hdc_ros.bag import msgdefs
from fuzzy_hdc_ros.bag.errors import BagError, BagWriteError, TypeNotFoundError
from fuzzy_hdc_ros.bag.qos import QosProfile, dump_profiles, parse_profiles
from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.errors import FuzzyHdcError
from fuzzy_hdc_ros.interface import cdr

T0 = 1_700_000_000_000_000_000


def _bounds(k: int, i: int):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    m.layout.dim = [
        MultiArrayDimension(label="alpha", size=k, stride=2 * k),
        MultiArrayDimension(label="bound", size=2, stride=2),
    ]
    m.data = [float(i) + j * 0.25 for j in range(2 * k)]
    return m


def _sample_messages():
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String

    js = JointState(name=["piston"], position=[0.05], velocity=[-0.01], effort=[1234.5])
    js.header.stamp = Time(sec=1_700_000_000, nanosec=5)
    js.header.frame_id = "base"
    diag = DiagnosticArray()
    diag.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.WARN,
            name="fuzzy_hdc: model",
            message="ok-ish",
            hardware_id="hdc",
            values=[KeyValue(key="ticks", value="42")],
        )
    ]
    return {
        "/position": ("std_msgs/msg/Float64MultiArray", _bounds(3, 7)),
        "/applied_valve_voltage": ("std_msgs/msg/Float64", Float64(data=-0.375)),
        "/joint_states": ("sensor_msgs/msg/JointState", js),
        "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", diag),
        "/chatter": ("std_msgs/msg/String", String(data="hällo wörld")),
    }


@pytest.fixture
def sample_bag(tmp_path: Path) -> Path:
    path = tmp_path / "sample.mcap"
    msgs = _sample_messages()
    with BagWriter(path, chunk_size=1024) as w:
        w.add_topic("/alpha_levels", "std_msgs/msg/Float64MultiArray", latched=True)
        for i in range(20):
            for topic, (_type, msg) in msgs.items():
                w.write(topic, msg, T0 + i * 1_000_000, T0 + i * 1_000_000 - 17)
    return path


_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "string", "wstring"} | {
    f"{u}int{n}" for u in ("", "u") for n in (8, 16, 32, 64)
}


def _sections(text: str, root: str) -> dict[str, list[str]]:
    """A ros2msg definition as {type: its field and constant lines}, independent of comments,
    spacing and of whether a field's type is written with its package."""
    out, name = {}, root
    for section in re.split(r"\n?={80}\n", text):
        lines = [re.sub(r"\s+", " ", x.split("#")[0].strip()) for x in section.splitlines()]
        lines = [x for x in lines if x]
        if lines and lines[0].startswith("MSG: "):
            name = lines.pop(0)[5:]
        fields = []
        for line in lines:
            kind, rest = line.split(" ", 1)
            base = re.match(r"[A-Za-z0-9_/]+", kind).group(0)
            if "/" not in base and base not in _PRIMITIVES:
                kind = f"{name.split('/')[0]}/{kind}"
            fields.append(f"{kind} {rest}")
        out[name] = fields
    return out


def test_definitions_and_hashes_are_those_rosbag2_recorded():
    """The reference bags were written by rosbag2: for every installed type in them, our
    definition has the same sections (the type, then each dependency once after a line of 80
    ``=`` and ``MSG: pkg/Type``) with the same fields, and our type hash is theirs."""
    from bag_helpers import reference_dir
    from mcap.reader import make_reader

    compared = set()
    for path in sorted(reference_dir().rglob("*.mcap")):
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            if not msgdefs.is_installed(schema.name) or schema.name in compared:
                continue
            enc, text = msgdefs.message_definition(schema.name)
            assert enc == schema.encoding == "ros2msg"
            assert text.count("=" * 80 + "\nMSG: ") == len(_sections(text, schema.name)) - 1
            assert _sections(text, schema.name) == _sections(schema.data.decode(), schema.name)
            if ch.metadata.get("topic_type_hash"):
                assert msgdefs.type_hash(schema.name) == ch.metadata["topic_type_hash"]
            compared.add(schema.name)
    assert {"std_msgs/msg/String", "rcl_interfaces/msg/ParameterEvent"} <= compared
    _, text = msgdefs.message_definition("std_msgs/msg/Float64MultiArray")
    assert list(_sections(text, "std_msgs/msg/Float64MultiArray")) == [
        "std_msgs/msg/Float64MultiArray",
        "std_msgs/MultiArrayLayout",
        "std_msgs/MultiArrayDimension",
    ]


def test_definition_dependencies_are_deduplicated():
    _, text = msgdefs.message_definition("diagnostic_msgs/msg/DiagnosticArray")
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert len(names) == len(set(names))
    assert "diagnostic_msgs/DiagnosticStatus" in names and "diagnostic_msgs/KeyValue" in names
    assert "builtin_interfaces/Time" in names and "std_msgs/Header" in names
    # the old-style name resolves to the same definition
    assert msgdefs.message_definition("diagnostic_msgs/DiagnosticArray")[1] == text


def test_type_hash_and_missing_types():
    h = msgdefs.type_hash("std_msgs/msg/Float64MultiArray")
    assert h.startswith("RIHS01_") and len(h) == 7 + 64
    with pytest.raises(TypeNotFoundError):
        msgdefs.import_type("test_msgs/BasicTypes")
    with pytest.raises(TypeNotFoundError):
        msgdefs.message_definition("rosbag2_interfaces/msg/WriteSplitEvent")
    assert issubclass(TypeNotFoundError, FuzzyHdcError)


def test_qos_yaml_like_rosbag2_and_both_versions_parse():
    text = dump_profiles([QosProfile.latched()])
    assert text.startswith("- history: keep_last\n  depth: 1\n  reliability: reliable\n")
    assert "  durability: transient_local\n  deadline:\n    sec: 9223372036\n" in text
    assert not text.endswith("\n")
    assert parse_profiles(text) == [QosProfile.latched()]
    old = (
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n"
        "    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
    )
    (p,) = parse_profiles(old)
    assert (p.history, p.reliability, p.durability, p.liveliness) == (
        "unknown",
        "reliable",
        "transient_local",
        "automatic",
    )


def test_header_channels_and_metadata(sample_bag: Path):
    from mcap.reader import make_reader

    with open(sample_bag, "rb") as fh:
        r = make_reader(fh)
        assert r.get_header().profile == "ros2"
        summary = r.get_summary()
        assert summary.statistics.message_count == 100
        assert summary.statistics.chunk_count > 1
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr" and schema.encoding == "ros2msg"
            assert schema.data.decode() == msgdefs.message_definition(schema.name)[1]
            assert ch.metadata["topic_type_hash"] == msgdefs.type_hash(schema.name)
            (qos,) = parse_profiles(ch.metadata["offered_qos_profiles"])
            want = "transient_local" if ch.topic == "/alpha_levels" else "volatile"
            assert qos.durability == want
        (meta,) = [m for m in r.iter_metadata() if m.name == "rosbag2"]
    doc = yaml.safe_load(meta.metadata["serialized_metadata"])
    assert doc["version"] == 9 and doc["storage_identifier"] == "mcap"
    assert doc["ros_distro"] == "jazzy" and doc["message_count"] == 100
    assert doc["duration"]["nanoseconds"] == 19_000_000
    assert doc["starting_time"]["nanoseconds_since_epoch"] == T0
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in doc["topics_with_message_count"]
    }
    assert counts == {
        "/alpha_levels": 0,
        "/position": 20,
        "/applied_valve_voltage": 20,
        "/joint_states": 20,
        "/diagnostics": 20,
        "/chatter": 20,
    }
    topic = doc["topics_with_message_count"][1]["topic_metadata"]
    assert topic["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert doc["relative_file_paths"] == ["sample.mcap"]
    assert doc["files"][0]["message_count"] == 100


def _check_values(topic: str, msg) -> None:
    want = _sample_messages()[topic][1]
    if topic == "/position":
        assert list(msg.data) == list(want.data)
        assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
            ("alpha", 3, 6),
            ("bound", 2, 2),
        ]
    elif topic == "/applied_valve_voltage":
        assert msg.data == want.data
    elif topic == "/joint_states":
        assert list(msg.name) == ["piston"] and msg.header.frame_id == "base"
        assert list(msg.effort) == [1234.5] and msg.header.stamp.nanosec == 5
    elif topic == "/diagnostics":
        s = msg.status[0]
        level = s.level if isinstance(s.level, int) else s.level[0]  # byte: int or bytes
        assert (level, s.name, s.values[0].key, s.values[0].value) == (
            1,
            "fuzzy_hdc: model",
            "ticks",
            "42",
        )
    elif topic == "/chatter":
        assert msg.data == "hällo wörld"


def test_mcap_ros2_support_reads_our_values(sample_bag: Path):
    from mcap_ros2.reader import read_ros2_messages

    seen: dict[str, int] = {}
    for m in read_ros2_messages(str(sample_bag)):
        _check_values(m.channel.topic, m.ros_msg)
        assert m.publish_time_ns == m.log_time_ns - 17
        seen[m.channel.topic] = seen.get(m.channel.topic, 0) + 1
    assert seen == dict.fromkeys(_sample_messages(), 20)


def test_rosbags_reads_our_values(sample_bag: Path):
    from rosbags.highlevel import AnyReader

    seen: dict[str, int] = {}
    with AnyReader([sample_bag]) as reader:
        for conn, _t, raw in reader.messages():
            _check_values(conn.topic, reader.deserialize(raw, conn.msgtype))
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
    assert seen == dict.fromkeys(_sample_messages(), 20)


def test_our_reader_round_trip_raw_and_decoded(sample_bag: Path, tmp_path: Path):
    with BagReader(sample_bag) as r:
        assert r.has_summary and r.message_count == 100 and r.ros_distro == "jazzy"
        assert r.topics["/alpha_levels"].offered_qos_profiles[0].durability == "transient_local"
        decoded = list(r.messages())
        raw = list(r.messages(["/chatter"], raw=True))
    for m in decoded:
        _check_values(m.topic, m.msg)
    times = [m.log_time_ns for m in decoded]
    assert times == sorted(times)
    # bytes written through the recorder path come back unchanged
    out = tmp_path / "copy.mcap"
    with BagWriter(out, compression="lz4") as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for m in raw:
            w.write("/chatter", m.data, m.log_time_ns, m.publish_time_ns)
    with BagReader(out) as r2:
        assert [m.data for m in r2.messages(raw=True)] == [m.data for m in raw]


def test_uncompressed_and_thread_safe_writes(tmp_path: Path):
    import threading

    from std_msgs.msg import Float64

    path = tmp_path / "threads.mcap"
    with BagWriter(path, compression="none", chunk_size=2048) as w:

        def work(k: int) -> None:
            for i in range(300):
                w.write(f"/t{k}", Float64(data=float(i)), T0 + i * 1000 + k)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    with BagReader(path) as r:
        assert {n: t.message_count for n, t in r.topics.items()} == {
            f"/t{k}": 300 for k in range(4)
        }
        values = sorted(m.msg.data for m in r.messages(["/t2"]))
    assert values == [float(i) for i in range(300)]


@pytest.mark.parametrize(
    ("compression", "interval"), [("zstd", None), ("none", None), ("zstd", 0.4)]
)
def test_batches_write_the_same_bytes_as_single_messages(
    tmp_path: Path, compression: str, interval: float | None
):
    """``write_batch`` and ``write`` one message at a time write byte-identical files, which
    mcap's reader reads back message for message in file order."""
    import random

    rng = random.Random(3)
    items = []
    for i in range(3000):  # several chunks, out-of-order log times, four channels
        topic = f"/t{rng.randrange(4)}"
        t = T0 + i * 1_000_000 + rng.randrange(-5_000_000, 5_000_000)
        items.append((topic, bytes(rng.randrange(256) for _ in range(rng.randrange(8, 200))), t))
    paths = []
    for batched in (True, False):
        (tmp_path / f"{batched}").mkdir()
        path = tmp_path / f"{batched}" / "bag.mcap"  # the name is in the metadata
        w = BagWriter(path, compression=compression, chunk_size=4096, chunk_interval=interval)
        for k in range(4):
            w.add_topic(f"/t{k}", "std_msgs/msg/Float64MultiArray")
        if batched:  # batches of random length, some across chunk boundaries
            i = 0
            while i < len(items):
                n = rng.randrange(1, 300)
                topics, data, times = zip(*items[i : i + n], strict=True)
                assert w.write_batch(topics, data, times, [t + 7 for t in times]) == len(data)
                i += n
        else:
            for topic, data, t in items:
                assert w.write(topic, data, t, t + 7)
        assert w.flushed < w.written == len(items)  # the open chunk is not in the file yet
        w.close()
        assert w.flushed == w.written and w.pending == 0
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    from mcap.reader import make_reader

    with open(paths[0], "rb") as fh:  # mcap's reader: every message, in file order
        got = [
            (c.topic, m.data, m.log_time, m.publish_time - 7)
            for _s, c, m in make_reader(fh, validate_crcs=True).iter_messages(log_time_order=False)
        ]
    assert got == [(topic, data, t, t) for topic, data, t in items]


def test_public_surface_lists_what_it_exports():
    import fuzzy_hdc_ros.bag as bag

    for name in bag.__all__:
        assert getattr(bag, name) is not None
    assert bag.BagReader is BagReader and bag.BagWriter is BagWriter
    with pytest.raises(AttributeError):
        _ = bag.no_such_name


def test_existing_bag_is_not_overwritten_unless_asked(tmp_path: Path):
    from fuzzy_hdc_ros.bag.errors import BagExistsError

    path = tmp_path / "b.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(BagExistsError) as err:
        BagWriter(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    assert path.read_bytes() == b"precious"
    with BagWriter(path, overwrite=True) as w:
        w.add_topic("/a", "std_msgs/msg/Float64")
        w.write("/a", cdr.encode_float64(1.5), T0)
    with BagReader(path) as r:
        assert [cdr.decode_float64(m.data) for m in r.messages(raw=True)] == [1.5]


def test_write_batch_rejects_unknown_topics_and_ragged_input_before_writing(tmp_path: Path):
    w = BagWriter(tmp_path / "b.mcap")
    w.add_topic("/a", "std_msgs/msg/Float64")
    with pytest.raises(BagError, match="unknown topic /b"):
        w.write_batch(["/a", "/b"], [b"x" * 12, b"y" * 12], [T0, T0])
    with pytest.raises(BagError, match="one topic, log time and publish time"):
        w.write_batch(["/a"], [b"x" * 12, b"y" * 12], [T0, T0])
    assert w.write_batch([], [], []) == 0
    assert w.written == 0 and w.message_counts() == {"/a": 0}
    w.close()
    with BagReader(tmp_path / "b.mcap") as r:
        assert r.topics["/a"].message_count == 0


def test_unwritable_path_and_full_disk_raise_bag_write_error(tmp_path: Path):
    with pytest.raises(BagWriteError, match="cannot create bag"):
        BagWriter(tmp_path / "no" / "such" / "dir.mcap")
    if Path("/dev/full").exists():
        with pytest.raises(BagWriteError, match="No space left"):
            BagWriter("/dev/full", overwrite=True)
    assert issubclass(BagWriteError, BagError) and issubclass(BagError, FuzzyHdcError)


class _Failing:
    """A file whose writes fail with ENOSPC once armed."""

    def __init__(self, fh):
        self.fh, self.armed = fh, False

    def write(self, data):
        if self.armed:
            raise OSError(28, "No space left on device")
        return self.fh.write(data)

    def __getattr__(self, name):
        return getattr(self.fh, name)


@pytest.mark.parametrize("mode", ["raise", "drop"])
def test_io_error_during_writes(tmp_path: Path, mode: str):
    from std_msgs.msg import Float64

    w = BagWriter(tmp_path / "x.mcap", chunk_size=256, on_error=mode)
    w.file.raw = _Failing(w.file.raw)
    w.write("/u", Float64(data=1.0), T0)
    w.file.raw.armed = True
    results = []
    if mode == "raise":
        with pytest.raises(BagWriteError, match="No space left"):
            for i in range(100):
                w.write("/u", Float64(data=1.0), T0 + i)
        assert w.failed
        with pytest.raises(BagWriteError):
            w.write("/u", Float64(data=1.0), T0)
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            results = [w.write("/u", Float64(data=1.0), T0 + i) for i in range(100)]
        assert w.failed and w.dropped >= 1 and not all(results)
        assert sum(1 for c in caught if "No space left" in str(c.message)) == 1
        assert w.dropped == results.count(False)
    w.close()  # never raises after the failure


@pytest.mark.parametrize("mode", ["raise", "drop"])
def test_io_error_during_a_batch(tmp_path: Path, mode: str):
    w = BagWriter(tmp_path / "x.mcap", chunk_size=256, on_error=mode)
    w.add_topic("/u", "std_msgs/msg/Float64")
    w.file.raw = _Failing(w.file.raw)
    w.file.raw.armed = True
    items = (["/u"] * 100, [b"\0\1\0\0" + bytes(8)] * 100, [T0 + i for i in range(100)])
    if mode == "raise":
        with pytest.raises(BagWriteError, match="No space left"):
            w.write_batch(*items)
    else:
        with pytest.warns(RuntimeWarning, match="No space left"):
            n = w.write_batch(*items)
        assert w.failed and n < 100 and w.written == n and w.dropped == 100 - n
        assert w.write_batch(*items) == 0 and w.dropped == 200 - n
    w.close()  # never raises after the failure


@settings(max_examples=60, deadline=None)
@given(
    k=st.integers(0, 12),
    values=st.lists(st.floats(allow_nan=False), min_size=0, max_size=30),
    label=st.text(alphabet="abcxyz_", min_size=0, max_size=7),
)
def test_fast_decoder_matches_rclpy(k: int, values: list[float], label: str):
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    m.layout.dim = [
        MultiArrayDimension(label=label, size=k, stride=2 * k),
        MultiArrayDimension(label="bound", size=2, stride=2),
    ]
    m.layout.data_offset = k
    m.data = values
    data = serialize_message(m)
    d = cdr.decode_multiarray(data)
    assert list(d.data) == values
    assert d.dims == ((label, k, 2 * k), ("bound", 2, 2)) and d.data_offset == k
    ours = cdr.encode_multiarray(d.dims, values, k)
    back = deserialize_message(ours, Float64MultiArray)
    assert list(back.data) == values and back.layout.dim[0].label == label
    # batch decoding of several copies at odd offsets
    buf = b"\x00" * 3 + data + b"\x07" * 5 + data
    starts = np.array([3, 3 + len(data) + 5])
    rows, _ = cdr.decode_batch(buf, starts, np.array([len(data)] * 2))
    assert rows.shape == (2, len(values)) and np.array_equal(rows[1], np.array(values))


def test_fast_decoder_rejects_garbage():
    with pytest.raises(ValueError):
        cdr.decode_multiarray(b"\x00\x01\x00\x00\xff\xff\xff\xff")
    with pytest.raises(ValueError):
        cdr.decode_multiarray(b"")
    with pytest.raises(ValueError):
        cdr.decode_float64(b"\x01\x00\x00\x00" + b"\x00" * 8)


def test_definitions_are_found_without_ament_prefix_path(monkeypatch):
    """``.venv/bin/fuzzy-hdc record`` as the README writes it (no AMENT_PREFIX_PATH): the
    definitions and hashes come from this environment's ament index, the same as with it."""
    caches = (msgdefs.message_definition, msgdefs.type_hash, msgdefs._store)
    name = "sensor_msgs/msg/JointState"
    want = (msgdefs.message_definition(name), msgdefs.type_hash(name))
    for cache in caches:
        cache.cache_clear()
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    try:
        assert (msgdefs.message_definition(name), msgdefs.type_hash(name)) == want
        assert want[1].startswith("RIHS01_") and "MSG: std_msgs/Header" in want[0][1]
    finally:
        for cache in caches:
            cache.cache_clear()
