"""How close each choice rule's gH solution comes to the attainable set (docs/UNCERTAINTY.md).

``python -m fuzzy_hdc_ros.offline.studies.uncertainty [--quick]`` prints the tables:

- the gap: for both models with their uncertain configurations, every choice rule, every
  state and the levels 0, 0.5 and 1: the share of output times at which the gH cut contains
  the extension method's cut (``contain``), and the median ratio of their widths
  (``ratio``, gH / attainable; 1 is a tight enclosure);
- the ranking of the rules per scenario (:func:`ranking`);
- the uncertain cylinder's support widths after 4 s per rule, driven and at rest
  (:func:`long_run`): which rules stay bounded;
- the designs of the attainable set against a dense Monte Carlo reference: how much each
  misses, beside its own error estimate (:func:`design_table`).

The scenarios: dry friction as the issue that asked for this tried it (the paper's equation
with ``y0 = (-0.05, 0, 0.05)``, ``v0 = (0.9, 1, 1.1)``, K = 11, dt = 1e-3 s, u = sin t, 20 s);
the cylinder with ``config/hdc_uncertain.yaml`` driven by ``sine:0.5,1`` for 2 s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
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

    def every_for(self, st) -> int:
        """Steps of ``st`` per output: ``every`` is in steps of the gH step ``dt``, and the
        attainable set's samples take their own (the outputs fall at the same times)."""
        return max(1, round(self.every * self.kwargs["dt"] / st.dt))

    def run(self, **over: Any) -> Solution:
        st = self.stepper(**over)
        return simulate(st, self.t_end, [parse(s) for s in self.inputs], self.every_for(st))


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


#: the designs of the design table: (label, edge points, refinement rounds, live budget)
DESIGNS = (
    ("vertices", 0, 0, 0),
    ("edges", 1, 0, 0),
    ("edges + 2 refinement rounds", 1, 2, 0),
    ("vertices + live refinement", 0, 0, 1024),
)


def design_table(draws: int = 4000, quick: bool = False, only=()) -> list[dict[str, Any]]:
    """How much of the attainable set each design (:data:`DESIGNS`) misses, against a dense
    Monte Carlo reference of ``draws`` points per checked level (uniform in the cut box, half
    of them with the signum picks at 0 or 1) run by the same integrator with the same inputs
    (held over 1 ms ticks for the live design, as the node holds them), so that only the
    designs differ: per state the largest reach of the reference beyond the envelope over
    the output times and the levels 0 and 1 (``miss``), and the run's own error estimate
    (``estimate``), both relative to the largest support width."""
    rows = []
    for sc in _selected(quick, only):
        inputs = [parse(s) for s in sc.inputs]
        refs = {held: _monte_carlo(sc, inputs, draws, held) for held in (False, True)}
        for label, edge, rounds, live in DESIGNS:
            ref = refs[bool(live)]
            st = sc.stepper(solution="extension", edge_points=edge, track=rounds > 0,
                            refine_live=live)  # fmt: skip
            every = sc.every_for(st)
            if live:  # as the node runs it: one call per 1 ms tick with the inputs held
                x = _ticks(st, inputs, sc.t_end, every)
            else:
                sol = simulate(st, sc.t_end, inputs, every)
                if rounds:
                    st.refine(inputs, every, sol.x, rounds=rounds)
                x = sol.x
            k = x.shape[2]
            env = x[1 : len(ref) + 1][:, :, [0, k - 1]]
            width = (x[..., 0, 1] - x[..., 0, 0]).max(axis=0)
            miss = np.maximum(env[..., 0] - ref[..., 0], ref[..., 1] - env[..., 1])
            miss = np.maximum(miss, 0.0).max(axis=(0, 2)) / np.where(width > 0, width, 1.0)
            share = st.error_share()
            row = {"scenario": sc.name, "design": label, "samples": st.design.size}
            for i, n in enumerate(sol_names(st)):
                row[f"miss.{n}"] = float(miss[i])
                row[f"estimate.{n}"] = float(share[i])
            rows.append(row)
            st.close()
    return rows


def sol_names(st) -> tuple[str, ...]:
    return st.model.state_names


def _ticks(st, inputs, t_end: float, every: int) -> np.ndarray:
    """The envelope every ``every`` steps of a stepper advanced one 1 ms tick at a time."""
    per_tick = max(1, round(1e-3 / st.dt))
    from fuzzy_hdc_ros.solver.signals import pack, value

    kinds, par = pack(inputs)
    out = [st.x.copy()]
    done = 0
    while done + per_tick <= round(t_end / st.dt):
        t = done * st.dt
        st.advance_held(per_tick, [value(kd, par, j, t) for j, kd in enumerate(kinds)])
        done += per_tick
        if done % every == 0:
            out.append(st.x.copy())
    return np.array(out)


def _held_inputs(inputs, dt: float, start: int, n: int) -> np.ndarray:
    """(n, n_in) the inputs of steps start .. start + n - 1, each the value at the start of
    its 1 ms tick (no input dynamics: the uncertain cylinder has none)."""
    from fuzzy_hdc_ros.solver.signals import pack, value

    kinds, par = pack(inputs)
    per_tick = max(1, round(1e-3 / dt))
    steps = np.arange(start, start + n)
    ticks = (steps // per_tick) * per_tick * dt
    return np.array([[value(k, par, j, t) for j, k in enumerate(kinds)] for t in ticks])


def _monte_carlo(sc: Scenario, inputs, draws: int, held: bool) -> np.ndarray:
    """(n_out, n, 2 levels (0, 1), 2) the envelope of the Monte Carlo reference (``held``:
    the inputs held over 1 ms ticks)."""
    from fuzzy_hdc_ros.solver import sampling

    base = sc.stepper(solution="extension", edge_points=0)
    every = sc.every_for(base)
    des = base.design
    rng = np.random.default_rng(20261224)
    env = []
    for k in (0, len(des.levels) - 1):
        u = rng.uniform(0.0, 1.0, (draws, des.unit.shape[1]))
        u[draws // 2 :, des.n_inputs :] = rng.integers(
            0, 2, (draws - draws // 2, des.picks.shape[1])
        )
        flat = np.setdiff1d(np.arange(u.shape[1]), des.uncertain(k))
        u[:, flat] = 0.0
        kind = np.full(draws, sampling.SOBOL, np.int8)
        mc = sampling.Design(des.levels, des.lo, des.hi, des.n_inputs, np.full(draws, k),
                             u, np.zeros(draws, np.int8), kind)  # fmt: skip
        ens = base._ensemble(mc)
        n_total = round(sc.t_end / base.dt)
        n_total -= n_total % every
        chunk = every * max(1, 2000 // every)
        rows = []
        for start in range(0, n_total, chunk):
            n = min(chunk, n_total - start)
            u = _held_inputs(inputs, base.dt, start, n) if held else None
            res = ens.run(u if held else ens.inputs(n, start * base.dt, signals=inputs), every)
            rows.append(res.full[:, :, k].copy())
        ens.close()
        env.append(np.concatenate(rows))
    base.close()
    return np.stack(env, axis=2)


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
    ap = OneLineParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=0, help="extension Sobol samples per level")
    ap.add_argument("--quick", action="store_true", help="the cylinder for 0.5 s only")
    ap.add_argument("--draws", type=int, default=4000, help="Monte Carlo points per level")
    ap.add_argument("--only", default="", help="comma-separated scenario names (all)")
    ap.add_argument("--tables", default="gap,long,design", help="which tables (all)")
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
    if "design" in tables:
        print("\n## the designs against a dense Monte Carlo reference (relative to the largest "
              "support width)\n")  # fmt: skip
        print(markdown(design_table(args.draws, args.quick, only=only)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
