"""Recording that never lies: counts of what reached the file (full disk), and ``reindex``
of SIGKILLed and truncated bags, checked with mcap's reader and rosbags."""

from __future__ import annotations

import errno
import uuid
import warnings
from pathlib import Path

import pytest
from bag_helpers import cli
from bag_helpers import mcap_reader_set as _mcap_reader_set
from bag_helpers import raw_set as _raw_set
from bag_helpers import rosbags_values as _rosbags_values

from fuzzy_hdc_ros.bag.reader import BagReader
from fuzzy_hdc_ros.bag.reindex import default_output, reindex_bag
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import cdr
from fuzzy_hdc_ros.testing.synthetic_bags import write_synthetic_bag

REPO = Path(__file__).resolve().parents[2]
T0 = 1_700_000_000_000_000_000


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
    w.file.raw = _Disk(w.file.raw, budget)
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


# ---------------------------------------------------------------------- reindex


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
