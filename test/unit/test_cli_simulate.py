"""``fuzzy-hdc simulate`` and ``figures``: output formats and one-line errors for bad input."""

from pathlib import Path

import numpy as np
import pytest

from fuzzy_hdc_ros.cli.main import main
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.offline.output import csv_header, read_csv
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import simulate
from fuzzy_hdc_ros.solver.signals import parse

REPO = Path(__file__).resolve().parents[2]


def test_csv_has_the_interface_columns_and_the_api_values(tmp_path):
    out = tmp_path / "run.csv"
    png = tmp_path / "run.png"
    rc = main(
        [
            "simulate",
            "-K",
            "4",
            "--dt",
            "1e-4",
            "--t-end",
            "3",
            "--choice",
            "floor",
            "--init",
            "position=-0.1,0,0,0.1",
            "--sample-period",
            "0.05",
            "-o",
            str(out),
            "--plot",
            str(png),
            "-q",
        ]
    )
    assert rc == 0
    header, data = read_csv(out)
    assert header == csv_header(("position", "velocity"), 4)
    assert header[:3] == ["t", "position_lower_0", "position_upper_0"]
    assert header[-1] == "velocity_upper_3"
    st = make_stepper("dry_friction", 4, "floor", 1e-4, initial={"position": (-0.1, 0, 0, 0.1)})
    sol = simulate(st, 3.0, [parse("sin")], 500)
    np.testing.assert_array_equal(data[:, 0], sol.t)
    np.testing.assert_array_equal(data[:, 1:], sol.x.reshape(len(sol.t), -1))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_crisp_friction_is_accepted_and_stays_crisp(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert (
        main(["simulate", "--crisp-friction", "--t-end", "2", "--dt", "1e-3", "-o", str(out), "-q"])
        == 0
    )
    _, data = read_csv(out)
    np.testing.assert_array_equal(data[:, 1::2], data[:, 2::2])


@pytest.mark.slow
def test_figures_writes_one_png_per_experiment(tmp_path):
    from fuzzy_hdc_ros.offline.paper import EXPERIMENTS

    assert main(["figures", "-o", str(tmp_path), "--dt", "1e-3", "--t-end", "1", "-K", "3"]) == 0
    pngs = sorted(p.stem for p in tmp_path.glob("*.png"))
    assert pngs == sorted(e.key for e in EXPERIMENTS)


def test_params_file_sets_the_run_and_options_override_it(tmp_path):
    import yaml

    cfg = yaml.safe_load((REPO / "config" / "hdc.yaml").read_text())["/**"]["ros__parameters"]
    out = tmp_path / "pf.csv"
    args = [
        "simulate",
        "--params-file",
        str(REPO / "config" / "hdc.yaml"),
        "--input",
        "const:0.5",
        "--t-end",
        "0.02",
        "--param",
        "mass=40",
        "-K",
        "3",
        "-o",
        str(out),
        "-q",
    ]
    assert main(args) == 0
    _, data = read_csv(out)
    fields = set(registry.get("hdc").make_params().__dataclass_fields__)
    params = {k: v for k, v in cfg.items() if k in fields} | {"mass": 40.0}
    init = {k[len("initial_") :]: v for k, v in cfg.items() if k.startswith("initial_")}
    floors = {
        k[len("uncertainty_floor_") :]: v
        for k, v in cfg.items()
        if k.startswith("uncertainty_floor_")
    }
    st = make_stepper(
        "hdc",
        3,
        cfg["choice"],
        cfg["dt"],
        cfg["method"],
        params,
        init,
        floors,
        cfg["small_velocity"],
    )
    sol = simulate(st, 0.02, [parse("const:0.5"), parse("const:0")], round(0.01 / cfg["dt"]))
    np.testing.assert_array_equal(data[:, 1:], sol.x.reshape(len(sol.t), -1))
