"""Sweep specs: expansion, ranges, normalization, store keys, and one-line errors (exit 2,
nothing started) for bad input."""

import itertools

import pytest

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.offline.sweep import spec
from fuzzy_hdc_ros.offline.sweep.keys import SpecError, normalize
from fuzzy_hdc_ros.offline.sweep.store import scenario_key
from fuzzy_hdc_ros.solver.factory import DEFAULT_SAMPLES, DEFAULT_SEED


def test_axes_are_crossed_first_axis_slowest_and_cases_outermost():
    sw = spec.parse(
        {
            "base": {"K": 3, "params": {"mu": 0.3}},
            "axes": {"choice": ["hukuhara", "certain"], "params.eps": [1e-4, 1e-3, 1e-2]},
            "cases": [{"label": "a"}, {"label": "b", "params.a": 2.0}],
        }
    )
    got = [(s["label"], s["choice"], s["params.eps"], s["params.a"]) for s in sw.scenarios]
    want = [
        (lab, ch, eps, a)
        for lab, a in (("a", 1.0), ("b", 2.0))
        for ch, eps in itertools.product(["hukuhara", "certain"], [1e-4, 1e-3, 1e-2])
    ]
    assert got == want
    assert all(s["K"] == 3 and s["params.mu"] == 0.3 for s in sw.scenarios)
    assert sw.references == [None] * 12


@pytest.mark.parametrize(
    ("axis", "values"),
    [
        ({"start": 0.2, "stop": 1.0, "step": 0.2}, [0.2, 0.4, 0.6, 0.8, 1.0]),
        ({"start": 1.0, "stop": 0.0, "step": -0.25}, [1.0, 0.75, 0.5, 0.25, 0.0]),
        ({"start": 0.0, "stop": 1.0, "step": 0.3}, [0.0, 0.3, 0.6, 0.9]),
        ({"start": 3, "stop": 11, "step": 4}, [3, 7, 11]),
        ({"start": 0.0, "stop": 1.0, "num": 3}, [0.0, 0.5, 1.0]),
        ({"start": 1e-6, "stop": 1e-3, "factor": 10}, [1e-6, 1e-5, 1e-4, 1e-3]),
        ({"start": 1e-3, "stop": 1e-5, "factor": 0.1}, [1e-3, 1e-4, 1e-5]),
        ({"start": 1e-4, "stop": 1.0, "num": 5, "scale": "log"}, [1e-4, 1e-3, 1e-2, 1e-1, 1.0]),
        ({"values": [0.5, 0.25]}, [0.5, 0.25]),
        ({"start": 0.5, "stop": 0.5, "step": 0.1}, [0.5]),
    ],
)
def test_ranges_give_the_decimal_values_they_describe(axis, values):
    got = spec._axis(axis, "axes.x")
    assert got == pytest.approx(values, rel=1e-12, abs=0)
    if "num" not in axis:  # decimal arithmetic: exactly the numbers one would type
        assert got == values
    assert [type(v) for v in got] == [type(v) for v in values]


def test_the_same_run_written_two_ways_has_one_key_and_labels_do_not_count():
    a = normalize({"choice": "5", "dt": 1e-5, "K": 11, "label": "x"})
    b = normalize({"choice": "friction", "params.mu": 0.4, "floors.position": 0.05})
    assert a["choice"] == b["choice"] == "friction"
    assert scenario_key(a) == scenario_key(b)
    assert scenario_key(a) != scenario_key(b | {"params.mu": 0.5})
    assert scenario_key(a) != scenario_key(a, version="0.0.0")


def test_fuzzy_values_are_trapezoids_and_crisp_ones_numbers():
    s = normalize({"initial.position": [-0.1, 0, 0.1], "params.mu": [0.4, 0.4, 0.4, 0.4]})
    assert s["initial.position"] == [-0.1, 0.0, 0.0, 0.1]
    assert s["params.mu"] == 0.4
    s = normalize({"params.mu": [0.3, 0.4, 0.45, 0.5]})  # passed through to the model
    assert s["params.mu"] == [0.3, 0.4, 0.45, 0.5]


def test_an_axis_of_fuzzy_values_lists_them_as_elements():
    sw = spec.parse({"axes": {"initial.position": [0.0, [-0.01, 0.0, 0.01]]}})
    assert [s.get("initial.position") for s in sw.scenarios] == [0.0, [-0.01, 0.0, 0.0, 0.01]]


def test_the_reference_is_each_scenario_with_the_reference_keys_changed():
    sw = spec.parse(
        {"axes": {"dt": [1e-3, 1e-4], "choice": ["floor", "certain"]}, "reference": {"dt": 1e-6}}
    )
    for s, r in zip(sw.scenarios, sw.references, strict=True):
        assert r == s | {"dt": 1e-6}
    assert len({scenario_key(r) for r in sw.references}) == 2


def test_a_scenario_keeps_the_keys_its_solution_uses():
    """gH drops samples and seed; extension drops the choice rule's keys (choice, fallback,
    v_small, floors), so one extension run serves every rule."""
    gh = normalize({"choice": "floor", "samples": 8, "seed": 3})
    assert gh["solution"] == "gh" and "samples" not in gh and "seed" not in gh
    assert gh == normalize({"choice": "floor"})
    ext = normalize({"solution": "extension", "choice": "floor", "floors.position": 0.1})
    assert (ext["samples"], ext["seed"]) == (DEFAULT_SAMPLES, DEFAULT_SEED)  # make_stepper's
    assert not {"choice", "fallback", "v_small"} & set(ext)
    assert not any(k.startswith("floors.") for k in ext)
    assert scenario_key(ext) == scenario_key(
        normalize({"solution": "extension", "samples": DEFAULT_SAMPLES})
    )
    sw = spec.parse(
        {"axes": {"choice": ["floor", "certain", "friction"]}, "extension": {"samples": 16}}
    )
    assert len({scenario_key(e) for e in sw.extensions}) == 1
    assert len(sw.runs()) == 4  # three gH runs and the one extension run they share
    (twin,) = {scenario_key(e): e for e in sw.extensions}.values()
    assert twin == normalize({"solution": "extension", "samples": 16})


def test_hdc_scenarios_get_the_disturbance_and_the_model_defaults():
    s = normalize({"model": "hdc"})
    assert s["disturbance"] == "const:0"
    assert s["method"] == "semi-implicit" and s["fallback"] == "g-difference"
    assert "disturbance" not in normalize({"model": "dry_friction"})


BAD = [
    ({"axes": {"params.mux": [1, 2]}}, "axes.params.mux: unknown dry_friction parameter"),
    ({"base": {"colour": 1}}, "base.colour: unknown key"),
    ({"axes": {"choice": []}}, "axes.choice: empty axis"),
    ({"axes": {"dt": {"values": []}}}, "axes.dt: empty axis"),
    ({"axes": {"dt": {"start": 1e-3, "stop": 1e-2, "step": 0}}}, "axes.dt.step: must not be 0"),
    ({"axes": {"dt": {"start": 1e-3, "stop": 1e-2, "step": -1e-3}}}, "axes.dt.step: -0.001 points"),
    ({"axes": {"params.eps": {"start": 1e-3, "stop": 1e-1, "factor": 0.1}}}, "factor: 0.1 points"),
    ({"axes": {"dt": {"start": 1e-3, "stop": 1e-2}}}, "axes.dt: a range takes one of"),
    ({"axes": {"dt": {"start": 1e-3, "stop": 1e-2, "stride": 1}}}, "axes.dt.stride: unknown"),
    ({"axes": {"dt": 1e-3}}, "axes.dt: an axis is a list"),
    ({"axes": {"dt": [1e-3, -1.0]}}, "axes.dt: must be > 0"),
    ({"base": {"K": 1}}, "base.K: alpha levels"),
    ({"base": {"choice": "best"}}, "base.choice: unknown choice function"),
    ({"base": {"input": "square:1"}}, "base.input: profile"),
    ({"base": {"initial": {"position": [1, 0, 2]}}}, "base.initial.position: a trapezoid"),
    ({"base": {"initial.pressure_a": 1e5}}, "base.initial.pressure_a: unknown dry_friction state"),
    ({"base": {"disturbance": "const:1"}}, "base.disturbance: model dry_friction has no"),
    ({"axes": {"choice": ["floor"]}, "cases": [{"choice": "certain"}]}, "cases[0].choice: also"),
    ({"axes": {"K": {"start": 2, "stop": 10**9, "step": 1}}}, "axes.K: more than"),
    ({"runs": 3}, "runs: unknown section"),
    ({"table": {"columns": ["nope"]}}, "table.columns: unknown column 'nope'"),
    ({"reference": {}}, "reference: give the keys"),
    ({"axes": {"solution": ["gh", "exact"]}}, "axes.solution: unknown value 'exact'"),
    ({"base": {"solution": "extension", "samples": -1}}, "base.samples: expected an integer"),
    ({"base": {"seed": 1.5}}, "base.seed: expected an integer"),
    ({"extension": {"dt": 1e-4}}, "extension.dt: not set here (the paired runs share"),
    ({"extension": {"sample_period": 0.1}}, "extension.sample_period: not set here"),
    ({"extension": {"label": "x"}}, "extension.label: not set here"),
    ({"extension": {"solution": "gh"}}, "extension.solution: not set here"),
    ({"extension": {"samples": "many"}}, "extension.samples: expected an integer"),
    ({"table": {"columns": ["contain0.position"]}}, "unknown column 'contain0.position'"),
    ({"table": {"metrics": ["nope"]}}, "table.metrics: unknown metric set 'nope'; known: paper"),
    ({"base": {"model": "hdc"}, "table": {"metrics": ["paper"]}}, "paper is for dry_friction"),
    ({"table": {"rows": 3}}, "table: expected {columns"),
    ({"base": {"params_file": "/nonexistent/p.yaml"}}, "base.params_file: cannot read params"),
    ({"base": {"params_file": 3}}, "base.params_file: expected a name"),
]


@pytest.mark.parametrize(("doc", "message"), BAD)
def test_bad_specs_name_the_key(doc, message):
    with pytest.raises(SpecError) as err:
        spec.parse(doc)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("axes:\n  params.mux: [1, 2]\n", "axes.params.mux: unknown dry_friction parameter"),
        ("axes:\n  choice: []\n", "axes.choice: empty axis"),
        ("axes:\n  dt: {start: 1e-3, stop: 1e-2, step: 0}\n", "axes.dt.step: must not be 0"),
        ("axes:\n  dt: {start: 1e-3, stop: 1e-2, step: -1e-3}\n", "axes.dt.step: -0.001"),
        ("base: {dt: [1\n", "spec.yaml: "),
    ],
)
def test_cli_bad_spec_is_one_line_exit_2_and_nothing_is_started(tmp_path, capsys, text, message):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    out = tmp_path / "results"
    assert main(["sweep", str(path), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert err.startswith("fuzzy-hdc sweep: error: ")
    assert not out.exists()  # nothing started: no results directory, no cluster


def test_cli_option_errors_are_one_line(tmp_path, capsys):
    path = tmp_path / "spec.yaml"
    path.write_text("base: {t_end: 0.0}\n")
    for argv in (
        ["--workers", "0"],
        ["--scheduler", "localhost"],
        ["--workers", "2", "--sequential"],
        ["--max-batch", "0"],
    ):
        with pytest.raises(SystemExit) as ex:
            rc = main(["sweep", str(path), "-o", str(tmp_path / "r"), *argv])
            raise SystemExit(rc)
        assert ex.value.code == 2
        assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("base: {dt: 1e-5}\naxes:\n  params.eps: [1e-4, 2E-3]\n")
    sw = spec.load(path)
    assert [s["dt"] for s in sw.scenarios] == [1e-5, 1e-5]
    assert [s["params.eps"] for s in sw.scenarios] == [1e-4, 2e-3]


def test_the_example_spec_is_valid():
    from pathlib import Path

    sw = spec.load(Path(__file__).resolve().parents[2] / "config/sweeps/dry_friction_rules.yaml")
    assert {s["choice"] for s in sw.scenarios} == {
        "hukuhara", "core_growth", "certain", "floor", "friction"
    }  # fmt: skip
    assert len(sw.scenarios) == len({scenario_key(s) for s in sw.scenarios})
