"""The benchmark registry and page writer (tools/bench): targets, row ids, the page's round
trip, a partial re-run that keeps the other tables, and the refusals."""

from __future__ import annotations

import math
import time

import pytest

from tools.bench import __main__ as bench
from tools.bench import page
from tools.bench.registry import WORKLOADS, Row, Target, Workload, at_least, at_most, fmt, load


def test_targets_compare_in_their_direction():
    assert at_least(0.15, 29).met(0.15) and not at_least(0.15, 29).met(0.149)
    assert at_most(120.0, 29).met(119.9) and not at_most(120.0, 29).met(120.1)
    assert Target("==", "yes", 29).met("yes") and not Target("==", "yes", 29).met("no")
    assert at_most(1.0, 4).met(math.nan) is None  # nothing measured: neither met nor missed
    assert str(at_least(3000, 24)) == ">= 3000 (#24)"
    with pytest.raises(ValueError, match="operator"):
        Target(">", 1.0, 1)


@pytest.mark.parametrize("bad", ["Node.rate", "node rate", "", ".rate", "node/rate"])
def test_a_row_id_is_an_anchor(bad):
    with pytest.raises(ValueError, match="row id"):
        Row(bad, "x", 1.0)


def test_values_are_shown_to_three_digits():
    assert [fmt(v) for v in (1234.56, 0.051349, 38.61, 7, "yes", math.nan)] == [
        "1235", "0.0513", "38.6", "7", "yes", "n/a"
    ]  # fmt: skip


def _workload(name: str, rows: list[Row] | Exception) -> Workload:
    def measure() -> list[Row]:
        if isinstance(rows, Exception):
            raise rows
        return rows

    return Workload(name, f"Title of {name}", f"What {name} measures.", measure)


@pytest.fixture
def registry(monkeypatch):
    """Two fake workloads in place of the real ones; returns the dict to change them."""
    fakes = {
        "a": _workload("a", [Row("a.x", "x of a", 2.5, "M steps/s", at_least(3.0, 7))]),
        "b": _workload("b", [Row("b.y", "y | z", 0.5, "ms", at_most(1.0, 8), "cmd --y")]),
    }
    monkeypatch.setattr(bench, "WORKLOADS", tuple(fakes))
    monkeypatch.setattr(page, "WORKLOADS", tuple(fakes))
    monkeypatch.setattr(bench, "load", lambda n: fakes[n])
    monkeypatch.setattr(page, "all_workloads", lambda: [fakes[n] for n in fakes])
    monkeypatch.setattr(page, "commit", lambda: "abc1234")
    return fakes


def test_the_page_holds_every_row_with_its_target_and_command(registry, tmp_path):
    path = tmp_path / "B.md"
    assert bench.main(["--page", str(path)]) == 0
    text = path.read_text()
    cells = page.row_cells(text)
    assert cells["a.x"] == ["x of a", "2.5", "M steps/s", ">= 3 (#7)", "**no**",
                            "`make bench WORKLOAD=a`"]  # fmt: skip
    assert cells["b.y"] == ["y | z", "0.5", "ms", "<= 1 (#8)", "yes", "`cmd --y`"]
    assert set(page.blocks(text)) == {"a", "b"}
    assert page.machine_block(text) == page.machine()
    # the summary lists both targets, each linked to its row's anchor
    summary = text.split("## Targets", 1)[1].split("## Title of a", 1)[0]
    assert "[`a.x`](#a.x) | 2.5 M steps/s | >= 3 (#7) | **no**" in summary
    assert '<a id="a.x"></a>' in text and "Ran " in page.blocks(text)["a"]


def test_a_partial_run_replaces_its_table_and_keeps_the_others(registry, tmp_path):
    path = tmp_path / "B.md"
    assert bench.main(["--page", str(path)]) == 0
    before = page.blocks(path.read_text())
    registry["a"] = _workload("a", [Row("a.x", "x of a", 4.0, "M steps/s", at_least(3.0, 7))])
    assert bench.main(["a", "--page", str(path)]) == 0
    after = path.read_text()
    assert page.blocks(after)["b"] == before["b"]
    assert page.row_cells(after)["a.x"][1:5] == ["4", "M steps/s", ">= 3 (#7)", "yes"]


def test_a_failing_workload_keeps_its_old_table(registry, tmp_path, capsys):
    path = tmp_path / "B.md"
    assert bench.main(["--page", str(path)]) == 0
    old = page.blocks(path.read_text())["a"]
    registry["a"] = _workload("a", RuntimeError("the node did not start"))
    assert bench.main(["a", "b", "--page", str(path)]) == 1
    assert page.blocks(path.read_text())["a"] == old
    assert "bench: failed: a" in capsys.readouterr().err


def test_rows_must_carry_their_workloads_prefix(registry, tmp_path, capsys):
    registry["a"] = _workload("a", [Row("b.x", "x", 1.0)])
    assert bench.main(["a", "--no-page"]) == 1
    assert "must be unique and start with 'a.'" in capsys.readouterr().err


def test_a_partial_run_on_another_machine_is_refused(registry, tmp_path, capsys):
    path = tmp_path / "B.md"
    assert bench.main(["--page", str(path)]) == 0
    text = path.read_text()
    path.write_text(text.replace("| CPU | ", "| CPU | another "))
    capsys.readouterr()
    assert bench.main(["a", "--page", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"bench: {path} describes another machine or environment; run every "
                   "workload (make bench) to rewrite it"]  # fmt: skip
    assert bench.main(["nope"]) == 2


def test_the_load_sampler_reports_before_during_and_after(monkeypatch):
    calls: list[float] = []

    def fake() -> tuple[float, float, float]:
        calls.append(float(len(calls) + 1))  # 1, 2, 3, ...: each call's own value
        return (calls[-1], 0.0, 0.0)

    monkeypatch.setattr(page.os, "getloadavg", fake)
    readings = iter([(1000, 10), (3000, 60)])  # 2000 ticks, 50 of them stolen: 2.5 %
    monkeypatch.setattr(page, "cpu_ticks", lambda: next(readings))
    sampler = page.LoadSampler(period=0.005)
    with sampler:
        deadline = time.monotonic() + 30
        while len(calls) < 4 and time.monotonic() < deadline:
            time.sleep(0.005)
    assert len(calls) >= 4
    assert (sampler.before, sampler.samples, sampler.after) == (calls[0], calls[1:-1], calls[-1])
    mean = sum(calls[1:-1]) / len(calls[1:-1])
    assert sampler.describe() == (
        f"before 1.00, during {mean:.2f} (largest {calls[-2]:.2f}), after {calls[-1]:.2f}; "
        "CPU time taken by the host (steal) 2.5 %"
    )


def test_cpu_ticks_read_the_steal_column_of_proc_stat(tmp_path):
    stat = tmp_path / "stat"
    # user nice system idle iowait irq softirq steal guest guest_nice (proc(5))
    stat.write_text("cpu  100 5 50 800 20 1 4 20 0 0\ncpu0 50 2 25 400 10 0 2 10 0 0\n")
    assert page.cpu_ticks(stat) == (1000, 20)
    stat.write_text("intr 1 2 3\n")
    assert page.cpu_ticks(stat) is None
    assert page.cpu_ticks(tmp_path / "missing") is None
    assert page.steal_pct((1000, 20), (1500, 70)) == 10.0
    assert math.isnan(page.steal_pct(None, (1500, 70)))
    assert math.isnan(page.steal_pct((1500, 70), (1500, 70)))


def test_every_workload_is_registered_under_its_name():
    titles = set()
    for name in WORKLOADS:
        w = load(name)
        assert w.name == name and w.about.strip() and w.title not in titles
        titles.add(w.title)
    with pytest.raises(KeyError, match="unknown workload"):
        load("nope")
