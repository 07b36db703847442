"""Batches of scenarios per Dask task: their sizes, and the task that runs one batch (here in
this process; on a cluster in test_sweep_dask.py)."""

import math

import pytest

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.offline.sweep.batches import BATCHES_PER_SLOT, batch_sizes, run_batch, split


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 50, 199, 200, 1000, 12345])
@pytest.mark.parametrize("slots", [1, 2, 3, 16])
def test_batch_sizes_cover_every_scenario_once_large_first_single_last(n, slots):
    sizes = batch_sizes(n, slots)
    assert sum(sizes) == n and all(1 <= s <= 50 for s in sizes)
    assert sizes == sorted(sizes, reverse=True)
    if n:
        assert sizes[-1] == 1  # the last task is one scenario: the end is balanced
    # each batch is at most 1/(BATCHES_PER_SLOT * slots) of what was left (rounded up)
    rest = n
    for s in sizes:
        assert s <= math.ceil(rest / (BATCHES_PER_SLOT * slots))
        rest -= s
    # far fewer tasks than scenarios once there are many scenarios per slot
    if n >= 200 * slots:
        assert len(sizes) < n / 10


def test_batch_sizes_by_hand_and_the_bound():
    # 10 on 2 slots: ceil(10/4) = 3, ceil(7/4) = 2, ceil(5/4) = 2, then ones
    assert batch_sizes(10, 2) == [3, 2, 2, 1, 1, 1]
    assert batch_sizes(10, 2, max_batch=1) == [1] * 10
    assert batch_sizes(400, 1, max_batch=50)[:3] == [50, 50, 50]
    with pytest.raises(ValueError):
        batch_sizes(5, 0)


def test_split_keeps_the_order():
    assert split(list("abcdef"), [3, 2, 1]) == [["a", "b", "c"], ["d", "e"], ["f"]]
    with pytest.raises(ValueError):
        split(list("abc"), [1, 1])


def task(scenario, bands, version):
    if scenario["x"] == "infra":
        raise RuntimeError("disk  on\nfire")
    if scenario["x"] == "ours":
        raise InvalidInputError("bad mu")
    return {"x": scenario["x"], "bands": bands, "version": version}


def test_a_batch_returns_every_scenarios_result_in_order_and_the_errors_as_text():
    items = [({"x": 1}, False), ({"x": "infra"}, True), ({"x": "ours"}, False), ({"x": 4}, True)]
    out = run_batch(task, items, "9.9")
    assert out == [
        ({"x": 1, "bands": False, "version": "9.9"}, None),
        (None, "RuntimeError: disk on fire"),
        (None, "bad mu"),  # the package's own errors: their message alone
        ({"x": 4, "bands": True, "version": "9.9"}, None),
    ]


def test_a_batch_of_one_raises_what_its_task_raises():
    assert run_batch(task, [({"x": 2}, False)], "1") == [
        ({"x": 2, "bands": False, "version": "1"}, None)
    ]
    with pytest.raises(RuntimeError, match="disk"):
        run_batch(task, [({"x": "infra"}, False)], "1")
