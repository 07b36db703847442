"""How ``hdc_multi --processes`` shares the cylinders out: contiguous, covering each cylinder
once, as even as possible; ``auto`` and bad values."""

from __future__ import annotations

import pytest

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.host import usable_cores
from fuzzy_hdc_ros.node import shards


@pytest.mark.parametrize("count", range(1, 13))
@pytest.mark.parametrize("processes", range(1, 6))
def test_every_cylinder_is_in_one_share_and_shares_differ_by_at_most_one(count, processes):
    p = shards.process_count(str(processes), count)
    share = shards.split(count, p)
    assert len(share) == p == min(processes, count)
    hosted = [i for first, n in share for i in range(first, first + n)]
    assert hosted == list(range(1, count + 1))  # contiguous, in order, each once
    sizes = [n for _first, n in share]
    assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1
    assert sizes == sorted(sizes, reverse=True)


def test_auto_is_one_process_per_usable_core_and_at_most_one_per_cylinder():
    cores = usable_cores()
    assert shards.process_count("auto", 64) == min(64, cores)
    assert shards.process_count("auto", 1) == 1


@pytest.mark.parametrize("bad", ["0", "-1", "two", "", "1.5"])
def test_a_bad_process_count_is_refused_in_one_line(bad):
    with pytest.raises(InvalidInputError) as err:
        shards.process_count(bad, 4)
    assert "--processes" in str(err.value) and "\n" not in str(err.value)


def test_a_child_gets_its_share_after_the_parents_options_and_the_ros_arguments_last():
    own = ["--count", "4", "--prefix", "/c", "--processes", "auto"]
    ros = ["--ros-args", "-p", "rate_hz:=200.0"]
    cmd = shards.child_command(own, ros, 3, 2, 1234)
    cut = cmd.index("--ros-args")
    assert cmd[cut:] == ros
    opts = cmd[cmd.index("fuzzy_hdc_ros.node.multi") + 1 : cut]
    from fuzzy_hdc_ros.node.multi import parse_args

    parsed, rest = parse_args(["hdc_multi", *opts, *ros])
    assert (parsed.count, parsed.first, parsed.processes, parsed.parent) == (2, 3, "1", 1234)
    assert parsed.prefix == "/c" and rest == ros
