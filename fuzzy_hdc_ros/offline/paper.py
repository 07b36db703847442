"""The seed paper's Section 4 experiments (dry friction): figures, claims and measurements.

``python -m fuzzy_hdc_ros.offline.paper`` prints the measured tables of docs/REPRODUCTION.md;
``fuzzy-hdc figures -o DIR`` writes the plots.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Solution, simulate
from fuzzy_hdc_ros.solver.signals import Signal, parse

#: the step the figures use, chosen by the step-size study in docs/REPRODUCTION.md
DEFAULT_DT = 1e-5
T_END = 20.0
SAMPLE_PERIOD = 0.01


@dataclass(frozen=True)
class Experiment:
    key: str
    title: str
    choice: str
    params: Mapping[str, float] = field(default_factory=dict)
    initial: Mapping[str, object] = field(default_factory=dict)


EXPERIMENTS = (
    Experiment("fig1_hukuhara", "Fig. 1: rule 1, always branch (i)", "hukuhara"),
    Experiment("fig2_core_growth", "Fig. 2: rule 2, (i) while |core| grows", "core_growth"),
    Experiment("rule3_certain", "Rule 3: (ii) whenever it exists", "certain"),
    Experiment("fig3_floor", "Fig. 3: rule 4, uncertainty floor", "floor"),
    Experiment("fig4_friction", "Fig. 4: rule 5, small velocity grows uncertainty", "friction"),
    Experiment(
        "eps0_crisp_init", "eps = 0, crisp initial values, rule 1", "hukuhara", {"eps": 0.0}
    ),
    Experiment(
        "eps0_fuzzy_init",
        "eps = 0, y(0) = (-0.01, 0, 0, 0.01), rule 5",
        "friction",
        {"eps": 0.0},
        {"position": (-0.01, 0.0, 0.0, 0.01)},
    ),
    Experiment("delta1_friction", "delta = 1, rule 5", "friction", {"delta": 1.0}),
)


def run(exp: Experiment, k: int = 11, dt: float = DEFAULT_DT, t_end: float = T_END) -> Solution:
    stepper = make_stepper("dry_friction", k, exp.choice, dt, "explicit", exp.params, exp.initial)
    every = max(1, round(SAMPLE_PERIOD / dt))
    return simulate(stepper, t_end, [parse("sin")], every)


def growth_rate(t: np.ndarray, w: np.ndarray, t_from: float = 5.0) -> float:
    """Least-squares slope of log(width) over t >= t_from (1/s); nan if widths vanish."""
    m = (t >= t_from) & (w > 0)
    if m.sum() < 10:
        return float("nan")
    return float(np.polyfit(t[m], np.log(w[m]), 1)[0])


#: |core midpoint of v| below which the friction sticks (m/s), and the time after which the
#: position floor is checked (s)
SLOW_V, LATE_T = 0.05, 10.0
#: the claims' numbers that are not plain widths: metrics() name -> sweep column name
STORED_NAMES = {
    "rate y 1/s": "paper.rate_y",
    "mean w_v |v|<0.05": "paper.mean_w_v_slow",
    "mean w_v |v|>=0.05": "paper.mean_w_v_fast",
    "min w_y t>10": "paper.min_w_y_late",
}
STORED_COLUMNS = tuple(STORED_NAMES.values())


def _claims(t: np.ndarray, wy: np.ndarray, wv: np.ndarray, v_mid: np.ndarray) -> dict:
    small = np.abs(v_mid) < SLOW_V
    late = t > LATE_T
    return {
        "rate y 1/s": growth_rate(t, wy),
        "mean w_v |v|<0.05": float(wv[small].mean()) if small.any() else float("nan"),
        "mean w_v |v|>=0.05": float(wv[~small].mean()) if (~small).any() else float("nan"),
        "min w_y t>10": float(wy[late].min()) if late.any() else float("nan"),
    }


def metrics(sol: Solution) -> dict[str, float]:
    """The numbers the claims are checked with (support widths, 0-level)."""
    wy, wv = sol.width("position"), sol.width("velocity")
    claims = _claims(sol.t, wy, wv, sol.core_mid("velocity"))
    return {
        "w_y(T)": float(wy[-1]),
        "w_v(T)": float(wv[-1]),
        "max w_y": float(wy.max()),
        "max w_v": float(wv.max()),
        **claims,
        "y core(T)": float(sol.core_mid("position")[-1]),
        "diverged at s": float("nan") if sol.failure is None else sol.failure.t,
    }


def stored_metrics(
    t: np.ndarray, support: np.ndarray, core: np.ndarray, state_names: list[str]
) -> dict[str, float]:
    """The claims' numbers of :func:`metrics` that are not widths, core or divergence, from a
    sweep's stored result (support and core bounds at the samples, ``(S, n, 2)``), by their
    sweep column names (:data:`STORED_NAMES`)."""
    iy, iv = state_names.index("position"), state_names.index("velocity")
    wy = support[:, iy, 1] - support[:, iy, 0]
    wv = support[:, iv, 1] - support[:, iv, 0]
    v_mid = 0.5 * (core[:, iv, 0] + core[:, iv, 1])
    return {STORED_NAMES[k]: v for k, v in _claims(t, wy, wv, v_mid).items()}


def reproduce(
    out_dir: str | Path, k: int = 11, dt: float | None = None, t_end: float = T_END
) -> list[Path]:
    """Write one PNG per experiment into out_dir; returns the paths."""
    from fuzzy_hdc_ros.offline.output import plot_solution

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    u: list[Signal] = [parse("sin")]
    for exp in EXPERIMENTS:
        sol = run(exp, k, dt or DEFAULT_DT, t_end)
        note = "" if sol.failure is None else f" (stopped: {sol.failure})"
        path = out / f"{exp.key}.png"
        paths.append(plot_solution(sol, path, exp.title + note, u))
    return paths


def _table(rows: list[dict[str, object]]) -> str:
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for r in rows:
        cells = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def report(k: int = 11) -> str:
    """Markdown: the measurements per experiment and the step-size study."""
    rows = []
    for exp in EXPERIMENTS:
        rows.append({"experiment": exp.key, **metrics(run(exp, k))})
    sweeps = []
    fuzzy_y0 = {"position": (-0.01, 0.0, 0.0, 0.01)}
    for label, params, init in (
        ("eps=0, crisp init", {"eps": 0.0}, {}),
        ("eps=0, fuzzy y(0)", {"eps": 0.0}, fuzzy_y0),
        ("eps=1e-4, fuzzy y(0)", {}, fuzzy_y0),
        ("delta=1", {"delta": 1.0}, {}),
    ):
        for rule in ("hukuhara", "core_growth", "certain", "floor", "friction"):
            m = metrics(run(Experiment(label, label, rule, params, init), k))
            keys = ("max w_y", "max w_v", "w_v(T)", "rate y 1/s", "diverged at s")
            sweeps.append({"case": label, "rule": rule, **{c: m[c] for c in keys}})
    study = []
    for exp in EXPERIMENTS[:5]:
        for dt in (1e-2, 1e-3, 1e-4, 1e-5):
            m = metrics(run(exp, k, dt))
            keys = ("y core(T)", "w_y(T)", "w_v(T)", "max w_v", "diverged at s")
            study.append({"rule": exp.choice, "dt": dt, **{c: m[c] for c in keys}})
    return (
        f"### Measurements (K = {k}, dt = {DEFAULT_DT:g} s, T = {T_END:g} s)\n\n"
        + _table(rows)
        + "\n\n### The conclusions' experiments, every rule\n\n"
        + _table(sweeps)
        + "\n\n### Step-size study (T = 20 s)\n\n"
        + _table(study)
        + "\n"
    )


def main() -> None:
    ap = OneLineParser(description=__doc__)
    ap.add_argument("-K", "--levels", type=int, default=11)
    print(report(ap.parse_args().levels))


if __name__ == "__main__":
    main()
