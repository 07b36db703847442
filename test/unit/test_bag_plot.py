"""plot: bands from a synthetic bag, fast path against the message-by-message path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from bag_helpers import cli

from fuzzy_hdc_ros.bag.bands import load_bands
from fuzzy_hdc_ros.testing.synthetic_bags import bounds_rows, write_synthetic_bag


def test_plot_writes_png(tmp_path: Path, capsys):
    bag = tmp_path / "s.mcap"
    write_synthetic_bag(bag, duration=2.0, rate_hz=1000, k=11, namespace="/hdc")
    out = tmp_path / "bands.png"
    assert cli(["plot", str(bag), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out


def test_bands_are_the_envelopes_of_the_cuts(tmp_path: Path):
    bag = tmp_path / "s.mcap"
    write_synthetic_bag(
        bag, duration=1.0, rate_hz=1000, k=4, states=("position", "velocity"), chunk_size=8192
    )
    data = load_bands(str(bag), max_points=100)
    assert data.fast_path and set(data.states) == {"position", "velocity"}
    assert np.allclose(data.alpha_levels, np.linspace(0, 1, 4))
    b = data.states["position"]
    assert b.messages == 1000 and b.lower.shape == (100, 4)
    rows = bounds_rows(np.arange(1000) / 1000.0, 4, 0.1, 0.0)
    bins = np.arange(1000) * 100 // 1000  # 10 messages per bin (1 ms apart, span 999 ms)
    for j in range(4):
        lo = np.array([rows[bins == i, 2 * j].min() for i in range(100)])
        hi = np.array([rows[bins == i, 2 * j + 1].max() for i in range(100)])
        assert np.allclose(b.lower[:, j], lo, rtol=0, atol=1e-12)
        assert np.allclose(b.upper[:, j], hi, rtol=0, atol=1e-12)
    # nested cuts stay nested after decimation
    assert np.all(np.diff(b.lower, axis=1) >= -1e-12) and np.all(np.diff(b.upper, axis=1) <= 1e-12)
    assert data.voltage is not None and data.voltage.messages == 1000


def test_truncated_bag_gives_the_same_bands(tmp_path: Path):
    bag = tmp_path / "s.mcap"
    write_synthetic_bag(bag, duration=1.0, rate_hz=500, k=3, chunk_size=4096)
    full = bag.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full[: len(full) - 200])  # summary gone, data intact
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        slow = load_bands(str(cut), max_points=50)
    fast = load_bands(str(bag), max_points=50)
    # both decode every topic of a chunk in one batch (the scan walks the chunks' records as
    # the reader of the finalized bag does)
    assert fast.fast_path and slow.fast_path
    for s in fast.states:
        assert np.array_equal(fast.states[s].lower, slow.states[s].lower)
        assert np.array_equal(fast.states[s].upper, slow.states[s].upper)
