"""``fuzzy-hdc simulate``: run a model offline and write CSV and/or an alpha-band plot."""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from fuzzy_hdc_ros.errors import InvalidInputError

DEFAULT_T_END = 20.0
DEFAULT_SAMPLE_PERIOD = 0.01
#: the most integration steps of one run (t_end / dt)
MAX_STEPS = 10**10
#: the most memory the samples of one run may take: the outputs need them all at once, and
#: writing a table or a bag holds a second copy
MAX_SAMPLE_BYTES = 512 << 20
#: a run estimated to take longer than this (s) is announced with its estimate
LONG_RUN_S = 30.0
#: runs of more steps are timed on a copy first, for the estimate
TIMED_ABOVE_STEPS = 1_000_000
#: steps of that timing run
TIMING_STEPS = 20_000
#: the most samples kept of a run without an output (its summary is the last one before the
#: end or a divergence)
SUMMARY_SAMPLES = 100_000
#: bytes per value in the CSV (17 significant digits, sign, exponent, comma)
CSV_BYTES_PER_VALUE = 24


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", help="dry_friction (default) or hdc")
    p.add_argument(
        "--params-file",
        metavar="FILE.yaml",
        help="a node params file (config/hdc.yaml, config/dry_friction.yaml): model, "
        "parameters, K, choice, dt, method, thresholds, initial state; the "
        "options given here override it",
    )
    p.add_argument(
        "--choice",
        help="choice function: hukuhara, core_growth, certain, floor, friction (or the "
        "paper's number 1..5); default: the model's (friction for dry_friction, floor for hdc)",
    )
    p.add_argument("-K", "--levels", type=int, help="alpha levels K >= 2 (11)")
    p.add_argument("--dt", type=float, help="integration step in s (model default)")
    p.add_argument("--t-end", type=float, default=DEFAULT_T_END, help="end time in s (20)")
    p.add_argument("--method", choices=["explicit", "semi-implicit"], help="integrator")
    p.add_argument(
        "--fallback",
        choices=["hukuhara", "g-difference"],
        help="when a chosen branch (ii) does not exist: branch (i) (the paper) or "
        "the g-difference (model default)",
    )
    p.add_argument(
        "--init",
        action="append",
        default=[],
        metavar="STATE=V|A,B,C,D",
        help="initial value: crisp V or trapezoid A,B,C,D (repeatable)",
    )
    p.add_argument(
        "--input",
        default="sin",
        metavar="PROFILE",
        help="u(t) or valve voltage U(t): sin, const:X, step:T,AFTER[,BEFORE], "
        "sine:AMP,FREQ[,OFFSET], square:AMP,FREQ[,OFFSET], "
        "chirp:AMP,F0,F1,T[,OFFSET] (default sin)",
    )
    p.add_argument(
        "--disturbance",
        default="const:0",
        metavar="PROFILE",
        help="external force F_d(t) in N (hdc only; default const:0)",
    )
    p.add_argument("--eps", type=float, help="fuzzy signum eps > 0 (model default)")
    p.add_argument("--delta", type=float, help="fuzzy signum delta in [0, 1]")
    p.add_argument(
        "--crisp-friction",
        action="store_true",
        help="eps = 0: the crisp sign of equation (1) (the paper's conclusions)",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="any model parameter (repeatable); a physical one may be fuzzy: "
        "NAME=A,B,C (triangle) or NAME=A,B,C,D (trapezoid), e.g. viscous_friction=140,175,175,210",
    )
    p.add_argument(
        "--solution",
        choices=["gh", "extension"],
        help="gh: the fuzzy Euler method with the choice rule (default); extension: the "
        "attainable set, the envelope of crisp trajectories over each alpha-cut (sampled)",
    )
    p.add_argument(
        "--samples",
        type=int,
        metavar="N",
        help="extension: Sobol samples per level besides the box vertices and edge points (0)",
    )
    p.add_argument(
        "--edge-points",
        type=int,
        metavar="E",
        help="extension: points on every edge of each level's cut box along an uncertain "
        "parameter, the other coordinates at a vertex: 0, 1, 3, 7 or 15 (1)",
    )
    p.add_argument(
        "--refine",
        type=int,
        metavar="R",
        default=2,
        help="extension: rounds of local refinement around the samples that hold a bound, "
        "each re-run from the start (2; 0: none)",
    )
    p.add_argument(
        "--extension-dt",
        type=float,
        metavar="S",
        help="extension: the samples' step in s (the model's: 1e-4 for the cylinder)",
    )
    p.add_argument("--seed", type=int, help="extension: seed of the Sobol set (0)")
    p.add_argument(
        "--overlay-extension",
        action="store_true",
        help="--plot: also run the extension method (same model, parameters, inputs) and draw "
        "its attainable set over the gH bands",
    )
    p.add_argument(
        "--threads", type=int, help="extension: blocks of samples run in parallel (one per core)"
    )
    p.add_argument(
        "--floor",
        action="append",
        default=[],
        metavar="STATE=WIDTH",
        help="uncertainty floor of rules floor/friction, in the state's unit",
    )
    p.add_argument("--v-small", type=float, help="rule friction: small-velocity threshold m/s")
    p.add_argument(
        "--sample-period",
        type=float,
        default=DEFAULT_SAMPLE_PERIOD,
        help="output interval in s, rounded to whole steps (0.01)",
    )
    p.add_argument("-o", "--output", help="write the table (.csv) or a bag (.mcap)")
    p.add_argument("--plot", help="write the alpha-band plot (.png)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    from fuzzy_hdc_ros.cli import simulate_control

    simulate_control.add_arguments(p)


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name or not value:
            raise InvalidInputError(f"{what} must look like NAME=VALUE, got {item!r}")
        out[name.strip()] = value.strip()
    return out


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InvalidInputError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise InvalidInputError(f"{what} must be finite, got {text!r}")
    return v


def _check_numbers(args: argparse.Namespace) -> None:
    """Every number option finite, K within [2, MAX_ALPHA_LEVELS]: one-line errors."""
    from fuzzy_hdc_ros.device.spec import MAX_ALPHA_LEVELS

    for name in ("dt", "t_end", "sample_period", "eps", "delta", "v_small", "extension_dt"):
        v = getattr(args, name, None)
        if v is not None and not math.isfinite(v):
            raise InvalidInputError(f"--{name.replace('_', '-')} must be finite, got {v}")
    if args.refine < 0:
        raise InvalidInputError(f"--refine must be >= 0, got {args.refine}")
    if args.levels is not None and args.levels > MAX_ALPHA_LEVELS:
        raise InvalidInputError(
            f"alpha levels K must be <= {MAX_ALPHA_LEVELS} (as the node), got {args.levels}"
        )


def _initial(text: str, name: str) -> tuple[float, float, float, float]:
    from fuzzy_hdc_ros.fuzzy.number import as_trapezoid

    return as_trapezoid(text, f"initial {name}")


def _fuzzy(text: str, name: str) -> float | tuple[float, float, float, float]:
    """A model parameter: a number, or a triangle/trapezoid ``A,B,C[,D]``."""
    from fuzzy_hdc_ros.fuzzy.number import as_trapezoid

    abcd = as_trapezoid(text, name)
    return abcd[0] if abcd[0] == abcd[3] else abcd


def _first(*values):
    """The first value that is not None (command line, then params file, then default)."""
    return next((v for v in values if v is not None), None)


def _params_file(path: str):
    """A node params file, split; node-only keys (rate_hz, publish_every, ...) are ignored."""
    from fuzzy_hdc_ros.device.params_file import read_params_file
    from fuzzy_hdc_ros.device.spec import all_specs
    from fuzzy_hdc_ros.models import registry

    node_keys = {s.name for m in registry.names() for s in all_specs(registry.get(m))}
    return read_params_file(path, extra_keys=node_keys)


def build(args: argparse.Namespace):
    """Stepper and input signals from the parsed options (validation included)."""
    from fuzzy_hdc_ros.models import registry
    from fuzzy_hdc_ros.solver import signals
    from fuzzy_hdc_ros.solver.factory import make_stepper

    base = _params_file(args.params_file) if args.params_file else None
    model = registry.get(args.model or (base.model if base else "dry_friction"))
    if base is not None and base.model != model.name:
        raise InvalidInputError(f"--model {model.name} contradicts {args.params_file}")
    other = base.other if base else {}
    params = dict(base.params) if base else {}
    params |= {k: _fuzzy(v, k) for k, v in _pairs(args.param, "--param").items()}
    if args.eps is not None:
        if not (math.isfinite(args.eps) and args.eps > 0):
            raise InvalidInputError(f"eps must be > 0, got {args.eps} (use --crisp-friction)")
        params["eps"] = args.eps
    if args.crisp_friction:
        params["eps"] = 0.0
    if args.delta is not None:
        params["delta"] = args.delta
    init = dict(base.initial) if base else {}
    init |= {k: _initial(v, k) for k, v in _pairs(args.init, "--init").items()}
    floors = base.floors() if base else {}
    floors |= {k: _number(v, f"floor {k}") for k, v in _pairs(args.floor, "--floor").items()}
    stepper = make_stepper(
        model,
        _first(args.levels, other.get("alpha_levels"), 11),
        _first(args.choice, other.get("choice")),
        _first(args.dt, other.get("dt")),
        _first(args.method, other.get("method")),
        params,
        init,
        floors,
        _first(args.v_small, other.get("small_velocity")),
        args.fallback,
        solution=_first(args.solution, other.get("solution"), "gh"),
        samples=_first(args.samples, other.get("extension_samples"), 0),
        seed=_first(args.seed, other.get("extension_seed"), 0),
        threads=args.threads,
        extension_dt=_first(args.extension_dt, other.get("extension_dt")),
        edge_points=_first(args.edge_points, other.get("extension_edge_points"), 1),
        track=args.refine > 0 and not args.controller,
    )
    inputs = [signals.parse(args.input)]
    if len(model.inputs) > 1:
        inputs.append(signals.parse(args.disturbance))
    return stepper, inputs


@dataclass(frozen=True)
class Plan:
    """The size of a run, known before anything is allocated."""

    steps: int
    every: int  # steps per sample
    samples: int
    sample_bytes: int  # the samples in memory
    file_bytes: int  # the table or bag written (estimate)


def plan(args: argparse.Namespace, stepper, outputs: bool) -> Plan:
    """Steps, sampling and sizes of the run ``args`` asks for; InvalidInputError when the
    steps exceed MAX_STEPS or the samples MAX_SAMPLE_BYTES, with the sizes and a way out.
    Without an output the sampling is coarsened to at most SUMMARY_SAMPLES samples (the
    summary is the last one)."""
    dt = stepper.dt
    t_end = float(args.t_end)
    if not (math.isfinite(t_end) and t_end >= 0):
        raise InvalidInputError(f"end time must be finite and >= 0, got {t_end}")
    steps = t_end / dt
    if steps > MAX_STEPS:
        raise InvalidInputError(
            f"--t-end {t_end:g} s at --dt {dt:g} s is {steps:.3g} steps: more than "
            f"{MAX_STEPS:.0e}; raise --dt or lower --t-end"
        )
    steps = round(steps)
    every = max(1, round(args.sample_period / dt))
    if not outputs and steps // every > SUMMARY_SAMPLES:
        every *= math.ceil(steps / every / SUMMARY_SAMPLES)
    samples = steps // every + 1
    n, k = stepper.x.shape[0], stepper.x.shape[1]
    per_sample = n * k * 2 * 8 + n  # bounds (float64) and branches (int8)
    size = samples * per_sample
    file_bytes = samples * (1 + 2 * n * k) * CSV_BYTES_PER_VALUE
    if size > MAX_SAMPLE_BYTES:
        least = every * dt * size / MAX_SAMPLE_BYTES
        raise InvalidInputError(
            f"{samples:,} samples of {per_sample} bytes ({_size(size)}) would be held in "
            f"memory: more than {_size(MAX_SAMPLE_BYTES)}; raise --sample-period to at "
            f"least {least:.3g} s or lower --t-end"
        )
    return Plan(steps, every, samples, size, file_bytes)


def _size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}" if unit != "bytes" else f"{int(n)} bytes"
        n /= 1024
    return f"{n:.3g} TiB"


def check_space(path: str | None, need: int) -> None:
    """InvalidInputError when the file ``path`` would not fit in its file system's free space."""
    if not path:
        return
    parent = Path(path).resolve().parent
    free = shutil.disk_usage(parent if parent.exists() else Path.cwd()).free
    if need > free:
        raise InvalidInputError(
            f"{path} would take about {_size(need)}; {parent} has {_size(free)} free"
        )


def estimate_seconds(args: argparse.Namespace, steps: int) -> float | None:
    """Seconds the run would take, timed on a copy for runs of more than TIMED_ABOVE_STEPS
    steps (None below). The copy's first call may load or compile the kernels: timed twice."""
    if steps <= TIMED_ABOVE_STEPS:
        return None
    from fuzzy_hdc_ros.solver.integrate import simulate

    copy, inputs = build(args)
    n = min(TIMING_STEPS, steps)
    took = math.inf
    for _ in range(2):
        t0 = time.perf_counter()
        simulate(copy, copy.t + n * copy.dt, inputs, n)
        took = time.perf_counter() - t0
    return took / n * steps


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def warn_if_long(args: argparse.Namespace, steps: int) -> None:
    """A line on stderr (above the progress bar) when the run will take long."""
    est = estimate_seconds(args, steps)
    if est is not None and est > LONG_RUN_S:
        print(
            f"fuzzy-hdc simulate: {steps:.3g} steps: this run takes about {_duration(est)} "
            f"({est / steps * 1e6:.2g} us per step, timed); Ctrl-C stops it",
            file=sys.stderr,
            flush=True,
        )


def run(args: argparse.Namespace) -> int:
    from fuzzy_hdc_ros.offline.output import plot_solution, write_csv
    from fuzzy_hdc_ros.solver.extension import ExtensionStepper

    _check_numbers(args)
    if not (math.isfinite(args.sample_period) and args.sample_period > 0):
        raise InvalidInputError(f"--sample-period must be > 0, got {args.sample_period}")
    if args.output and not args.output.endswith((".csv", ".mcap")):
        raise InvalidInputError(f"output must end in .csv or .mcap, got {args.output!r}")
    from fuzzy_hdc_ros.bag.layout import looks_like_bag

    if looks_like_bag(args.input):  # FILE.mcap or a bag directory
        return _resimulate(args)
    stepper, inputs = build(args)
    size = plan(args, stepper, outputs=bool(args.output or args.plot))
    is_csv = str(args.output).endswith(".csv")
    check_space(args.output, size.file_bytes if is_csv else size.sample_bytes)
    warn_if_long(args, size.steps)
    if args.controller:  # the closed loop (docs/CONTROL.md)
        from fuzzy_hdc_ros.cli.simulate_control import run_closed_loop

        loop, inputs = run_closed_loop(args, stepper, inputs)
        sol = loop.solution
    else:
        sol = run_solution(args, stepper, inputs, size.every)
    if args.output and args.output.endswith(".mcap"):
        from fuzzy_hdc_ros.offline.output import write_bag

        write_bag(sol, inputs, args.output)
    elif args.output:
        write_csv(sol, args.output)
    if args.plot:
        how = (
            f"extension, {stepper.design.size} samples"
            if isinstance(stepper, ExtensionStepper)
            else f"rule {stepper.rule.name}"
        )
        title = f"{stepper.model.name}, {how}, K={stepper.x.shape[1]}"
        over, labels = None, ("", "extension")
        if args.overlay_extension and not isinstance(stepper, ExtensionStepper):
            args.solution = "extension"
            ext, _ = build(args)
            over = run_solution(args, ext, inputs, size.every)
            labels = (f"gH {stepper.rule.name}", f"extension ({ext.design.size} samples)")
        plot_solution(sol, args.plot, f"{title}, dt={stepper.dt:g} s", inputs, over, labels)
    if not args.quiet:
        ext = isinstance(stepper, ExtensionStepper)
        share = stepper.error_share() if ext else None
        for i, name in enumerate(sol.state_names):
            w = sol.width(name)[-1]
            c = sol.core_mid(name)[-1]
            line = f"{name}: core midpoint {c:.6g}, support width {w:.6g} at t={sol.t[-1]:g} s"
            if ext:
                line += (
                    f"; error estimate {stepper.error_max[i]:.3g} "
                    f"({100 * share[i]:.2g} % of the largest support width)"
                )
            print(line)
        if ext:
            print(f"attainable set: {describe_design(stepper)}")
    if sol.failure is not None:
        raise sol.failure
    for target in (args.output, args.plot):
        if target:
            print(f"wrote {target}", file=sys.stderr)
    return 0


def run_solution(args: argparse.Namespace, stepper, inputs, every: int):
    """simulate(), then for the attainable set ``--refine`` rounds of local refinement (the
    error estimate is then the growth of the last round)."""
    from fuzzy_hdc_ros.solver.extension import ExtensionStepper
    from fuzzy_hdc_ros.solver.integrate import simulate

    sol = simulate(stepper, args.t_end, inputs, every, progress=not args.quiet)
    if isinstance(stepper, ExtensionStepper) and stepper.track and sol.failure is None:
        stepper.refine(inputs, every, sol.x, rounds=args.refine)
    return sol


def describe_design(stepper) -> str:
    """What the attainable set was computed from, and what its error estimate means."""
    import numpy as np

    from fuzzy_hdc_ros.solver import sampling

    d = stepper.design
    kinds = ", ".join(f"{d.count(k)} {name}" for k, name in enumerate(sampling.KINDS) if d.count(k))
    return (
        f"{d.size} crisp trajectories ({kinds}), step {stepper.dt:g} s; error estimate: how "
        f"far the envelope reaches beyond that of its half design ({np.count_nonzero(d.tier == 0)}"
        " samples: vertices, every other edge point and refinement round)"
    )


def _resimulate(args: argparse.Namespace) -> int:
    """``--input BAG`` (FILE.mcap or a bag directory): the node's recorded ticks again,
    compared with its bounds."""
    from fuzzy_hdc_ros.offline.output import plot_solution, write_csv
    from fuzzy_hdc_ros.offline.resimulate import as_solution, resimulate

    res = resimulate(args.input)
    sol = as_solution(res)
    if args.output:
        if not args.output.endswith(".csv"):
            raise InvalidInputError("with --input FILE.mcap the output must be a .csv")
        write_csv(sol, args.output)
    if args.plot:
        plot_solution(sol, args.plot, title=f"{res.model}: re-simulated {args.input}")
    print(
        f"re-simulated {res.ticks} ticks of {args.input}: {res.compared} recorded bounds "
        f"messages, max |difference| = {res.max_abs_diff:.3g}"
        + "".join(f"; then, as the node: {e}, held until the next reset" for e in res.faults)
    )
    return 0
