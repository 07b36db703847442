"""How close each choice rule's gH solution comes to the attainable set (docs/UNCERTAINTY.md).

``python -m fuzzy_hdc_ros.offline.studies.uncertainty [--quick]`` prints the tables:

- the gap: for both models with their uncertain configurations, every choice rule, every
  state and the levels 0, 0.5 and 1: the share of output times at which the gH cut contains
  the extension method's cut (``contain``), and the median ratio of their widths
  (``ratio``, gH / attainable; 1 is a tight enclosure);
- the ranking of the rules per scenario (:func:`ranking`);
- the uncertain cylinder's support widths after 4 s per rule, driven and at rest
  (:func:`long_run`): which rules stay bounded;
- the convergence of the attainable set in the number of samples N: the support width
  averaged over the run, relative to the largest N.

The scenarios: dry friction as the issue that asked for this tried it (the paper's equation
with ``y0 = (-0.05, 0, 0.05)``, ``v0 = (0.9, 1, 1.1)``, K = 11, dt = 1e-3 s, u = sin t, 20 s);
the cylinder with ``config/hdc_uncertain.yaml`` driven by ``sine:0.5,1`` for 2 s.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.offline.enclosure import cut_gap
from fuzzy_hdc_ros.resources import share_file
from fuzzy_hdc_ros.solver import choice
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Solution, simulate
from fuzzy_hdc_ros.solver.signals import parse

RULES = ("hukuhara", "core_growth", "certain", "floor", "friction", "linear_width")
LEVELS = (0.0, 0.5, 1.0)


@dataclass(frozen=True)
class Scenario:
    """One uncertain configuration and its input."""

    name: str
    model: str
    t_end: float
    inputs: tuple[str, ...]
    every: int
    kwargs: dict[str, Any] = field(default_factory=dict)

    def stepper(self, **over: Any):
        return make_stepper(self.model, **{**self.kwargs, **over})

    def run(self, **over: Any) -> Solution:
        return simulate(
            self.stepper(**over), self.t_end, [parse(s) for s in self.inputs], self.every
        )


def scenarios(quick: bool = False) -> list[Scenario]:
    """The dry-friction case of the issue, dry friction with fuzzy parameters, the uncertain
    cylinder."""
    dry = Scenario(
        "dry_friction", "dry_friction", 20.0, ("sin",), 100,
        {"k": 11, "dt": 1e-3,
         "initial": {"position": (-0.05, 0.0, 0.0, 0.05), "velocity": (0.9, 1.0, 1.0, 1.1)}},
    )  # fmt: skip
    dpf = read_params_file(share_file("config/dry_friction_uncertain.yaml"))
    dry_params = Scenario(
        "dry_friction_uncertain", "dry_friction", 20.0, ("sin",), 100,
        {"k": 11, "dt": 1e-3, "params": dpf.params, "initial": dpf.initial},
    )  # fmt: skip
    pf = read_params_file(share_file("config/hdc_uncertain.yaml"))
    hdc = Scenario(
        "hdc_uncertain", "hdc", 0.5 if quick else 2.0, ("sine:0.5,1", "const:0"), 1000,
        {"k": 11, "dt": 1e-5, "params": pf.params},
    )  # fmt: skip
    return [dry, dry_params, hdc]


def gap(gh: Solution, ext: Solution) -> dict[str, dict[str, float]]:
    """Per state and level in LEVELS: the containment share and the median width ratio
    (:func:`~fuzzy_hdc_ros.offline.enclosure.cut_gap` of the gH cut around the attainable
    one, the common initial state left out)."""
    out: dict[str, dict[str, float]] = {}
    levels = gh.levels
    for i, name in enumerate(gh.state_names):
        row: dict[str, float] = {}
        g, e = gh.x[1:, i], ext.x[1:, i]  # the first row is the common initial state
        for r in LEVELS:
            k = int(np.argmin(np.abs(levels - r)))
            row[f"contain@{r:g}"], row[f"ratio@{r:g}"] = cut_gap(g[:, k], e[:, k])
        out[name] = row
    return out


def _selected(quick: bool, only: tuple[str, ...] = ()) -> list[Scenario]:
    return [sc for sc in scenarios(quick) if not only or sc.name in only]


def gap_table(samples: int, quick: bool = False, rules=RULES, only=()) -> list[dict[str, Any]]:
    rows = []
    for sc in _selected(quick, only):
        ext = sc.run(solution="extension", samples=samples)
        for rule in rules:
            sol = sc.run(choice=rule)
            status = "diverged" if sol.failure is not None else "ok"
            for state, vals in gap(sol, ext).items():
                rows.append({"scenario": sc.name, "rule": rule, "state": state, **vals,
                             "status": status})  # fmt: skip
    return rows


def ranking(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scenario and rule: the worst state's containment share at alpha = 0
    (``contain_worst``) and the median over states and levels of |log10 width ratio|
    (``log_gap``: 0 is a tight enclosure, 1 a factor of ten either way), best first: largest
    contain_worst, then smallest log_gap. A rule that diverged ranks last."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["rule"]), []).append(r)
    out = []
    for (scenario, rule), rs in groups.items():
        ratios = [r[f"ratio@{lv:g}"] for r in rs for lv in LEVELS]
        logs = [abs(np.log10(v)) if v > 0 else np.inf for v in ratios if np.isfinite(v)]
        ok = all(r["status"] == "ok" for r in rs)
        out.append({
            "scenario": scenario, "rule": rule,
            "contain_worst": min(r["contain@0"] for r in rs) if ok else 0.0,
            "log_gap": float(np.median(logs)) if logs and ok else float("inf"),
        })  # fmt: skip
    out.sort(key=lambda r: (r["scenario"], -r["contain_worst"], r["log_gap"]))
    return out


def convergence(ns: tuple[int, ...], quick: bool = False, only=()) -> list[dict[str, Any]]:
    """The attainable set's support width (per state, averaged over the output times) for each
    N, relative to that of the largest N."""
    rows = []
    for sc in _selected(quick, only):
        ends = {}
        for n in ns:
            st = sc.stepper(solution="extension", samples=n)
            sol = simulate(st, sc.t_end, [parse(s) for s in sc.inputs], sc.every)
            ends[n] = (sol.x[:, :, 0, 1] - sol.x[:, :, 0, 0]).mean(axis=0), st.design.size
        ref = ends[ns[-1]][0]
        for n in ns:
            w, size = ends[n]
            rel = {name: float(w[i] / ref[i]) if ref[i] > 0 else float("nan")
                   for i, name in enumerate(sol.state_names)}  # fmt: skip
            rows.append({"scenario": sc.name, "N": n, "samples": size, **rel})
    return rows


def long_run(t_end: float = 4.0, rules=RULES) -> list[dict[str, Any]]:
    """The uncertain cylinder's support widths after ``t_end`` s, driven (``sine:0.4,0.5``)
    and at rest with the valve closed (``const:0``), per rule and for the attainable set
    (``extension``, cut vertices only): does a rule stay bounded, and near what?"""
    pf = read_params_file(share_file("config/hdc_uncertain.yaml"))
    rows = []
    for rule in (*rules, "extension"):
        for profile in ("sine:0.4,0.5", "const:0"):
            kind = (
                {"solution": "extension", "samples": 0} if rule == "extension" else {"choice": rule}
            )
            st = make_stepper("hdc", 11, dt=1e-5, params=pf.params, **kind)
            sol = simulate(st, t_end, [parse(profile), parse("const:0")], 10000)
            w = sol.x[-1, :, 0, 1] - sol.x[-1, :, 0, 0]
            rows.append({"rule": rule, "input": profile,
                         **{f"w0.{n}": float(v) for n, v in zip(sol.state_names, w, strict=True)},
                         "status": "diverged" if sol.failure is not None else "ok"})  # fmt: skip
    return rows


def markdown(rows: list[dict[str, Any]], digits: int = 3) -> str:
    cols = list(dict.fromkeys(c for r in rows for c in r))  # every row's keys, in order
    fmt = lambda v: f"{v:.{digits}g}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) if c in r else "" for c in cols) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=64, help="extension samples per level (64)")
    ap.add_argument("--quick", action="store_true", help="the cylinder for 0.5 s only")
    ap.add_argument("--convergence", default="0,16,64,256", help="N values of the table")
    ap.add_argument("--only", default="", help="comma-separated scenario names (all)")
    ap.add_argument("--tables", default="gap,long,convergence", help="which tables (all)")
    args = ap.parse_args(argv)
    tables = set(args.tables.split(","))
    only = tuple(v for v in args.only.split(",") if v)
    assert "linear_width" in choice.names()
    if "gap" in tables:
        print("## gap (gH against the attainable set)\n")
        rows = gap_table(args.samples, args.quick, only=only)
        print(markdown(rows))
        print("\n## ranking (best first: worst-state containment at alpha = 0, then log gap)\n")
        print(markdown(ranking(rows)))
    if "long" in tables and (not only or "hdc_uncertain" in only):
        print("\n## the cylinder's support widths after 4 s (config/hdc_uncertain.yaml)\n")
        print(markdown(long_run()))
    ns = tuple(int(v) for v in args.convergence.split(","))
    if "convergence" not in tables:
        return 0
    print("\n## convergence in N (mean support width / that of the largest N)\n")
    print(markdown(convergence(ns, args.quick, only=only)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
