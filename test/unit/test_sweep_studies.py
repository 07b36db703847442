"""The solution axis, the enclosure columns, params files and the project's study specs
(config/sweeps/*.yaml): each reaches what it names, and reproduces the study it replaces."""

import math
from pathlib import Path

import numpy as np
import pytest
import study_specs as studies

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.offline.enclosure import cut_gap
from fuzzy_hdc_ros.offline.sweep import spec
from fuzzy_hdc_ros.offline.sweep.keys import SpecError, normalize
from fuzzy_hdc_ros.offline.sweep.run import run_sweep
from fuzzy_hdc_ros.offline.sweep.store import Store, scenario_key
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import parse

CONFIG = Path(__file__).resolve().parents[2] / "config"
FUZZY_INIT = {"position": [-0.05, 0.0, 0.05], "velocity": [0.9, 1.0, 1.1]}


def same(a, b):
    """Equal floats, NaN equal to NaN."""
    return a == b or (math.isnan(a) and math.isnan(b))


def test_cut_gap_counts_containment_and_takes_the_median_width_ratio():
    outer = np.tile([-1.0, 1.0], (5, 1))
    inner = np.array([[-0.5, 0.5], [-0.5, 0.5], [-2.0, 0.5], [-0.25, 0.25], [0.0, 1.5]])
    share, ratio = cut_gap(outer, inner)
    assert share == 3 / 5  # rows 2 (below) and 4 (above) stick out
    assert ratio == np.median([2 / 1, 2 / 1, 2 / 2.5, 2 / 0.5, 2 / 1.5])
    # containment to 1e-12 of 1 + |inner|: a last-bit difference is inside, 1e-9 is not
    assert cut_gap(outer[:1], np.array([[-1.0 - 1e-13, 1.0]]))[0] == 1.0
    assert cut_gap(outer[:1], np.array([[-1.0 - 1e-9, 1.0]]))[0] == 0.0
    # a crisp inner cut has no width to compare with; no samples, no answer
    assert math.isnan(cut_gap(outer[:2], np.zeros((2, 2)))[1])
    assert all(math.isnan(v) for v in cut_gap(np.zeros((0, 2)), np.zeros((0, 2))))
    with pytest.raises(ValueError):
        cut_gap(outer, inner[:3])


def test_the_solution_axis_reaches_the_stepper(tmp_path):
    """Each row's stored bands are those of make_stepper(...) run directly: the gH rule's,
    and the attainable set's with the row's samples and seed (which change the result)."""
    params = {"a": [0.2, 1.0, 1.8], "mu": [0.0, 0.4, 0.8]}
    base = {"K": 3, "dt": 1e-2, "t_end": 20.0, "sample_period": 0.1, "choice": "floor",
            "params": params, "samples": 8}  # fmt: skip
    sw = spec.parse({"base": base, "axes": {"solution": ["gh", "extension"], "seed": [0, 1]}})
    assert [s["solution"] for s in sw.scenarios] == ["gh", "gh", "extension", "extension"]
    assert len(sw.runs()) == 3  # samples and seed are no keys of a gH run
    res = run_sweep(sw, tmp_path, sequential=True, progress=False)
    store = Store(tmp_path / "store")
    direct = {}
    for row in res.table.to_pylist():
        assert row["status"] == "ok"
        kw = {}
        if row["solution"] == "extension":
            assert row["samples"] == 8 and row["choice"] is None
            kw = {"solution": "extension", "samples": 8, "seed": row["seed"]}
        st = make_stepper("dry_friction", 3, "floor", 1e-2, params=params, **kw)
        sol = simulate(st, 20.0, [parse("sin")], round(0.1 / st.dt))  # its own step
        got = store.read(row["key"])
        np.testing.assert_array_equal(got.t, sol.t)
        np.testing.assert_array_equal(got.support, sol.x[:, :, 0])
        np.testing.assert_array_equal(got.core, sol.x[:, :, -1])
        direct[(row["solution"], row["seed"])] = sol.x
    assert not np.array_equal(direct[("extension", 0)], direct[("extension", 1)])
    assert not np.array_equal(direct[("gh", None)], direct[("extension", 0)])


def test_enclosure_columns_are_the_uncertainty_studys_gap_of_the_same_runs(tmp_path):
    """contain0/ratio0 (support) and contain1/ratio1 (core) of each gH row equal the study's
    gap() at alpha = 0 and 1 of the same two runs made directly; the extension run is shared
    by the rules and is no row."""
    from fuzzy_hdc_ros.offline.studies.uncertainty import gap

    rules = ["hukuhara", "certain", "friction", "linear_width"]
    base = {"K": 3, "dt": 1e-3, "t_end": 5.0, "sample_period": 0.1, "initial": FUZZY_INIT}
    sw = spec.parse({"base": base, "axes": {"choice": rules}, "extension": {"samples": 8}})
    res = run_sweep(sw, tmp_path, sequential=True, progress=False)
    rows = res.table.to_pylist()
    assert len(rows) == 4 and len(res.computed) == 5  # four rules, one extension run
    init = {k: tuple(v) for k, v in FUZZY_INIT.items()}
    kw = {"dt": 1e-3, "initial": init}
    u = [parse("sin")]
    ext_stepper = make_stepper("dry_friction", 3, solution="extension", samples=8, **kw)
    ext = simulate(ext_stepper, 5.0, u, 100)
    shares = set()
    for row, rule in zip(rows, rules, strict=True):
        assert row["choice"] == rule and row["extension"] == scenario_key(sw.extensions[0])
        gh = simulate(make_stepper("dry_friction", 3, rule, **kw), 5.0, u, 100)
        want = gap(gh, ext)
        for state, g in want.items():
            assert same(row[f"contain0.{state}"], g["contain@0"]), (rule, state)
            assert same(row[f"ratio0.{state}"], g["ratio@0"]), (rule, state)
            assert same(row[f"contain1.{state}"], g["contain@1"]), (rule, state)
            assert same(row[f"ratio1.{state}"], g["ratio@1"]), (rule, state)
            shares.add(row[f"contain0.{state}"])
    assert 1.0 in shares and min(shares) < 0.5  # some rules enclose the set, some do not


def test_a_params_file_sets_the_model_its_parameters_and_initial_values(tmp_path):
    path = CONFIG / "dry_friction_uncertain.yaml"
    pf = read_params_file(path)
    sw = spec.parse({"base": {"params_file": str(path)}, "cases": [{}, {"params.mu": 0.3}]})
    a, b = sw.scenarios
    assert a["model"] == "dry_friction" and a["params_file"] == str(path)
    assert a["params.a"] == pf.params["a"] == [0.8, 0.9, 1.1, 1.2]
    assert a["params.disturbance_spread"] == [-0.05, 0.0, 0.0, 0.05]
    assert (a["initial.position"], a["initial.velocity"]) == (0.0, 1.0)
    assert b["params.mu"] == 0.3 and b["params.a"] == a["params.a"]  # a key beside it wins
    written_out = {"model": pf.model} | {f"params.{k}": v for k, v in pf.params.items()}
    written_out |= {f"initial.{k}": v for k, v in pf.initial.items()}
    assert scenario_key(a) == scenario_key(normalize(written_out))  # the file's name is no key
    # relative to the spec file's directory
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "p.yaml").write_text(path.read_text())
    (tmp_path / "s.yaml").write_text("base: {params_file: sub/p.yaml}\n")
    assert spec.load(tmp_path / "s.yaml").scenarios[0]["params.a"] == a["params.a"]
    hdc = spec.parse({"base": {"params_file": str(CONFIG / "hdc_uncertain.yaml")}}).scenarios[0]
    assert hdc["model"] == "hdc" and hdc["params.viscous_friction"] == [117.6, 142.4, 218.2, 276.8]
    with pytest.raises(SpecError, match=r"^base.model: 'hdc', but base.params_file is a dry"):
        spec.parse({"base": {"params_file": str(path), "model": "hdc"}})


@pytest.mark.parametrize("name", [*studies.STUDIES, "dry_friction_rules"])
def test_every_study_spec_is_valid_and_dry_runs(name, tmp_path, capsys):
    path = studies.DIR / f"{name}.yaml"
    sw = spec.load(path)
    assert main(["sweep", str(path), "-o", str(tmp_path / "r"), "--dry-run"]) == 0
    n = len(sw.runs())
    assert f"{len(sw.scenarios)} scenarios, {n} distinct runs" in capsys.readouterr().out
    assert sw.columns is not None
    if not name.endswith("_quick"):  # the table it makes is in the docs, by its name
        assert f"<!-- sweep-table {name} -->" in _docs_text()


def _docs_text() -> str:
    docs = Path(__file__).resolve().parents[2] / "docs"
    return "".join(p.read_text() for p in sorted(docs.glob("*.md")))


def test_the_paper_specs_are_the_paper_modules_experiments():
    from fuzzy_hdc_ros.offline import paper

    for name in ("paper_measurements", "paper_conclusions", "paper_steps"):
        for s in spec.load(studies.DIR / f"{name}.yaml").scenarios:
            assert (s["model"], s["K"], s["method"], s["input"]) == (
                "dry_friction", 11, "explicit", "sin"
            )  # fmt: skip
            assert (s["t_end"], s["sample_period"]) == (paper.T_END, paper.SAMPLE_PERIOD)
    meas = spec.load(studies.DIR / "paper_measurements.yaml").scenarios
    assert [s["label"] for s in meas] == [e.key for e in paper.EXPERIMENTS]
    for s, exp in zip(meas, paper.EXPERIMENTS, strict=True):
        want = normalize(
            {"choice": exp.choice, "dt": paper.DEFAULT_DT, "K": 11, "method": "explicit"}
            | {f"params.{k}": v for k, v in exp.params.items()}
            | {f"initial.{k}": list(v) for k, v in exp.initial.items()}
            | {"t_end": paper.T_END, "sample_period": paper.SAMPLE_PERIOD}
        )
        assert scenario_key(s) == scenario_key(want), exp.key
    steps = spec.load(studies.DIR / "paper_steps.yaml").scenarios
    assert [(s["choice"], s["dt"]) for s in steps] == [
        (e.choice, dt) for e in paper.EXPERIMENTS[:5] for dt in (1e-2, 1e-3, 1e-4, 1e-5)
    ]


@pytest.mark.parametrize("name", ["uncertainty_gap", "uncertainty_gap_quick"])
def test_the_uncertainty_specs_are_the_studys_scenarios(name):
    from fuzzy_hdc_ros.offline.studies import uncertainty

    sw = spec.load(studies.DIR / f"{name}.yaml")
    cases = uncertainty.scenarios(quick=name.endswith("quick"))
    assert [s["choice"] for s in sw.scenarios] == list(uncertainty.RULES) * len(cases)
    assert len(sw.runs()) == len(sw.scenarios) + len(cases)  # one extension run per case
    for i, sc in enumerate(cases):
        block = sw.scenarios[i * len(uncertainty.RULES) : (i + 1) * len(uncertainty.RULES)]
        twin = sw.extensions[i * len(uncertainty.RULES)]
        for s in [*block, twin]:
            assert (s.get("label", sc.name), s["model"]) == (sc.name, sc.model)
            assert s["t_end"] == sc.t_end
            assert (s["K"], s["dt"]) == (sc.kwargs["k"], sc.kwargs["dt"])
            assert s["sample_period"] == pytest.approx(sc.every * sc.kwargs["dt"], rel=1e-12)
            assert [s["input"], s.get("disturbance", "const:0")][: len(sc.inputs)] == list(
                sc.inputs
            )
            for group in ("params", "initial"):
                for k, v in sc.kwargs.get(group, {}).items():
                    assert (
                        s[f"{group}.{k}"]
                        == normalize({"model": sc.model, f"{group}.{k}": v})[f"{group}.{k}"]
                    ), (sc.name, k)
        assert (twin["solution"], twin["samples"]) == ("extension", 64)


def test_the_hdc_step_spec_through_a_sweep_is_the_step_size_study(tmp_path, monkeypatch):
    """config/sweeps/hdc_steps.yaml, shortened, against offline/studies/hdc_steps.py's own
    loop (index-aligned samples, its own relative errors and width ratios)."""
    from fuzzy_hdc_ros.offline.studies import hdc_steps

    t_end, dts = 0.02, [1e-5, 1e-4, 1e-3]
    monkeypatch.setattr(hdc_steps, "T_END", t_end)
    monkeypatch.setattr(hdc_steps, "DTS", tuple(dts))
    doc = studies.shortened(studies.read("hdc_steps"), t_end=t_end)
    doc["cases"] = [c for c in doc["cases"] if c["label"] == "stop"]  # both fallbacks
    doc["axes"]["dt"] = dts
    res = run_sweep(studies.parse(doc), tmp_path, sequential=True, progress=False)
    rows = res.table.to_pylist()
    for fallback in ("g-difference", "hukuhara"):
        study = [r for r in hdc_steps.table("stop", fallback) if r["method"] != "reference"]
        mine = [r for r in rows if r["fallback"] == fallback]
        assert [(r["method"], r["dt"]) for r in mine] == [(r["method"], r["dt"]) for r in study]
        for a, b in zip(mine, study, strict=True):
            assert a["fallbacks"] == b["fb"]
            for n in hdc_steps.NAMES:
                assert a[f"core_error_rel.{n}"] == pytest.approx(b[f"err_{n}"], rel=1e-9)
                assert a[f"max_width.{n}"] == b[f"w_{n}"]
            ratio = max(a[f"max_width_ratio.{n}"] for n in hdc_steps.NAMES)
            assert ratio == pytest.approx(b["ratio"], rel=1e-12)
    assert any(r["fallbacks"] > 0 for r in rows)  # the stop: the fallback is used
