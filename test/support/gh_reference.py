"""Frozen results of the gH (fuzzy Euler) solution, for the bit-identity test of the kernel.

Every case runs through the public API only (``make_stepper``, ``Stepper``, ``simulate``,
``advance``, ``advance_held``, ``Device.tick``), so the same cases replay on any version of
the kernel. The arrays in ``test/support/data/gh_reference.npz`` were written by the kernel
of the commit named in the file (``meta``; it was ``test/gh_reference.py`` then) with::

    .venv/bin/python test/support/gh_reference.py --write

and ``test/unit/test_gh_reference.py`` replays every case against them (bit for bit). The cases:
both packaged models and two linear test models (``linear_models.py``), every built-in
rule, a user rule (a first-class call), both methods and fallbacks, fuzzy parameters,
valve dynamics and leakage, end stops, divergence, random fuzzy initial states and
parameters (drawn once by a seeded generator; the drawn specs are stored with the results),
and node runs of the shipped params files through the device's tick path (every emitted
state message's bytes).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numba import njit

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from linear_models import DECAY, OSCILLATOR  # noqa: E402

from fuzzy_hdc_ros.device.device import Device  # noqa: E402
from fuzzy_hdc_ros.device.params_file import flatten  # noqa: E402
from fuzzy_hdc_ros.interface import topics  # noqa: E402
from fuzzy_hdc_ros.models import registry  # noqa: E402
from fuzzy_hdc_ros.solver import choice  # noqa: E402
from fuzzy_hdc_ros.solver.factory import make_stepper  # noqa: E402
from fuzzy_hdc_ros.solver.integrate import Stepper, initial_state, simulate  # noqa: E402
from fuzzy_hdc_ros.solver.signals import parse  # noqa: E402
from fuzzy_hdc_ros.solver.signatures import CHOOSE  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "gh_reference.npz"
RULES = ("hukuhara", "core_growth", "certain", "floor", "friction", "linear_width")
METHODS = ("explicit", "semi-implicit")
FALLBACKS = ("hukuhara", "g-difference")
LINEAR = {"decay": DECAY, "oscillator": OSCILLATOR}


@njit(CHOOSE, cache=True)
def alternate(i, x, g, ii_exists, t, cparams):
    """A user rule (its own kernel copy calls it; once a first-class function argument of
    the one kernel, at the commit of the reference): branch (ii) on odd
    steps of the core midpoint's sign, (i) otherwise."""
    kc = x.shape[1] - 1
    return 1 if ii_exists and (x[i, kc, 0] + x[i, kc, 1] > 0.0) == (i % 2 == 0) else 0


USER_RULE = choice.ChoiceRule("gh_reference_alternate", alternate, "test")


@contextlib.contextmanager
def _user_rule() -> Iterator[None]:
    """The user rule registered while a stepper is made (it is no rule of the package's:
    other tests of the same process list the registered rules)."""
    choice.register(USER_RULE)
    try:
        yield
    finally:
        choice.unregister(USER_RULE.name)


def _fixed_cases() -> list[dict[str, Any]]:
    cases: list[dict[str, Any]] = []
    # dry friction: every rule, method and fallback, crisp and fuzzy parameters
    for rule in (*RULES, USER_RULE.name):
        for method in METHODS:
            for fallback in FALLBACKS:
                for fuzzy in (False, True):
                    params = {"a": [0.8, 0.9, 1.1, 1.3], "mu": [0.3, 0.4, 0.5]} if fuzzy else {}
                    cases.append(
                        dict(kind="simulate", model="dry_friction", k=11 if fuzzy else 5,
                             rule=rule, method=method, fallback=fallback, dt=1e-3,
                             params=params, initial={"velocity": [0.9, 1.0, 1.0, 1.1]},
                             signals=["sin"], t_end=6.0, sample_every=300)
                    )  # fmt: skip
    cases.append(
        dict(kind="simulate", model="dry_friction", k=11, rule="friction", method="explicit",
             fallback=None, dt=1e-4, params={"eps": 0.0, "disturbance_spread": [-0.1, 0, 0.2]},
             initial={}, signals=["square:0.5,0.5"], t_end=3.0, sample_every=500)
    )  # fmt: skip
    # the cylinder: every rule and method, both fallbacks, a command crossing zero
    for rule in (*RULES, USER_RULE.name):
        for method in METHODS:
            for fallback in FALLBACKS:
                cases.append(
                    dict(kind="simulate", model="hdc", k=5, rule=rule, method=method,
                         fallback=fallback, dt=1e-5, params={}, initial={},
                         signals=["sine:0.6,20,0.05", "const:50"], t_end=0.03,
                         sample_every=250)
                )  # fmt: skip
    uncertain = {
        "viscous_friction": [117.6, 142.4, 218.2, 276.8],
        "coulomb_friction": [90.0, 108.0, 132.0, 150.0],
        "stiction_friction": [48.75, 58.5, 71.5, 81.25],
        "bulk_modulus": [0.8e9, 0.95e9, 1.05e9, 1.2e9],
        "disturbance_spread": [-400.0, -150.0, 150.0, 400.0],
    }
    leaky = {"valve_leakage": 4e-13, "piston_leakage": [1e-14, 2e-14, 3e-14]}
    exact_sqrt = {"sqrt_regularization": 0.0, "area_ratio": [1.8, 1.9, 2.0]}
    variants = [
        ("floor", "semi-implicit", uncertain, {}),
        ("linear_width", "semi-implicit", uncertain, {}),
        ("friction", "explicit", uncertain, {}),
        ("floor", "semi-implicit", {"valve_order": 1.0}, {}),
        ("floor", "semi-implicit", {"valve_order": 2.0, "valve_damping": 0.3}, {}),
        ("floor", "semi-implicit", {"valve_order": 2.0, "valve_damping": 1.5}, {}),
        ("floor", "semi-implicit", leaky, {}),
        ("floor", "semi-implicit", exact_sqrt, {}),
        ("certain", "semi-implicit", {"mass": [18.0, 20.0, 23.0]}, {"position": 0.196}),
        ("floor", "explicit", {}, {"position": 0.004, "velocity": -0.2}),
    ]
    for rule, method, params, initial in variants:
        cases.append(
            dict(kind="simulate", model="hdc", k=11, rule=rule, method=method, fallback=None,
                 dt=1e-5, params=params, initial=initial,
                 signals=["square:0.9,15", "sine:300,7"], t_end=0.12, sample_every=1000)
        )  # fmt: skip
    # node ticks: inputs held per call, changing between calls (advance_held)
    nan = float("nan")  # a non-finite command: the step diverges, the state is held
    for model, rule, dt, params, values in (
        ("hdc", "floor", 1e-5, {}, [[0.3, 0.0], [-0.5, 120.0], [0.004, -30.0], [1.0, 0.0]]),
        ("hdc", "linear_width", 1e-5, {}, [[0.2, 0.0], [-0.2, 0.0]]),
        ("hdc", "floor", 1e-5, {"valve_order": 2.0}, [[0.3, 0.0], [nan, 0.0], [0.5, nan]]),
        ("dry_friction", "friction", 1e-4, {}, [[0.3], [-0.2], [0.0]]),
        ("dry_friction", "floor", 1e-4, {}, [[0.3], [nan], [-0.2]]),
    ):
        cases.append(
            dict(kind="held", model=model, k=11, rule=rule, method=None, fallback=None, dt=dt,
                 params=params, initial={}, substeps=100, values=values, ticks=40)
        )  # fmt: skip
    # linear test models (not registered: built with Stepper directly)
    for name, params, rule, method, dt in (
        ("decay", {"k": [0.5, 1.0, 2.0]}, "floor", "explicit", 1e-2),
        ("oscillator", {"w2": [3.0, 4.0, 5.0]}, "certain", "semi-implicit", 1e-2),
        ("oscillator", {"w2": [3.0, 4.0, 5.0]}, "hukuhara", "explicit", 1e-2),
        ("decay", {"k": [90.0, 100.0, 110.0]}, "hukuhara", "explicit", 0.1),  # diverges
    ):
        cases.append(
            dict(kind="linear", model=name, k=7, rule=rule, method=method, fallback=None, dt=dt,
                 params=params, initial={"position": [0.8, 0.9, 1.1, 1.2]}, signals=["sin"],
                 t_end=40.0, sample_every=50)
        )  # fmt: skip
    # divergence of a packaged model: the cylinder far beyond its stability limit
    cases.append(
        dict(kind="simulate", model="hdc", k=3, rule="floor", method="explicit", fallback=None,
             dt=2e-3, params={}, initial={}, signals=["const:0.8", "const:0"], t_end=2.0,
             sample_every=1)
    )  # fmt: skip
    return cases


def _trapezoid(rng: np.random.Generator, mid: float, spread: float) -> list[float]:
    w = np.sort(rng.uniform(0.0, spread, 2))
    return [mid - w[1], mid - w[0], mid + w[0] * rng.uniform(0, 1), mid + w[1]]


def _random_cases(seed: int = 20261224) -> list[dict[str, Any]]:
    """Random fuzzy initial states and parameters, random rules, methods, fallbacks."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(24):
        k = int(rng.choice([2, 3, 6, 11]))
        params = {
            "a": _trapezoid(rng, rng.uniform(0.3, 2.0), 0.2),
            "mu": _trapezoid(rng, rng.uniform(0.3, 0.8), 0.2),
            "eps": float(rng.choice([0.0, 1e-4, 0.05])),
            "delta": float(rng.uniform(0, 1)),
        }
        initial = {
            "position": _trapezoid(rng, rng.uniform(-1, 1), 0.3),
            "velocity": _trapezoid(rng, rng.uniform(-1, 1), 0.3),
        }
        cases.append(
            dict(kind="simulate", model="dry_friction", k=k, rule=str(rng.choice(RULES)),
                 method=str(rng.choice(METHODS)), fallback=str(rng.choice(FALLBACKS)),
                 dt=float(rng.choice([1e-3, 1e-2])), params=params, initial=initial,
                 floors={"position": float(rng.uniform(0, 0.3)),
                         "velocity": float(rng.uniform(0, 0.3))},
                 v_small=float(rng.uniform(0, 0.2)),
                 signals=[str(rng.choice(["sin", "sine:0.5,0.3", "step:1,0.4"]))], t_end=4.0,
                 sample_every=50)
        )  # fmt: skip
    for _ in range(24):
        k = int(rng.choice([2, 3, 6, 11]))
        pa, pb = rng.uniform(0.5e6, 8e6, 2)
        params = {
            "viscous_friction": _trapezoid(rng, rng.uniform(100, 250), 50),
            "coulomb_friction": _trapezoid(rng, rng.uniform(60, 150), 30),
            "bulk_modulus": _trapezoid(rng, rng.uniform(0.8e9, 1.3e9), 1e8),
            "valve_flow_gain": _trapezoid(rng, rng.uniform(1.5e-7, 2e-7), 1e-8),
            "disturbance_spread": _trapezoid(rng, 0.0, float(rng.uniform(0, 300))),
            "valve_order": float(rng.choice([0.0, 1.0, 2.0])),
            "eps": float(rng.choice([0.0, 1e-3])),
            "valve_eps": float(rng.choice([0.0, 0.01, 0.3])),
        }
        initial = {
            "position": _trapezoid(rng, rng.uniform(0.02, 0.18), 0.01),
            "velocity": _trapezoid(rng, rng.uniform(-0.1, 0.1), 0.02),
            "pressure_a": _trapezoid(rng, pa, 2e5),
            "pressure_b": _trapezoid(rng, pb, 2e5),
        }
        cases.append(
            dict(kind="simulate", model="hdc", k=k, rule=str(rng.choice(RULES)),
                 method=str(rng.choice(METHODS)), fallback=str(rng.choice(FALLBACKS)),
                 dt=1e-5, params=params, initial=initial,
                 signals=[f"sine:{rng.uniform(0.05, 1):.3f},{rng.uniform(1, 40):.2f}",
                          f"const:{rng.uniform(-200, 200):.1f}"],
                 t_end=0.02, sample_every=200)
        )  # fmt: skip
    return cases


#: the node runs of the shipped params files: (file, overrides, ticks, command profile)
DEVICE_RUNS = (
    ("config/hdc.yaml", {}, 150, "sine:0.5,5"),
    ("config/hdc_uncertain.yaml", {"solution": "gh"}, 100, "square:0.4,4"),
    ("config/hdc.yaml", {"choice": "linear_width", "alpha_levels": 6}, 100, "sine:0.8,3,0.1"),
    ("config/dry_friction.yaml", {}, 100, "sin"),
)


def _stepper(case: dict[str, Any]) -> Stepper:
    with _user_rule():
        return _make(case)


def _make(case: dict[str, Any]) -> Stepper:
    if case["kind"] == "linear":
        model = LINEAR[case["model"]]
        p = model.make_params(case["params"])
        x0 = initial_state(model, case["k"], case["initial"])
        return Stepper(model, p, x0, case["dt"], choice.get(case["rule"]),
                       choice.pack_params(model.state_names), case["method"])  # fmt: skip
    return make_stepper(
        case["model"], case["k"], case["rule"], case["dt"], case["method"],
        params=case["params"], initial=case["initial"], floors=case.get("floors"),
        v_small=case.get("v_small"), fallback=case["fallback"],
    )  # fmt: skip


def _failure(err: Any) -> list[Any]:
    return [] if err is None else [float(err.t), str(err.state)]


def run_case(case: dict[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of one case (``failure`` as JSON text)."""
    st = _stepper(case)
    if case["kind"] == "held":
        xs, failures = [], []
        values = case["values"]
        for i in range(case["ticks"]):
            err = st.advance_held(case["substeps"], values[i % len(values)])
            xs.append(st.x.copy())
            failures.append(_failure(err))
        out = {"x": np.array(xs), "failure": np.array(json.dumps(failures))}
    else:
        sol = simulate(st, case["t_end"], [parse(s) for s in case["signals"]],
                       case["sample_every"])  # fmt: skip
        out = {
            "x": sol.x,
            "t": sol.t,
            "branches": sol.branches,
            "failure": np.array(json.dumps(_failure(sol.failure))),
        }
    out.update(counts=st.counts, cparams=st.cparams, aux=st.aux, step=np.array(st.step_index))
    return out


class _Sink:
    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.index: list[tuple[int, int]] = []

    def __call__(self, t_ns: int, names: Any, msgs: list[bytes]) -> None:
        for name, data in zip(names, msgs, strict=True):
            if name != topics.MODEL_CONFIG:  # JSON with the package version: not the kernel's
                self.parts.append(bytes(data))
                self.index.append((len(data), t_ns))


def run_device(path: str, overrides: dict[str, Any], ticks: int, profile: str) -> dict:
    """A device from a shipped params file ticked ``ticks`` times by a fake clock at its
    rate, the valve voltage commanded from ``profile`` every tick: every emitted message."""
    doc = yaml.safe_load((ROOT / path).read_text())
    values = flatten(next(iter(doc.values()))["ros__parameters"])
    values.update(overrides, command_timeout=0.0)
    t = [1_000_000_000_000]
    dev = Device(registry.get(values["model"]), values, clock=lambda: t[0], steady=lambda: t[0])
    period = round(dev.cfg.period * 1e9)
    sink = _Sink()
    dev.start(sink)
    u = parse(profile)
    dev.tick(t[0])
    for i in range(ticks):
        dev.command(topics.VALVE_VOLTAGE, u(i * period * 1e-9), t[0])
        t[0] += period
        assert dev.tick(t[0]) == 1, dev.fault
    return {
        "bytes": np.frombuffer(b"".join(sink.parts), dtype=np.uint8),
        "index": np.array(sink.index, dtype=np.int64),
        "x": dev.stepper.x.copy(),
        "counts": dev.stepper.counts.copy(),
    }


def cases() -> list[dict[str, Any]]:
    return _fixed_cases() + _random_cases()


def compute(specs: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    for i, case in enumerate(specs):
        for key, value in run_case(case).items():
            arrays[f"case{i}/{key}"] = value
    for i, run in enumerate(DEVICE_RUNS):
        for key, value in run_device(*run).items():
            arrays[f"device{i}/{key}"] = value
    return arrays


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"write {DATA.name}")
    args = parser.parse_args()
    specs = cases()
    arrays = compute(specs)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True, check=False).stdout.strip()  # fmt: skip
    command = "python test/support/gh_reference.py --write"
    meta = {"commit": commit, "command": command, "cases": specs}
    if args.write:
        DATA.parent.mkdir(exist_ok=True)
        text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        np.savez_compressed(DATA, meta=text, **arrays)
        print(f"wrote {DATA} ({DATA.stat().st_size} bytes, {len(specs)} cases)")
    else:
        print(f"{len(specs)} cases, {len(arrays)} arrays (use --write to store them)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
