"""One place that turns names and numbers into a ready Stepper (CLI, figures, node)."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.levels import check_levels
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver.integrate import Initial, Stepper, initial_state

if TYPE_CHECKING:  # the extension engine imports only when a solution needs it
    from fuzzy_hdc_ros.solver.extension import ExtensionStepper

#: the two kinds of solution: the fuzzy Euler (gH) method, the sampled attainable set
SOLUTIONS = ("gh", "extension")
#: the extension method's Sobol samples per level and scrambling seed unless given (the
#: vertices and edge points carry the design: docs/UNCERTAINTY.md)
DEFAULT_SAMPLES, DEFAULT_SEED = 0, 0


def default_initial(model: ModelSpec, params: Any) -> dict[str, Initial]:
    """The model module's ``default_initial(params)``: state name -> crisp value."""
    module = importlib.import_module(registry.MODULES[model.name])
    return dict(module.default_initial(params))


def make_stepper(
    model: str | ModelSpec = "dry_friction",
    k: int = 11,
    choice: str | None = None,
    dt: float | None = None,
    method: str | None = None,
    params: Mapping[str, object] | None = None,
    initial: Mapping[str, Initial] | None = None,
    floors: Mapping[str, float] | None = None,
    v_small: float | None = None,
    fallback: str | None = None,
    solution: str = "gh",
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    threads: int | None = None,
    extension_dt: float | None = None,
    edge_points: int = 1,
    track: bool = False,
    refine_live: int = 0,
) -> Stepper | ExtensionStepper:
    """A stepper at t = 0 with the model's defaults for everything not given.

    ``solution``: ``gh`` (the fuzzy Euler method with the choice rule: a :class:`Stepper`)
    or ``extension`` (the attainable set: an :class:`ExtensionStepper` with ``edge_points``
    per box edge, ``samples`` Sobol points per level, ``seed``, ``threads``, its own step
    ``extension_dt`` (None: the model's), at most ``refine_live`` samples added by live
    refinement; the choice arguments, ``dt`` and ``method`` are the gH solution's).
    """
    if solution not in SOLUTIONS:
        raise InvalidInputError(f"unknown solution {solution!r}; known: {', '.join(SOLUTIONS)}")
    spec = registry.get(model) if isinstance(model, str) else model
    k = check_levels(k)
    rule = choices.get(spec.default_choice if choice is None else choice)
    p = spec.make_params(params)
    init = default_initial(spec, p)
    init.update(initial or {})
    if spec.check_initial is not None:
        spec.check_initial(p, init)
    cparams = choices.pack_params(
        spec.state_names,
        {**spec.default_floors, **(floors or {})},
        spec.default_v_small if v_small is None else v_small,
    )
    dt = spec.default_dt if dt is None else dt
    method = spec.default_method if method is None else method
    if solution == "extension":
        from fuzzy_hdc_ros.solver.extension import ExtensionStepper

        return ExtensionStepper(
            spec, p, init, extension_dt, k, samples=samples, seed=seed, threads=threads,
            edge_points=edge_points, track=track, refine_live=refine_live,
        )  # fmt: skip
    return Stepper(
        spec,
        p,
        initial_state(spec, k, init),
        dt,
        rule,
        cparams,
        method,
        fallback,
    )
