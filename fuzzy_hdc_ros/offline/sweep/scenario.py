"""One scenario, run offline: a normalized scenario in, a result (summary row and sampled
support and core bounds) out. This is the function the Dask workers run."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

import fuzzy_hdc_ros
from fuzzy_hdc_ros.errors import FuzzyHdcError
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.solver import signals
from fuzzy_hdc_ros.solver.extension import ExtensionStepper
from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.integrate import Solution, Stepper, simulate

#: a scenario that raises one of these is a failed scenario (recorded, not retried);
#: anything else is an infrastructure error (Dask retries it, nothing is stored)
SCENARIO_ERRORS = (FuzzyHdcError, ValueError, ArithmeticError)
#: per-state summary metrics, as column prefixes (``max_width.position``)
STATE_METRICS = ("final_width", "max_width", "final_core")


class VersionMismatch(RuntimeError):
    """A worker runs another version of fuzzy_hdc_ros than the client (keys would lie)."""


def _group(scenario: Mapping[str, Any], group: str) -> dict[str, Any]:
    prefix = group + "."
    return {k[len(prefix) :]: v for k, v in scenario.items() if k.startswith(prefix)}


def make(
    scenario: Mapping[str, Any],
) -> tuple[Stepper | ExtensionStepper, list[signals.Signal], int]:
    """The stepper, input signals and sampling interval (steps) of a normalized scenario:
    the gH method's :class:`Stepper` or, for ``solution: extension``, the attainable set's
    :class:`ExtensionStepper` (both from :func:`make_stepper`)."""
    extension = scenario["solution"] == "extension"
    stepper = make_stepper(
        scenario["model"],
        scenario["K"],
        scenario.get("choice"),
        scenario["dt"],
        scenario["method"],
        _group(scenario, "params"),
        _group(scenario, "initial"),
        _group(scenario, "floors"),
        scenario.get("v_small"),
        scenario.get("fallback"),
        solution=scenario["solution"],
        **({"samples": scenario["samples"], "seed": scenario["seed"]} if extension else {}),
    )
    inputs = [signals.parse(scenario["input"])]
    if "disturbance" in scenario:
        inputs.append(signals.parse(scenario["disturbance"]))
    every = max(1, round(scenario["sample_period"] / stepper.dt))
    return stepper, inputs, every


def summary(sol: Solution) -> dict[str, Any]:
    """The row's metrics of a (possibly diverged) solution: support widths per state at the
    end and their maximum, the final core midpoint; divergence time (NaN when none)."""
    row: dict[str, Any] = {
        "divergence_time": math.nan if sol.failure is None else float(sol.failure.t),
        "t_final": float(sol.t[-1]),
        "fallbacks": int(sol.counts[:, 2].sum()),
    }
    with np.errstate(over="ignore", invalid="ignore"):  # a run near overflow: inf is the answer
        for name in sol.state_names:
            w = sol.width(name)
            row[f"final_width.{name}"] = float(w[-1])
            row[f"max_width.{name}"] = float(w.max())
            row[f"final_core.{name}"] = float(sol.core_mid(name)[-1])
    return row


def run(scenario: Mapping[str, Any], bands: bool = False) -> dict[str, Any]:
    """Run one scenario; a failure of the scenario itself is returned, not raised.

    Returns ``meta`` (status ``ok``, ``diverged`` or ``error``, the error text, the metrics,
    the wall time), ``t``, ``support`` and ``core`` (S, n, 2): the 0-level and core bounds at
    the samples; with ``bands`` also ``x`` (S, n, K, 2), every level.
    """
    t0 = time.perf_counter()
    names = list(registry.get(scenario["model"]).state_names)
    meta: dict[str, Any] = {"status": "ok", "error": "", "state_names": names}
    out: dict[str, Any] = {"meta": meta}
    stepper = None
    try:
        stepper, inputs, every = make(scenario)
        sol = simulate(stepper, scenario["t_end"], inputs, every)
    except SCENARIO_ERRORS as exc:
        meta |= {"status": "error", "error": _one_line(exc), "divergence_time": math.nan}
        sol = None
    finally:
        if isinstance(stepper, ExtensionStepper):
            stepper.close()  # its thread pool
    if sol is not None:
        meta |= summary(sol)
        if sol.failure is not None:
            meta |= {"status": "diverged", "error": _one_line(sol.failure)}
        out |= {
            "t": sol.t,
            "support": np.ascontiguousarray(sol.x[:, :, 0, :]),
            "core": np.ascontiguousarray(sol.x[:, :, -1, :]),
        }
        if bands:
            out["x"] = sol.x
    meta["wall_time_s"] = time.perf_counter() - t0
    return out


def run_task(scenario: Mapping[str, Any], bands: bool, version: str) -> dict[str, Any]:
    """:func:`run` on a worker, after checking that it runs the client's package version."""
    if fuzzy_hdc_ros.__version__ != version:
        raise VersionMismatch(
            f"worker has fuzzy_hdc_ros {fuzzy_hdc_ros.__version__}, the client {version}: "
            "install the same version on every worker"
        )
    return run(scenario, bands)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if isinstance(exc, FuzzyHdcError) else f"{type(exc).__name__}: {text}"
