"""The keys a sweep scenario may set: their checks and defaults.

A scenario is a flat mapping of dotted keys to plain values (str, int, float, or a list of
four floats for a fuzzy number): ``model``, ``K``, ``choice``, ``dt``, ``params.mu``,
``initial.position``, ``floors.velocity``, ... :func:`normalize` checks one and fills in the
model's defaults, so that two ways of writing the same run give the same scenario (and the
same store key). ``solution`` chooses the gH method or the attainable set (``extension``,
with ``samples`` and ``seed``); a scenario keeps only the keys its solution uses, so the
extension run of several choice rules is one run. ``params_file`` reads a params YAML into
``model``, ``params.*``, ``initial.*`` and ``floors.*`` (keys given beside it win). A new axis
of sweeps (a ``controller``) is one more entry in :data:`KEYS` and one more argument in
:mod:`.scenario`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzy_hdc_ros.errors import InvalidInputError
from fuzzy_hdc_ros.fuzzy.number import as_trapezoid
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.base import ModelSpec
from fuzzy_hdc_ros.solver import choice as choices
from fuzzy_hdc_ros.solver import signals
from fuzzy_hdc_ros.solver.factory import DEFAULT_SAMPLES, DEFAULT_SEED, SOLUTIONS
from fuzzy_hdc_ros.solver.integrate import FALLBACKS, METHODS

DEFAULT_K = 11
DEFAULT_T_END = 20.0
DEFAULT_SAMPLE_PERIOD = 0.01
#: keys whose names after the dot depend on the model: parameters, initial values, floors
GROUPS = ("params", "initial", "floors")
#: descriptive keys: shown in the table, not part of the store key (a params file's values
#: are in the scenario's other keys)
UNHASHED = frozenset({"label", "params_file"})
#: the keys only the gH method uses (with the floors group), and only the extension method
GH_ONLY = ("choice", "fallback", "v_small")
EXTENSION_ONLY = ("samples", "seed")


class SpecError(InvalidInputError):
    """A bad sweep spec: one line that names the key (exit code 2, nothing started)."""


def _float(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(f"{where}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise SpecError(f"{where}: must be finite, got {v!r}")
    return float(v)


def _positive(v: Any, where: str) -> float:
    x = _float(v, where)
    if x <= 0:
        raise SpecError(f"{where}: must be > 0, got {v!r}")
    return x


def _non_negative(v: Any, where: str) -> float:
    x = _float(v, where)
    if x < 0:
        raise SpecError(f"{where}: must be >= 0, got {v!r}")
    return x


def _levels(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 2:
        raise SpecError(f"{where}: alpha levels K must be an integer >= 2, got {v!r}")
    return int(v)


def _text(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v.strip():
        raise SpecError(f"{where}: expected a name, got {v!r}")
    return v.strip()


def _one_of(known: Callable[[], list[str]]) -> Callable[[Any, str], str]:
    def check(v: Any, where: str) -> str:
        name = _text(v, where)
        if name not in known():
            raise SpecError(f"{where}: unknown value {name!r}; known: {', '.join(known())}")
        return name

    return check


def _count(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise SpecError(f"{where}: expected an integer >= 0, got {v!r}")
    return int(v)


def _choice(v: Any, where: str) -> str:
    name = v if isinstance(v, str) else str(v) if isinstance(v, int) else None
    if name is None:
        raise SpecError(f"{where}: expected a choice rule name, got {v!r}")
    try:
        return choices.get(name.strip()).name  # the paper's numbers become names
    except InvalidInputError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _profile(v: Any, where: str) -> str:
    text = _text(v, where)
    try:
        signals.parse(text)
    except InvalidInputError as exc:
        raise SpecError(f"{where}: {exc}") from None
    return text


def _fuzzy(v: Any, where: str) -> float | list[float]:
    """A crisp number or a triangle/trapezoid, normalized to a float or [a, b, c, d]."""
    if isinstance(v, str):
        raise SpecError(f"{where}: expected a number or a list of 3 or 4 numbers, got {v!r}")
    try:
        a, b, c, d = as_trapezoid(v, where)
    except InvalidInputError as exc:
        raise SpecError(str(exc)) from None
    return a if a == b == c == d else [a, b, c, d]


def _label(v: Any, where: str) -> str:
    if not isinstance(v, (str, int, float)) or isinstance(v, bool):
        raise SpecError(f"{where}: a label is text, got {v!r}")
    return str(v)


@dataclass(frozen=True)
class Key:
    """A scenario key: its check (value, where) -> normalized value, and its default."""

    check: Callable[[Any, str], Any]
    default: Callable[[ModelSpec], Any] | None
    help: str


#: the scenario keys besides the groups, in table order
KEYS: dict[str, Key] = {
    "label": Key(_label, None, "free text shown in the table (not part of the store key)"),
    "params_file": Key(_text, None, "a params YAML: its model, parameters, initial values"),
    "model": Key(_one_of(registry.names), lambda m: m.name, "hdc or dry_friction"),
    "solution": Key(_one_of(lambda: list(SOLUTIONS)), lambda m: "gh", "gh or extension"),
    "samples": Key(_count, None, "extension: Sobol samples per level"),
    "seed": Key(_count, None, "extension: the samples' scrambling seed"),
    "K": Key(_levels, lambda m: DEFAULT_K, "alpha levels K >= 2"),
    "choice": Key(_choice, lambda m: m.default_choice, "choice rule (name or paper number)"),
    "method": Key(_one_of(lambda: list(METHODS)), lambda m: m.default_method, "integrator"),
    "fallback": Key(
        _one_of(lambda: list(FALLBACKS)), lambda m: m.default_fallback, "missing branch (ii)"
    ),
    "dt": Key(_positive, lambda m: m.default_dt, "integration step, s"),
    "t_end": Key(_non_negative, lambda m: DEFAULT_T_END, "end time, s"),
    "sample_period": Key(_positive, lambda m: DEFAULT_SAMPLE_PERIOD, "output interval, s"),
    "input": Key(_profile, lambda m: "sin", "u(t) or U(t) profile (fuzzy-hdc simulate --input)"),
    "disturbance": Key(
        _profile,
        lambda m: "const:0" if len(m.inputs) > 1 else None,
        "F_d(t) profile (models with a second input)",
    ),
    "v_small": Key(_non_negative, lambda m: m.default_v_small, "rule friction's small |v|, m/s"),
}


def param_names(model: ModelSpec) -> list[str]:
    return [f.name for f in dataclasses.fields(model.params_type)]


def _group_names(model: ModelSpec, group: str) -> list[str]:
    return param_names(model) if group == "params" else list(model.state_names)


def _group_check(group: str) -> Callable[[Any, str], Any]:
    return _non_negative if group == "floors" else _fuzzy


def _group_defaults(model: ModelSpec) -> dict[str, Any]:
    """Every parameter and floor at the model's default; initial values stay as given (their
    defaults depend on the parameters: the model's ``default_initial`` fills them at run time)."""
    params = model.params_type()
    out: dict[str, Any] = {f"params.{n}": float(getattr(params, n)) for n in param_names(model)}
    out |= {f"floors.{n}": float(model.default_floors.get(n, 0.0)) for n in model.state_names}
    return out


def check_value(name: str, value: Any, where: str, model: ModelSpec) -> Any:
    """One key's value, checked and normalized; ``where`` names it in errors."""
    if name in KEYS:
        if name == "disturbance" and len(model.inputs) < 2:
            raise SpecError(f"{where}: model {model.name} has no disturbance input")
        return KEYS[name].check(value, where)
    group, dot, rest = name.partition(".")
    if dot and group in GROUPS:
        known = _group_names(model, group)
        if rest not in known:
            what = "parameter" if group == "params" else "state"
            raise SpecError(
                f"{where}: unknown {model.name} {what} {rest!r}; known: {', '.join(known)}"
            )
        return _group_check(group)(value, where)
    raise SpecError(f"{where}: unknown key; known: {', '.join(known_keys())}")


def known_keys() -> list[str]:
    return [*KEYS, *(f"{g}.NAME" for g in GROUPS)]


def table_order(model: ModelSpec) -> list[str]:
    """The keys of a normalized scenario of ``model``, in the order the table shows them."""
    order = [k for k in KEYS if KEYS[k].default is None or KEYS[k].default(model) is not None]
    order += [f"params.{n}" for n in param_names(model)]
    order += [f"initial.{n}" for n in model.state_names]
    order += [f"floors.{n}" for n in model.state_names]
    return order


def normalize(
    raw: Mapping[str, Any],
    origin: Mapping[str, str] | None = None,
    base_dir: str | Path | None = None,
) -> dict[str, Any]:
    """A complete scenario: every key checked, the model's defaults filled in, the keys its
    solution does not use left out.

    ``origin`` maps a key to where the spec set it (``axes.dt``, ``cases[2].choice``) for
    the error message; a relative ``params_file`` is read from ``base_dir`` (default: the
    working directory).
    """
    origin = dict(origin or {})
    where = lambda k: origin.get(k, k)  # noqa: E731
    if "params_file" in raw:
        path = _text(raw["params_file"], where("params_file"))
        loaded = params_file_values(path, where("params_file"), base_dir)
        if "model" in raw and raw["model"] != loaded["model"]:
            raise SpecError(
                f"{where('model')}: {raw['model']!r}, but {where('params_file')} is a "
                f"{loaded['model']} file"
            )
        origin |= {k: f"{where('params_file')} ({path}: {k})" for k in loaded if k not in raw}
        raw = loaded | dict(raw)
    model = registry.get(KEYS["model"].check(raw.get("model", registry.DEFAULT), where("model")))
    out: dict[str, Any] = {}
    for name, key in KEYS.items():
        if name in raw:
            out[name] = check_value(name, raw[name], where(name), model)
        elif key.default is not None and (d := key.default(model)) is not None:
            out[name] = d
    out |= _group_defaults(model)
    for name, value in raw.items():
        if name not in KEYS:
            out[name] = check_value(name, value, where(name), model)
    if out["solution"] == "extension":
        out = {k: v for k, v in out.items() if k not in GH_ONLY and not k.startswith("floors.")}
        out.setdefault("samples", DEFAULT_SAMPLES)
        out.setdefault("seed", DEFAULT_SEED)
    else:
        out = {k: v for k, v in out.items() if k not in EXTENSION_ONLY}
    order = {k: i for i, k in enumerate(table_order(model))}
    return dict(sorted(out.items(), key=lambda kv: order[kv[0]]))


def params_file_values(path: str, where: str, base_dir: str | Path | None = None) -> dict[str, Any]:
    """The scenario keys a params YAML sets: ``model``, ``params.*``, ``initial.*``,
    ``floors.*`` (the node's other settings, dt and alpha levels among them, are not used)."""
    full = Path(path)
    if not full.is_absolute() and base_dir is not None:
        full = Path(base_dir) / full
    return dict(_read_params_file(str(full), where))


@functools.lru_cache(maxsize=64)
def _read_params_file(path: str, where: str) -> tuple[tuple[str, Any], ...]:
    from fuzzy_hdc_ros.device.params_file import read_params_file

    try:
        pf = read_params_file(path)
    except InvalidInputError as exc:
        raise SpecError(f"{where}: {exc}") from None
    items: list[tuple[str, Any]] = [("model", pf.model)]
    items += [(f"params.{k}", _frozen(v)) for k, v in pf.params.items()]
    items += [(f"initial.{k}", _frozen(v)) for k, v in pf.initial.items()]
    items += [(f"floors.{k}", v) for k, v in pf.floors().items()]
    return tuple(items)


def _frozen(v: Any) -> Any:
    """A params file's list as a tuple (the cached values stay unchanged)."""
    return tuple(v) if isinstance(v, list) else v


def hashed(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a scenario that decides its result (the store key is a hash of it)."""
    return {k: v for k, v in scenario.items() if k not in UNHASHED}
