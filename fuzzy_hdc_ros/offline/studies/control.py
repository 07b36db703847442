"""What the fuzzy cylinder tells a control engineer: the closed loop under every choice rule.

``python -m fuzzy_hdc_ros.offline.studies.control [-o docs/figures] [--quick]`` (a few
minutes, most of it the extension method; ``--quick``: the band study only) regenerates the
tables and figures of docs/CONTROL.md:

1. tuning: the P step response for several gains, the residual oscillation after a step
   against the P gain and an extra output delay (where the loop stops settling), and the
   candidates P, PI and PD on the step and the sine (rule ``floor``, K = 3: the band is at
   its floor, this is the core);
2. bands: for each case (the gH method with each choice rule, with ``config/hdc.yaml`` and
   with ``config/hdc_uncertain.yaml``; the extension method with the uncertain config, the
   cut box vertices alone, N = 0) and each setpoint profile, the position band (the support,
   0-cut, and the core) and the tracking error band ``e = r - y`` over the support
   ``[r - upper_0, r - lower_0]`` and over the core, tabled and plotted; for the uncertain
   gH cases, how often their band contains the extension band (:func:`enclosure`). The
   uncertain cases run shorter profiles (PROFILES_UNCERTAIN).

Every run is :func:`fuzzy_hdc_ros.offline.closed_loop.run`: hdc_node's in-tick controller
(``controller: pid``) at 1 kHz, the default gains unless a row says otherwise, dt = 1e-5 s
semi-implicit, K = 11 for the bands.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzy_hdc_ros.arguments import OneLineParser
from fuzzy_hdc_ros.device import control_loop as cl
from fuzzy_hdc_ros.device.control_spec import KD, KI, KP, device_specs
from fuzzy_hdc_ros.device.params_file import read_params_file
from fuzzy_hdc_ros.offline import closed_loop
from fuzzy_hdc_ros.offline.studies.uncertainty import gap
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import factory

RATE = 1000.0
DT = 1e-5
SUBSTEPS = round(1 / (RATE * DT))
#: the 2 % band of docs/CONTROL.md (of the 0.2 m stroke)
BAND = 0.004
#: setpoint profiles: (profile in m, run length s, start of the evaluated window s: the
#: step's steady state, the sine's last period)
PROFILES = {
    "step": ("step:0.05,0.15,0.1", 1.0, 0.5),
    "sine": ("sine:0.02,1,0.1", 3.0, 2.0),
}
T_STEP = 0.05


@dataclass(frozen=True)
class Case:
    """One row group of the band study: an integration method (``gH``: the generalized
    Hukuhara Euler step with a choice rule; ``extension``: the attainable set, the envelope
    of the cut boxes' vertices plus ``edge_points`` points per box edge and ``samples``
    Sobol points per level) with a params file and its setpoint profiles."""

    name: str
    rule: str | None
    solution: str = "gH"
    params_file: str = "config/hdc.yaml"
    samples: int = 0
    profiles: dict = field(default_factory=lambda: PROFILES)
    edge_points: int = 0

    def missing(self) -> str | None:
        """Why this case cannot run on this checkout (None: it can)."""
        if not Path(self.params_file).exists():
            return f"{self.params_file} is not in this checkout"
        if self.solution.lower() not in getattr(factory, "SOLUTIONS", ("gh",)):
            return f"--solution {self.solution} is not in this checkout"
        return None

    def stepper_options(self) -> dict:
        """The factory's keywords for the method (none for gH)."""
        if self.solution.lower() == "gh":
            return {}
        return {"solution": self.solution.lower(), "samples": self.samples,
                "edge_points": self.edge_points}  # fmt: skip


FLOOR = Case("gH, floor", "floor")
UNCERTAIN = "config/hdc_uncertain.yaml"
#: the extension method's Sobol points per level on top of the 2^7 cut box vertices (with no
#: edge points: the vertices alone, 1408 crisp runs at K = 11; docs/UNCERTAINTY.md, "The
#: designs against a dense reference": up to 4 % of a band short)
EXT_SAMPLES = 0
#: the profiles of the uncertain cases, shorter than PROFILES (the extension method runs 1408
#: crisp cylinders): the step's steady state 0.4 to 0.6 s, the sine's second period
PROFILES_UNCERTAIN = {
    "step": ("step:0.05,0.15,0.1", 0.6, 0.4),
    "sine": ("sine:0.02,1,0.1", 2.0, 1.0),
}
EXTENSION = Case(
    "extension, uncertain", None, "extension", UNCERTAIN, EXT_SAMPLES, PROFILES_UNCERTAIN
)
CASES = (
    [Case(f"gH, {rule}", rule) for rule in choices.names()]
    + [Case(f"gH, {rule}, uncertain", rule, "gH", UNCERTAIN, 0, PROFILES_UNCERTAIN)
       for rule in choices.names()]
    + [EXTENSION]
)  # fmt: skip


def loop_values(**over: float | str) -> dict:
    """Device parameter values of the loop (``pid.`` names) with ``over`` (short names)."""
    vals = {s.name: s.default for s in device_specs()}
    vals["max_valve_voltage"] = 1.0
    vals.update({f"pid.{k}": v for k, v in over.items()})
    return vals


def run(
    case: Case,
    setpoint: str,
    t_end: float,
    k: int = 11,
    gains: tuple[float, float, float] = (KP, KI, KD),
    delay_ticks: int = 0,
    rate_hz: float = RATE,
) -> closed_loop.ClosedLoopRun:
    """One closed-loop run of ``case`` tracking ``setpoint`` (every tick sampled)."""
    pf = read_params_file(case.params_file)
    st = factory.make_stepper(
        "hdc", k, case.rule or pf.other.get("choice"), DT, "semi-implicit", pf.params,
        pf.initial, pf.floors(), pf.other.get("small_velocity"), **case.stepper_options(),
    )  # fmt: skip
    kp, ki, kd = gains
    vals = loop_values(kp=kp, ki=ki, kd=kd, setpoint=setpoint)
    vals["pid.delay_ticks"] = delay_ticks
    substeps = closed_loop.substeps_per_tick(rate_hz, st.dt)  # the solution's own step
    loop = cl.ControlLoop(cl.device_settings(vals), substeps * st.dt, 0.0, float(st.params.stroke))
    try:
        return closed_loop.run(st, loop, substeps, t_end)
    finally:
        if hasattr(st, "close"):  # the extension stepper's threads
            st.close()


def settling_time(t: np.ndarray, y: np.ndarray, r: np.ndarray, t_step: float) -> float:
    """Time after ``t_step`` from which |y - r| <= BAND for good (NaN: never)."""
    out = np.nonzero(np.abs(y - r) > BAND)[0]
    if out.size == 0:
        return 0.0
    if out[-1] + 1 >= len(t):
        return math.nan
    return float(t[out[-1] + 1] - t_step)


def metrics(res: closed_loop.ClosedLoopRun, window_start: float, t_step: float | None) -> dict:
    """The numbers of one run: core settling and overshoot after a step at ``t_step``
    (None: not a step), and over the evaluated window (t >= window_start) the core error,
    the error band over the support and over the core, the position band's support and core
    widths."""
    sol = res.solution
    y = sol.state("position")
    lo, up = y[:, 0, 0], y[:, 0, 1]
    mid = sol.core_mid("position")
    r = res.setpoint
    w = sol.t >= window_start
    w[0] = False  # row 0: the initial state, no setpoint yet
    e_core = (r - mid)[w]
    width = (up - lo)[w]
    c_lo, c_up = y[:, -1, 0], y[:, -1, 1]
    c_width = (c_up - c_lo)[w]
    step = t_step is not None
    return {
        "settle_s": settling_time(sol.t[1:], mid[1:], r[1:], t_step) if step else math.nan,
        "overshoot_mm": 1e3 * float(np.max(mid[1:] - r[-1])) if step else math.nan,
        "core_err_rms_mm": 1e3 * float(np.sqrt(np.mean(e_core**2))),
        "core_err_max_mm": 1e3 * float(np.max(np.abs(e_core))),
        "err_band_lo_mm": 1e3 * float(np.min((r - up)[w])),
        "err_band_hi_mm": 1e3 * float(np.max((r - lo)[w])),
        "core_band_lo_mm": 1e3 * float(np.min((r - c_up)[w])),
        "core_band_hi_mm": 1e3 * float(np.max((r - c_lo)[w])),
        "width_max_mm": 1e3 * float(np.max(width)),
        "width_end_mm": 1e3 * float(width[-1]),
        "core_width_max_mm": 1e3 * float(np.max(c_width)),
        "core_width_end_mm": 1e3 * float(c_width[-1]),
        "v_width_end": float(sol.width("velocity")[-1]),
        "failure": "" if sol.failure is None else str(sol.failure),
    }


# ---------------------------------------------------------------------- tuning
def velocity_gains(path: str = "config/hdc.yaml") -> tuple[float, float]:
    """No-load speed per unit U (m/s), extending and retracting (docs/CONTROL.md): the
    orifice flows G sqrt(dp) |U| in and out, continuity A_A v, A_B v, and A_A pA = A_B pB."""
    from fuzzy_hdc_ros.models.hdc import HdcParams

    p = HdcParams(**read_params_file(path).params)
    phi, p0, pt = p.area_ratio, p.supply_pressure, p.tank_pressure
    pa_ext = (p0 + phi**2 * pt) / (1 + phi**3)
    pa_ret = (phi**2 * p0 + pt) / (1 + phi**3)
    g, a = p.valve_flow_gain, p.piston_area_a
    return g * math.sqrt(p0 - pa_ext) / a, g * math.sqrt(pa_ret - pt) / a


def first_order_step(t: np.ndarray, step: float, kp: float, kv: float, u_max: float = 1.0):
    """Travel of the first-order loop y' = kv sat(kp e): at kv u_max until |e| = u_max / kp,
    then e decays as exp(-kv kp t)."""
    knee = min(abs(step), u_max / kp)
    t_knee = (abs(step) - knee) / (kv * u_max)
    e = np.where(t < t_knee, abs(step) - kv * u_max * t, knee * np.exp(-kv * kp * (t - t_knee)))
    return math.copysign(1.0, step) * (abs(step) - e)


#: the P gains and extra delays of the oscillation table
OSC_GAINS = (120.0, 150.0, 175.0, 200.0, 250.0, 300.0)
OSC_DELAYS = (0, 1, 2)


def residual_oscillation(kp: float, delay_ticks: int = 0) -> float:
    """Peak to peak (m) of the core position over the last 0.2 s of a 0.8 s run after a
    20 mm step under P control at ``kp`` (K = 2): ~0 when the loop settles, the amplitude of
    the limit cycle when it does not."""
    res = run(FLOOR, "step:0.0,0.12,0.1", 0.8, 2, (kp, 0.0, 0.0), delay_ticks)
    return float(np.ptp(res.solution.core_mid("position")[-200:]))


def oscillation_markdown() -> str:
    """Residual oscillation (um) for OSC_GAINS x OSC_DELAYS."""
    rows = ["| extra delay | " + " | ".join(f"kp {k:g}" for k in OSC_GAINS) + " |",
            "|---|" + "---|" * len(OSC_GAINS)]  # fmt: skip
    for d in OSC_DELAYS:
        cells = [f"{1e6 * residual_oscillation(k, d):.3g}" for k in OSC_GAINS]
        rows.append(f"| {d} tick(s) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def period_markdown(rates: Sequence[float] = (1000.0, 500.0, 200.0, 100.0)) -> str:
    """Settling of the 50 mm step at other tick rates (control periods)."""
    cells = []
    for rate in rates:
        res = run(FLOOR, PROFILES["step"][0], 0.5, 3, rate_hz=rate)
        m = metrics(res, 0.4, T_STEP)
        cells.append(f"{_f(m['settle_s'])}")
    return "\n".join([
        "| control period | " + " | ".join(f"{1e3 / r:g} ms" for r in rates) + " |",
        "|---|" + "---|" * len(rates),
        "| 50 mm step: settle s | " + " | ".join(cells) + " |",
    ])  # fmt: skip


def tuning_table() -> list[dict]:
    """P, PI and PD candidates (rule floor, K = 3) on the step and the sine."""
    rows = []
    for label, gains in (
        ("P (default)", (KP, 0.0, 0.0)),
        ("P, kp 20", (20.0, 0.0, 0.0)),
        ("P, kp 80", (80.0, 0.0, 0.0)),
        ("PI, ki 200", (KP, 200.0, 0.0)),
        ("PI, ki 800", (KP, 800.0, 0.0)),
        ("PD, kd 0.2", (KP, 0.0, 0.2)),
    ):
        row = {"controller": label, "gains": gains}
        for name, (sp, t_end, w0) in PROFILES.items():
            t_step = T_STEP if name == "step" else None
            m = metrics(run(FLOOR, sp, t_end, 3, gains), w0, t_step)
            row[name] = m
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- output
def band_table(results: dict) -> str:
    """One row per (case, profile): the core's numbers, the error band over the support and
    over the core (over the evaluated window), the position band's widths."""
    cols = ("case", "setpoint", "settle s", "overshoot mm", "core err rms mm",
            "core err max mm", "error band: support mm", "error band: core mm",
            "position width max / end: support mm", "core mm",
            "velocity width end m/s")  # fmt: skip
    rows = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for (case, prof), m in results.items():
        if isinstance(m, str):
            rows.append(f"| {case} | {prof} | pending: {m} |" + " |" * (len(cols) - 3))
            continue
        rows.append(
            f"| {case} | {prof} | {_f(m['settle_s'])} | {_f(m['overshoot_mm'])} | "
            f"{_f(m['core_err_rms_mm'])} | {_f(m['core_err_max_mm'])} | "
            f"[{_f(m['err_band_lo_mm'])}, {_f(m['err_band_hi_mm'])}] | "
            f"[{_f(m['core_band_lo_mm'])}, {_f(m['core_band_hi_mm'])}] | "
            f"{_f(m['width_max_mm'])} / {_f(m['width_end_mm'])} | "
            f"{_f(m['core_width_max_mm'])} / {_f(m['core_width_end_mm'])} | "
            f"{_f(m['v_width_end'])} |"
        )
    return "\n".join(rows)


def enclosure(gh: closed_loop.ClosedLoopRun, ext: closed_loop.ClosedLoopRun) -> dict | None:
    """Whether the gH position band contains the extension band, tick by tick (the study
    uncertainty's :func:`~fuzzy_hdc_ros.offline.studies.uncertainty.gap` of the position
    state: the share of ticks with containment and the median width ratio gH / extension
    at the levels 0, 0.5 and 1). None when one run ended early (a divergence). The error
    band ``r - y`` is contained exactly when the position band is."""
    if gh.solution.x.shape != ext.solution.x.shape:
        return None
    return gap(gh.solution, ext.solution)["position"]


def enclosure_table(gaps: dict) -> str:
    cols = ("case", "setpoint", "contains ext: support", "level 0.5", "core",
            "width ratio gH / ext: support", "level 0.5", "core")  # fmt: skip
    rows = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for (case, prof), g in gaps.items():
        if g is None:
            rows.append(f"| {case} | {prof} | n/a: a run ended early |" + " |" * (len(cols) - 3))
            continue
        cells = [f"{100 * g[f'contain@{r}']:.3g} %" for r in ("0", "0.5", "1")]
        cells += [_f(g[f"ratio@{r}"]) for r in ("0", "0.5", "1")]
        rows.append(f"| {case} | {prof} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def tuning_markdown(rows: list[dict]) -> str:
    out = ["| controller | kp, ki, kd | step: settle s | step: overshoot mm | "
           "sine: core err rms mm | sine: core err max mm |",
           "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        s, n = r["step"], r["sine"]
        g = ", ".join(f"{v:g}" for v in r["gains"])
        out.append(
            f"| {r['controller']} | {g} | {_f(s['settle_s'])} | {_f(s['overshoot_mm'])} | "
            f"{_f(n['core_err_rms_mm'])} | {_f(n['core_err_max_mm'])} |"
        )
    return "\n".join(out)


def _f(v: float) -> str:
    if isinstance(v, str):
        return v
    if math.isnan(v):
        return "n/a"
    return f"{v:.3g}"


def plot_bands(
    runs: dict, names: Sequence[str], profile: str, path: Path, overlay: str | None = None
) -> Path:
    """Position band and error band over time, one row per case in ``names`` (those that
    ran); ``overlay``: a case whose support is drawn as lines on every other row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in names if (n, profile) in runs]
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.1 * len(names)), sharex=True,
                             squeeze=False)  # fmt: skip
    over = runs.get((overlay, profile)) if overlay else None
    for row, name in zip(axes, names, strict=True):
        res = runs[(name, profile)]
        sol = res.solution
        t, y, r = sol.t[1:], sol.state("position")[1:], res.setpoint[1:]
        ax, ae = row
        ax.fill_between(t, 1e3 * y[:, 0, 0], 1e3 * y[:, 0, 1], color="#9ecae1", label="support")
        ax.plot(t, 1e3 * sol.core_mid("position")[1:], color="#08519c", lw=1, label="core")
        ax.plot(t, 1e3 * r, "k--", lw=0.8, label="setpoint")
        ax.set_ylabel("y [mm]")
        ax.set_title(name, fontsize=9, loc="left")
        ae.fill_between(t, 1e3 * (r - y[:, 0, 1]), 1e3 * (r - y[:, 0, 0]), color="#fdae6b",
                        label="support")  # fmt: skip
        ae.plot(t, 1e3 * (r - sol.core_mid("position")[1:]), color="#a63603", lw=1, label="core")
        if over is not None and name != overlay and len(over.solution.t) == len(sol.t):
            yo = over.solution.state("position")[1:]
            for j, (a_, b_) in enumerate(((ax, 1.0), (ae, -1.0))):
                off = 0.0 if j == 0 else r
                lab = f"{overlay}: support" if j == 0 else None
                a_.plot(t, 1e3 * (off + b_ * yo[:, 0, 0]), "m", lw=0.6, label=lab)
                a_.plot(t, 1e3 * (off + b_ * yo[:, 0, 1]), "m", lw=0.6)
        ae.axhline(0, color="k", lw=0.5)
        ae.set_ylabel("e = r - y [mm]")
        ae.set_ylim(-25, 55)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    for a in axes.flat:
        a.tick_params(labelbottom=True)  # every panel its time ticks
    height = fig.get_size_inches()[1]
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.75 / height))
    legend = {}  # one legend above the panels, outside the data
    for a, what in ((axes[0, 0], "y"), (axes[0, 1], "e")):
        for h, label in zip(*a.get_legend_handles_labels(), strict=True):
            legend.setdefault(f"{what}: {label}", h)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=len(legend),
               bbox_to_anchor=(0.5, 1.0 - 0.72 / height), fontsize=7, frameon=False)  # fmt: skip
    fig.suptitle(f"closed loop, P kp = {KP:g}, 1 kHz, setpoint {PROFILES[profile][0]}",
                 y=1.0 - 0.05 / height, va="top")  # fmt: skip
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_step_responses(path: Path, gains: Sequence[float] = (20.0, 40.0, 80.0, 160.0)):
    """Core position and U of the 50 mm step for several P gains (rule floor, K = 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ay, au) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ay.axhspan(150 - 1e3 * BAND, 150 + 1e3 * BAND, color="0.9", zorder=0, label="2 % band")
    t = np.linspace(T_STEP, 0.4, 400)
    ay.plot(t, 100 + 1e3 * first_order_step(t - T_STEP, 0.05, KP, velocity_gains()[0]), "k:",
            lw=1, label=f"first-order prediction, kp = {KP:g}")  # fmt: skip
    for kp in gains:
        res = run(FLOOR, PROFILES["step"][0], 0.4, 3, (kp, 0.0, 0.0))
        t = res.solution.t[1:]
        ay.plot(t, 1e3 * res.solution.core_mid("position")[1:], lw=1, label=f"kp = {kp:g}")
        au.plot(t, res.u[1:], lw=1)
    ay.set_ylabel("core position [mm]")
    ay.legend(fontsize=8)
    au.set_ylabel("U")
    au.set_xlabel("t [s]")
    fig.suptitle("P control, 50 mm setpoint step at 0.05 s (1 kHz, rule floor)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", default="docs/figures", help="figure directory")
    ap.add_argument("--quick", action="store_true", help="the band study only")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if not a.quick:
        print("residual oscillation after a 20 mm step, um peak to peak (last 0.2 s of 0.8 s):")
        print(oscillation_markdown(), end="\n\n")
        print(tuning_markdown(tuning_table()), end="\n\n")
        print(period_markdown(), end="\n\n")
        print(f"wrote {plot_step_responses(out / 'control_step_response.png')}")
    runs: dict = {}
    results: dict = {}
    for case in CASES:
        why = case.missing()
        for prof, (sp, t_end, w0) in case.profiles.items():
            if why:
                results[(case.name, prof)] = why
                continue
            t0 = time.perf_counter()
            res = runs[(case.name, prof)] = run(case, sp, t_end)
            results[(case.name, prof)] = metrics(res, w0, T_STEP if prof == "step" else None)
            print(f"{case.name}, {prof}: {time.perf_counter() - t0:.1f} s wall", file=sys.stderr)
    crisp = [c.name for c in CASES if c.params_file != UNCERTAIN]
    uncertain = [c.name for c in CASES if c.params_file == UNCERTAIN]
    print(band_table({k: v for k, v in results.items() if k[0] in crisp}), end="\n\n")
    print(band_table({k: v for k, v in results.items() if k[0] in uncertain}), end="\n\n")
    gaps = {
        (c.name, prof): enclosure(runs[(c.name, prof)], runs[(EXTENSION.name, prof)])
        for c in CASES
        if c.params_file == UNCERTAIN and c is not EXTENSION
        for prof in c.profiles
        if (c.name, prof) in runs and (EXTENSION.name, prof) in runs
    }
    if gaps:
        print(enclosure_table(gaps))
    for prof in PROFILES:
        print(f"wrote {plot_bands(runs, crisp, prof, out / f'control_bands_{prof}.png')}")
        path = out / f"control_bands_uncertain_{prof}.png"
        if any((n, prof) in runs for n in uncertain):
            print(f"wrote {plot_bands(runs, uncertain, prof, path, EXTENSION.name)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
