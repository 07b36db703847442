"""Sweeps in this process: the metrics against independent expectations, the store
(a rerun computes nothing, an interrupted run resumes), failing scenarios, bands, tables."""

import math

import numpy as np
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
import study_specs as studies

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.offline.sweep import run as sweep_run
from fuzzy_hdc_ros.offline.sweep import spec
from fuzzy_hdc_ros.offline.sweep.run import run_sweep
from fuzzy_hdc_ros.offline.sweep.store import Store, scenario_key
from fuzzy_hdc_ros.offline.sweep.table import same_table
from fuzzy_hdc_ros.solver.factory import make_stepper

W = math.sqrt(3) / 2


def exact_y(t):
    """y'' + y' + y = sin t, y(0) = 0, y'(0) = 1 (dry friction with mu = 0), solved by hand."""
    return -np.cos(t) + np.exp(-t / 2) * (np.cos(W * t) + math.sqrt(3) * np.sin(W * t))


def rows(res):
    return res.table.to_pylist()


def test_core_error_against_the_reference_is_the_euler_error_within_the_reference_error(tmp_path):
    """Crisp, linear (mu = 0): the core is explicit Euler's solution. By the triangle
    inequality |core_error - E(dt)| <= E(dt_ref), E the distance to the exact solution."""
    sw = spec.parse(
        {
            "base": {"K": 2, "t_end": 5.0, "sample_period": 0.01, "params.mu": 0.0},
            "axes": {"dt": [1e-3, 2e-3]},
            "reference": {"dt": 1e-5},
        }
    )
    res = run_sweep(sw, tmp_path, sequential=True, progress=False)
    store = Store(tmp_path / "store")

    def euler_error(scenario):
        st = store.read(scenario_key(scenario))
        mid = 0.5 * (st.core[:, 0, 0] + st.core[:, 0, 1])
        return float(np.abs(mid - exact_y(st.t)).max())

    e_ref = euler_error(sw.references[0])
    assert e_ref < 1e-4
    errors = []
    for row, scenario in zip(rows(res), sw.scenarios, strict=True):
        e = euler_error(scenario)
        assert abs(row["core_error.position"] - e) <= e_ref + 1e-12
        assert row["status"] == "ok" and row["reference"] == scenario_key(sw.references[0])
        errors.append(row["core_error.position"])
    assert errors[1] / errors[0] == pytest.approx(2.0, rel=0.05)  # first order in dt


def test_support_widths_follow_the_interval_width_recurrence(tmp_path):
    """Rule 1 (branch (i)), mu = 0, fuzzy y(0): the widths of y' = v, v' = u - a v - y add
    up level-wise, w_{n+1} = (I + dt |A|) w_n with |A| = [[0, 1], [1, a]]."""
    dt, t_end, a = 1e-3, 2.0, 1.0
    sw = spec.parse(
        {
            "base": {
                "K": 3, "dt": dt, "t_end": t_end, "choice": "hukuhara", "params.mu": 0.0,
                "initial": {"position": [-0.01, 0.0, 0.01]}, "sample_period": 0.1,
            }
        }
    )  # fmt: skip
    (row,) = rows(run_sweep(sw, tmp_path, sequential=True, progress=False))
    w = np.array([0.02, 0.0])
    step = np.eye(2) + dt * np.array([[0.0, 1.0], [1.0, a]])
    widths = [w]
    for _ in range(round(t_end / dt)):
        w = step @ w
        widths.append(w)
    widths = np.array(widths)
    assert row["final_width.position"] == pytest.approx(widths[-1, 0], rel=1e-9)
    assert row["final_width.velocity"] == pytest.approx(widths[-1, 1], rel=1e-9)
    assert row["max_width.position"] == pytest.approx(widths[::100, 0].max(), rel=1e-9)
    assert row["t_final"] == pytest.approx(t_end)
    assert math.isnan(row["divergence_time"])


def test_failing_scenarios_are_recorded_and_the_rest_complete(tmp_path):
    """A bad parameter (mu < 0) and a diverging run (explicit Euler at dt = 3 s: |1 + dt
    lambda| > 1) are rows with their error; the others are computed."""
    sw = spec.parse(
        {
            "base": {"K": 2, "t_end": 3000.0, "sample_period": 3.0, "dt": 3.0, "params.mu": 0.0},
            "cases": [{"params.mu": -1.0}, {}, {"dt": 0.01, "t_end": 1.0}],
        }
    )
    res = run_sweep(sw, tmp_path, sequential=True, progress=False)
    bad, diverged, ok = rows(res)
    assert (bad["status"], ok["status"]) == ("error", "ok")
    assert "mu" in bad["error"] and math.isnan(bad["divergence_time"])
    assert diverged["status"] == "diverged" and "not finite" in diverged["error"]
    y, v, dt, n = 0.0, 1.0, 3.0, 0  # the same Euler steps, crisp, in plain Python
    while math.isfinite(y) and math.isfinite(v) and n < 2000:
        y, v = y + dt * v, v + dt * (math.sin(n * dt) - v - y)
        n += 1
    assert abs(diverged["divergence_time"] - n * dt) <= dt
    assert diverged["t_final"] < diverged["divergence_time"]
    assert len(res.computed) == 3 and not res.lost


def test_a_rerun_computes_nothing_and_an_interrupted_run_resumes(tmp_path, monkeypatch):
    doc = {"base": {"K": 3, "dt": 1e-3, "t_end": 0.5}, "axes": {"params.mu": [0.1, 0.2, 0.3, 0.4]}}
    sw = spec.parse(doc)
    seen = []

    def interrupt(key, result):
        seen.append(key)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sw, tmp_path, sequential=True, progress=False, on_result=interrupt)
    store = Store(tmp_path / "store")
    assert [k for k in (scenario_key(s) for s in sw.scenarios) if store.has(k)] == seen

    resumed = run_sweep(sw, tmp_path, sequential=True, progress=False)

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started with nothing to compute")

    monkeypatch.setattr(sweep_run, "dask_client", no_cluster)
    assert sorted(resumed.cached) == sorted(seen) and len(resumed.computed) == 2
    again = run_sweep(sw, tmp_path, progress=False)  # a Dask run, but nothing is missing
    assert again.computed == [] and again.store.writes == 0 and len(again.cached) == 4
    assert same_table(resumed.table, again.table)

    fresh = run_sweep(sw, tmp_path / "fresh", sequential=True, progress=False)
    assert same_table(fresh.table, again.table)  # resuming changes no number
    assert same_table(pq.read_table(tmp_path / "results.parquet"), again.table)

    bigger = spec.parse(doc | {"axes": {"params.mu": [0.1, 0.2, 0.3, 0.4, 0.5]}})
    grown = run_sweep(bigger, tmp_path, sequential=True, progress=False)
    assert len(grown.computed) == 1 and grown.store.writes == 1


def test_a_damaged_store_file_counts_as_missing(tmp_path):
    sw = spec.parse({"base": {"K": 2, "dt": 1e-3, "t_end": 0.1}})
    run_sweep(sw, tmp_path, sequential=True, progress=False)
    store = Store(tmp_path / "store")
    path = store.path(scenario_key(sw.scenarios[0]))
    path.write_bytes(path.read_bytes()[:100])
    assert not store.has(scenario_key(sw.scenarios[0]))
    res = run_sweep(sw, tmp_path, sequential=True, progress=False)
    assert len(res.computed) == 1 and rows(res)[0]["status"] == "ok"


def test_fuzzy_parameters_reach_the_model_as_given(tmp_path):
    """A trapezoid parameter is passed through: the row says what the model said of it."""
    sw = spec.parse({"base": {"K": 2, "dt": 1e-3, "t_end": 0.1, "params.mu": [0.3, 0.4, 0.5]}})
    (row,) = rows(run_sweep(sw, tmp_path, sequential=True, progress=False))
    assert row["params.mu"] == "0.3,0.4,0.4,0.5"  # a column with a fuzzy value is text
    try:
        make_stepper("dry_friction", 2, dt=1e-3, params={"mu": [0.3, 0.4, 0.4, 0.5]})
    except InvalidInputError as exc:
        assert (row["status"], row["error"]) == ("error", str(exc))
    else:
        assert row["status"] == "ok"


def test_bands_as_mcap_and_csv_hold_every_level_of_the_run(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    from fuzzy_hdc_ros.offline.output import read_csv

    sw = spec.parse(
        {
            "base": {"K": 3, "dt": 1e-3, "t_end": 0.5, "sample_period": 0.1},
            "axes": {"choice": ["floor", "certain"]},
        }
    )
    for fmt in ("mcap", "table"):
        res = run_sweep(sw, tmp_path / fmt, sequential=True, progress=False, bands=fmt)
        store = Store(tmp_path / fmt / "store")
        for row in rows(res):
            st = store.read(row["key"])
            path = tmp_path / fmt / row["bands_file"]
            if fmt == "table":
                header, data = read_csv(path)
                assert header[1:3] == ["position_lower_0", "position_upper_0"]
                np.testing.assert_array_equal(data[:, 0], st.t)
                np.testing.assert_array_equal(data[:, 1:3], st.support[:, 0])
                np.testing.assert_array_equal(data[:, 5:7], st.core[:, 0])
                continue
            pos = [
                m.ros_msg.data
                for m in read_ros2_messages(str(path), topics=["/position"])
            ]  # fmt: skip
            assert len(pos) == len(st.t)
            np.testing.assert_array_equal(np.array(pos)[:, :2], st.support[:, 0])
            np.testing.assert_array_equal(np.array(pos)[:, -2:], st.core[:, 0])
    # asking for bands afterwards computes the runs whose bands are missing, only those
    again = run_sweep(sw, tmp_path / "mcap", sequential=True, progress=False, bands="mcap")
    assert again.computed == []
    plain = run_sweep(sw, tmp_path / "plain", sequential=True, progress=False)
    with_bands = run_sweep(sw, tmp_path / "plain", sequential=True, progress=False, bands="mcap")
    assert len(plain.computed) == 2 and len(with_bands.computed) == 2


def test_cli_writes_parquet_csv_and_the_markdown_block(tmp_path, capsys):
    spec_path = tmp_path / "mini.yaml"
    spec_path.write_text(
        "base: {K: 3, dt: 1.0e-3, t_end: 0.5}\n"
        "axes:\n  choice: [floor, certain]\n"
        "table:\n  columns: [choice, status, max_width.velocity]\n"
    )
    doc = tmp_path / "DOC.md"
    doc.write_text("# Doc\n\n<!-- sweep-table mini -->\nold\n<!-- /sweep-table -->\n\nend\n")
    out = tmp_path / "res"
    argv = ["sweep", str(spec_path), "-o", str(out), "--sequential", "--csv", "-q"]
    assert main([*argv, "--markdown", str(doc)]) == 0
    parquet = pq.read_table(out / "results.parquet")
    csv = pcsv.read_csv(out / "results.csv")
    assert parquet.column("choice").to_pylist() == csv.column("choice").to_pylist()
    assert parquet.column("max_width.velocity").to_pylist() == pytest.approx(
        csv.column("max_width.velocity").to_pylist(), rel=1e-15
    )
    text = doc.read_text()
    assert text.startswith("# Doc\n\n<!-- sweep-table mini -->\n| choice | status |")
    assert "old" not in text and text.endswith("<!-- /sweep-table -->\n\nend\n")
    assert "| floor | ok |" in text and "| certain | ok |" in text
    assert main([*argv, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "2 scenarios, 2 distinct runs (references and extension runs included), 0 not" in out


def test_the_papers_spec_through_a_sweep_matches_the_paper_module_bit_for_bit(tmp_path):
    """config/sweeps/paper_measurements.yaml is offline/paper.py's EXPERIMENTS (same run,
    two drivers): shortened, every row equals paper.metrics of paper.run, the derived
    ``paper.*`` columns included."""
    from fuzzy_hdc_ros.offline import paper

    dt, t_end = 1e-4, 12.0  # past LATE_T = 10 s, so every claim metric has samples
    doc = studies.shortened(studies.read("paper_measurements"), dt=dt, t_end=t_end)
    res = run_sweep(studies.parse(doc), tmp_path, sequential=True, progress=False)
    assert len(rows(res)) == len(paper.EXPERIMENTS)
    for exp, row in zip(paper.EXPERIMENTS, rows(res), strict=True):
        m = paper.metrics(paper.run(exp, 11, dt, t_end))
        assert (row["label"], row["choice"]) == (exp.key, exp.choice)
        got = {
            "w_y(T)": row["final_width.position"],
            "w_v(T)": row["final_width.velocity"],
            "max w_y": row["max_width.position"],
            "max w_v": row["max_width.velocity"],
            **{name: row[col] for name, col in paper.STORED_NAMES.items()},
            "y core(T)": row["final_core.position"],
            "diverged at s": row["divergence_time"],
        }
        assert set(got) == set(m)
        for k, v in m.items():
            assert got[k] == v or (math.isnan(got[k]) and math.isnan(v)), (exp.key, k)
