"""Band pictures a user can read: the deviation panel, time ticks on every panel, the legend
outside the data, log axes on the data's decades, overlays aligned by time stamps, windows,
and the setpoint of a closed loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bag_helpers import cli

from fuzzy_hdc_ros.bag.bands import BandData, Bands, load_aligned, load_bands
from fuzzy_hdc_ros.bag.writer import BagWriter
from fuzzy_hdc_ros.interface import topics, wire
from fuzzy_hdc_ros.offline.plotting import decade_limits, plot_bands, zoom_limit
from fuzzy_hdc_ros.testing.synthetic_bags import bounds_rows, write_synthetic_bag

START = 1_700_000_000_000_000_000


@pytest.fixture
def figures(monkeypatch):
    """The figures plot_bands closes, kept open for the test."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kept = []
    monkeypatch.setattr(plt, "close", kept.append)
    yield kept
    for fig in kept:
        fig.clf()


def _thin_band(n: int = 400) -> BandData:
    """A position that moves 0.1 m with a band of 1 mm: a line on the absolute axis."""
    t = np.linspace(0.0, 4.0, n)
    mid = 0.1 + 0.05 * np.sin(t)
    half = 5e-4 * np.linspace(1.0, 0.0, 3)[None, :] * (1 + 0 * t[:, None])
    data = BandData(alpha_levels=np.linspace(0, 1, 3))
    data.states["position"] = Bands("position", t, mid[:, None] - half, mid[:, None] + half)
    w = np.where(t < 2, 1e-15, 1e-2)  # a velocity band that collapses to round-off
    data.states["velocity"] = Bands("velocity", t, -w[:, None] * np.ones((1, 3)),
                                    w[:, None] * np.ones((1, 3)))  # fmt: skip
    u = np.sin(t)
    data.voltage = Bands("u", t, u[:, None], u[:, None], mean=u)
    return data


def test_each_panel_has_time_ticks_and_the_legend_covers_no_data(tmp_path, figures):
    plot_bands(_thin_band(), tmp_path / "p.png", title="thin")
    (fig,) = figures
    fig.canvas.draw()
    shown = [a for a in fig.axes if a.axison]
    assert len(shown) == 2 * 3 + 1  # two states x (bands, deviation, width), the input
    for ax in shown:
        labels = [t.get_text() for t in ax.get_xticklabels() if t.get_visible()]
        assert any(labels), ax.get_ylabel()
    assert all(ax.get_legend() is None for ax in fig.axes)  # no legend inside a panel
    (legend,) = fig.legends
    box = legend.get_window_extent()
    for ax in shown:
        assert not box.overlaps(ax.get_window_extent()), ax.get_ylabel()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts[:3] == ["support (α=0)", "core (α=1)", "core midpoint"]


def test_the_deviation_panel_fills_with_a_band_thin_on_the_absolute_axis(tmp_path, figures):
    plot_bands(_thin_band(), tmp_path / "p.png")
    (fig,) = figures
    ax, dax, wax = fig.axes[:3]
    lo, hi = ax.get_ylim()
    assert 1e-3 / (hi - lo) < 0.02  # the 1 mm band: under 2 % of the absolute panel
    dlo, dhi = dax.get_ylim()
    assert dlo == pytest.approx(-dhi)
    assert 0.4 < 1e-3 / (dhi - dlo) <= 1.0  # more than 40 % of the deviation panel
    assert wax.get_yscale() == "log"


def test_log_axes_span_the_data_decades():
    # a dip of 1 % of the time leaves the axis on the decades where the widths are
    dipped = np.r_[np.full(99, 2e5), np.full(99, 3e6), 1e-9, 1e-9]
    assert decade_limits(dipped) == (1e5, 1e7)
    assert decade_limits(np.array([3e-4, 5e-3, 0.0, np.nan])) == (1e-4, 1e-2)
    # growth over 17 decades (rule 1 from 4e-6): at most 14 below the top
    assert decade_limits(np.geomspace(4e-6, 3e11, 1000)) == (1e-2, 1e12)
    # a value on a decade would sit on the frame: one decade more on that side
    assert decade_limits(np.array([1e-2])) == (1e-3, 1e-1)
    assert decade_limits(np.array([0.0, np.nan])) is None


def test_the_zoom_follows_the_band_most_of_the_time():
    reach = np.r_[np.full(990, 1e-3), np.full(10, 1.0)]  # 1 % of the time a spike
    dev = np.stack([-reach, reach], axis=1)
    assert zoom_limit(dev) == pytest.approx(1.15e-3)
    assert zoom_limit(np.zeros((5, 2))) is None


def test_overlay_bags_share_the_clock_of_their_time_stamps(tmp_path, capsys):
    a, b, far = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "far.mcap"
    write_synthetic_bag(a, duration=2.0, rate_hz=100, k=3, start_ns=START)
    write_synthetic_bag(b, duration=1.0, rate_hz=100, k=3, start_ns=START + 700_000_000)
    write_synthetic_bag(far, duration=1.0, rate_hz=100, k=3, start_ns=START + 3600 * 10**9)
    (da, db), aligned = load_aligned([str(a), str(b)], max_points=100)
    assert aligned
    pa, pb = da.states["position"], db.states["position"]
    # one message per bin: a's at i/100 s, b's at 0.7 + i/100 s on the same axis
    assert pa.t[0] < 0.02 and 0.7 <= pb.t[0] < 0.72  # b began 0.7 s after a
    assert pb.t[-1] == pytest.approx(pa.t[-1] - 0.3, abs=0.02)  # and ended 0.3 s before
    (_, dfar), aligned = load_aligned([str(a), str(far)], max_points=100)
    assert not aligned and dfar.states["position"].t[0] < 0.01  # no common time: own start
    assert cli(["plot", str(a), "--overlay", str(far), "-o", str(tmp_path / "o.png")]) == 0
    assert "have no time in common" in capsys.readouterr().err


def test_a_window_keeps_the_messages_logged_in_it(tmp_path):
    bag = tmp_path / "w.mcap"
    write_synthetic_bag(bag, duration=2.0, rate_hz=100, k=3, start_ns=START)
    data = load_bands(str(bag), 1000, START, START + 500_000_000, START + 1_499_999_999)
    p = data.states["position"]
    assert p.messages == 100  # ticks 50 .. 149
    assert 0.5 <= p.t[0] < 0.51 and 1.48 < p.t[-1] <= 1.5
    assert data.voltage is not None and data.voltage.messages == 100
    assert cli(["plot", str(bag), "--start", "1", "--end", "0.5", "-o", "x.png"]) == 2


def test_a_recorded_setpoint_is_drawn_over_the_position(tmp_path, figures):
    bag = tmp_path / "loop.mcap"
    r = [(0, 0.1), (400_000_000, 0.15)]
    t = np.arange(100) / 100.0
    rows = bounds_rows(t, 2, 0.01, 0.0) + 0.1
    with BagWriter(bag) as w:
        w.add_topic("/position", topics.MULTIARRAY)
        w.add_topic("/position_setpoint", topics.FLOAT64)
        for dt, value in r:
            w.write("/position_setpoint", wire.float64(value), START + dt)
        head = wire.bounds_prefix(2)
        for i, ti in enumerate(t):
            w.write("/position", head + rows[i].tobytes(), START + round(ti * 1e9))
    data = load_bands(str(bag), 200)
    assert data.setpoint is not None and list(data.setpoint.mean) == [0.1, 0.15]
    plot_bands(data, tmp_path / "loop.png")
    (fig,) = figures
    (legend,) = fig.legends
    assert "setpoint" in [x.get_text() for x in legend.get_texts()]
    steps = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == "--"]
    assert len(steps) == 1 and list(steps[0].get_ydata()) == [0.1, 0.15, 0.15]


def test_simulate_controller_plot_draws_the_setpoint(tmp_path, figures):
    from fuzzy_hdc_ros.cli.main import main

    argv = ["simulate", "--params-file", str(Path(__file__).parents[2] / "config" / "hdc.yaml")]
    argv += ["-K", "2", "--controller", "pid:40", "--setpoint", "step:0.05,0.15,0.1"]
    argv += ["--t-end", "0.1", "--plot", str(tmp_path / "cl.png"), "-q"]
    assert main(argv) == 0
    (fig,) = figures
    steps = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == "--"]
    assert len(steps) == 1
    x, y = (np.asarray(v, dtype=float) for v in steps[0].get_data())
    known = np.isfinite(y)  # row 0 (the initial state) has no control period yet
    assert known[1:].all() and set(np.round(y[known], 12)) == {0.1, 0.15}
    switch = x[known][np.argmax(y[known] == 0.15)]
    assert 0.05 - 0.02 <= switch <= 0.05 + 0.02  # the step at 0.05 s, at the samples


def test_the_overlaid_attainable_set_is_sampled_at_the_sample_period(tmp_path, monkeypatch):
    """simulate --overlay-extension: the extension run (its own step, 1e-4 s for the
    cylinder) is sampled every --sample-period as the gH run (1e-5 s), not every as many
    steps."""
    from fuzzy_hdc_ros.cli.main import main
    from fuzzy_hdc_ros.offline import output

    got = {}

    def keep(sol, path, title="", inputs=(), overlay=None, labels=("", ""), setpoint=None):
        got.update(sol=sol, overlay=overlay)
        return Path(path)

    monkeypatch.setattr(output, "plot_solution", keep)
    pf = str(Path(__file__).parents[2] / "config" / "hdc_uncertain.yaml")
    argv = ["simulate", "--params-file", pf, "--solution", "gh", "-K", "2", "--t-end", "0.05"]
    argv += ["--samples", "0", "--refine", "0", "--overlay-extension", "-q"]
    assert main([*argv, "--plot", str(tmp_path / "x.png")]) == 0
    want = np.arange(6) * 0.01
    np.testing.assert_allclose(got["sol"].t, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["overlay"].t, want, rtol=0, atol=1e-12)
