"""The band assertions of the test kit (fuzzy_hdc_ros.testing.asserts) on histories built
here with known cuts: they pass on bands inside their bounds and fail with what left what,
when and at which level."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_hdc_ros.testing import (
    History,
    assert_contains,
    assert_settles,
    assert_width_below,
    assert_within,
    settling_time,
)

LEVELS = np.array([0.0, 0.5, 1.0])


def history(lo: np.ndarray, hi: np.ndarray, name: str = "position") -> History:
    """Cuts that shrink linearly from [lo, hi] at alpha = 0 to the midpoint at alpha = 1."""
    n = len(lo)
    t = np.round(np.arange(n) * 0.1, 10)
    mid = 0.5 * (lo + hi)
    bounds = np.empty((n, 3, 2))
    for k, a in enumerate(LEVELS):
        bounds[:, k, 0] = lo + a * (mid - lo)
        bounds[:, k, 1] = hi - a * (hi - mid)
    return History(name, t, (1_000_000_000 + t * 1e9).astype(np.int64), LEVELS, bounds)


def step_response() -> History:
    """A band of width 4 mm around a core that rises from 0.10 to 0.15 m by t = 1 s and
    then rests; instants 0..20 (t = 0 .. 2 s)."""
    core = np.minimum(0.10 + 0.05 * np.arange(21) / 10, 0.15)
    return history(core - 0.002, core + 0.002)


def test_a_band_inside_its_bounds_passes_every_helper():
    h = step_response()
    assert_within(h, 0.147, 0.153, alpha=0.0, after=1.0)
    assert_within(h, 0.1499, 0.1501, alpha=1.0, after=1.0)  # the core is a point here
    assert assert_settles(h, 0.15, 0.0025, alpha=0.0, by=1.0) == pytest.approx(1.0)
    assert_contains(h, 0.15, alpha=0.0, after=1.0)
    assert_contains(h, lambda t: np.minimum(0.10 + 0.05 * t, 0.15), alpha=1.0, tol=1e-12)
    assert_width_below(h, 0.0041, alpha=0.0)


def test_assert_within_names_the_state_level_bounds_and_the_first_worst_last_instant():
    core = np.full(21, 0.15)
    core[12], core[13], core[15] = 0.1385, 0.1370, 0.1610  # out at 1.2, 1.3 (worst), 1.5 s
    h = history(core - 0.001, core + 0.001)
    with pytest.raises(AssertionError) as err:
        assert_within(h, 0.14, 0.16, alpha=0.0, after=1.0)
    msg = str(err.value)
    assert msg.startswith("position: the alpha = 0 cut leaves [0.14, 0.16] m at 3 of 11 instants")
    assert "t = 1 .. 2 s" in msg
    assert "first at t = 1.2 s: [0.1375, 0.1395], 0.0025 m below 0.14" in msg
    assert "worst at t = 1.3 s: [0.136, 0.138], 0.004 m below 0.14" in msg
    assert "last at t = 1.5 s: [0.16, 0.162], 0.002 m above 0.16" in msg
    # the window: before 1.2 s nothing is outside; the core alone (alpha = 1) at 1.5 s
    assert_within(h, 0.14, 0.16, after=1.0, before=1.1)
    with pytest.raises(AssertionError, match=r"the alpha = 1 cut leaves .* first at t = 1\.2 s"):
        assert_within(h, 0.14, 0.16, alpha=1.0)


def test_assert_within_says_so_when_the_window_holds_no_instant():
    with pytest.raises(
        AssertionError, match=r"no published state with 5 <= t <= inf s .*0 \.\. 2 s"
    ):
        assert_within(step_response(), 0.0, 1.0, after=5.0)


def test_assert_settles_says_when_it_settled_too_late_or_where_it_ended():
    h = step_response()
    assert settling_time(h, 0.148, 0.152, alpha=0.0) == pytest.approx(1.0)
    with pytest.raises(AssertionError) as err:
        assert_settles(h, 0.15, 0.004, alpha=0.0, by=0.5)
    msg = str(err.value)
    assert "position: the alpha = 0 cut settles within 0.15 +- 0.004 m ([0.146, 0.154])" in msg
    assert "only at t = 1 s, later than 0.5 s" in msg
    assert "the last instant outside: t = 0.9 s: [0.143, 0.147]" in msg
    drift = history(np.linspace(0.10, 0.16, 21) - 0.001, np.linspace(0.10, 0.16, 21) + 0.001)
    with pytest.raises(AssertionError) as err:
        assert_settles(drift, 0.15, 0.002, alpha=0.5)
    msg = str(err.value)
    assert "the alpha = 0.5 cut does not settle within 0.15 +- 0.002 m" in msg
    assert "at the end of the history, t = 2 s, it is [0.1595, 0.1605], 0.0085 m above" in msg


def test_assert_contains_names_the_value_the_cut_missed():
    h = step_response()
    reference = np.full(21, 0.15)  # a crisp trajectory already at rest: missed while rising
    with pytest.raises(AssertionError) as err:
        assert_contains(h, reference, alpha=0.0)
    msg = str(err.value)
    assert msg.startswith("position: the alpha = 0 cut misses the expected value at 10 of 21")
    assert "first at t = 0 s: [0.098, 0.102] misses 0.15, 0.048 m above" in msg
    assert "last at t = 0.9 s: [0.143, 0.147] misses 0.15, 0.003 m above" in msg
    with pytest.raises(ValueError, match="3 values for 21 instants"):
        assert_contains(h, [0.1, 0.2, 0.3])


def test_assert_width_below_names_the_widest_instant():
    lo = np.full(21, 1.0e6)
    hi = lo + np.where(np.arange(21) == 7, 3.0e5, 1.0e5)
    h = history(lo, hi, name="pressure_a")
    assert_width_below(h, 1.5e5, alpha=0.0, before=0.6)
    with pytest.raises(AssertionError) as err:
        assert_width_below(h, 1.5e5, alpha=0.0)
    msg = str(err.value)
    assert msg.startswith("pressure_a: the alpha = 0 cut is wider than 150000 Pa at 1 of 21")
    assert "first at t = 0.7 s: [1e+06, 1.3e+06], 300000 Pa wide" in msg
    assert_width_below(h, 1.5e5 + 1, alpha=0.5)  # half as wide there


def test_a_cut_is_taken_at_a_level_of_the_device_only():
    h = step_response()
    lo, hi = h.cut(0.5)
    assert np.allclose(hi - lo, 0.002) and h.at(20).cut(0.5) == (lo[20], hi[20])
    assert h.at(20).core() == pytest.approx(0.15) and h.at(0).support() == pytest.approx(
        (0.098, 0.102)
    )
    with pytest.raises(
        ValueError, match=r"alpha = 0.3 is not one of the device's levels \(0, 0.5, 1\)"
    ):
        h.cut(0.3)
