"""Read a ROS 2 params file (``config/hdc.yaml``) into model parameters, initial state, rest.

The file is ``<node>: {ros__parameters: {...}}`` where ``<node>`` is ``/**`` (every node,
what the shipped files use, so that they survive ``-r __ns:=`` and ``-r __node:=``), a node
name (``fuzzy_hdc``, ``/cyl/fuzzy_hdc``) or a pattern with ``*`` (one name token) and ``**``
(any number of tokens), as rcl reads it. Keys are split by name: fields of the
model's params dataclass, ``initial_<state>`` (a float or a trapezoid [a, b, c, d]), and the
node's other parameters (the table of :mod:`.spec`, and rclpy's own ``use_sim_time``).
Anything else is an error.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from fuzzy_hdc_ros.device.control_spec import device_specs
from fuzzy_hdc_ros.device.spec import ROS_OWNED, node_specs
from fuzzy_hdc_ros.errors import InvalidInputError, unknown_names
from fuzzy_hdc_ros.models import registry
from fuzzy_hdc_ros.models.base import ModelSpec

DEFAULT_FILE = "config/hdc.yaml"


@dataclass(frozen=True)
class ParamsFile:
    """One node entry of a params file, split by meaning."""

    node: str
    model: str
    params: dict[str, Any]  # model params dataclass fields -> value
    initial: dict[str, Any]  # state name -> float or trapezoid
    other: dict[str, Any]  # the node's other parameters (uncertainty_floor_<state>, ...)

    def floors(self) -> dict[str, float]:
        """Choice-rule floors by state name (from ``uncertainty_floor_<state>``)."""
        return {
            k[len("uncertainty_floor_") :]: float(v)
            for k, v in self.other.items()
            if k.startswith("uncertainty_floor_")
        }


def default_path() -> Path:
    """The installed (or source-tree) ``config/hdc.yaml``."""
    from fuzzy_hdc_ros.resources import share_file

    return share_file(DEFAULT_FILE)


def _pattern(key: str) -> re.Pattern[str]:
    """rcl's node-name matching: ``**`` any tokens, ``*`` one token; relative = under ``/``."""
    key = key if key.startswith("/") else "/" + key
    out = ""
    for token in re.split(r"(/\*\*|\*)", key):
        if token == "/**":
            out += r"(?:/[^/]+)*"
        elif token == "*":
            out += r"[^/]*"
        else:
            out += re.escape(token)
    return re.compile(out + r"/?")


def matches(key: str, node: str) -> bool:
    """Whether params-file entry ``key`` applies to node ``node`` (a name or a fully
    qualified name such as ``/cyl/cyl1``; a bare name is taken as ``/name``)."""
    fqn = node if node.startswith("/") else "/" + node
    return _pattern(str(key)).fullmatch(fqn) is not None


def params_files(argv: list[str]) -> list[str]:
    """The ``--params-file PATH`` arguments inside the ``--ros-args`` sections of ``argv``."""
    out, ros, i = [], False, 0
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            ros = True
        elif a == "--":
            ros = False
        elif ros and a == "--params-file" and i + 1 < len(argv):
            out.append(argv[i + 1])
            i += 1
        i += 1
    return out


def yaml_error_line(exc: Exception) -> str:
    """A PyYAML error as one line: the problem and where (line and column, 1-based)."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    context = getattr(exc, "context", None)
    return f"{problem}{where}" + (f" ({context})" if context else "")


def unmatched(path: str | Path, node: str) -> list[str] | None:
    """The entry keys of params file ``path`` when none of them applies to ``node`` (rcl
    then ignores the file for it); None when one does or the file is not a mapping."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return None  # rcl reported it already, or will
    if not isinstance(doc, dict) or any(matches(k, node) for k in doc):
        return None
    return [str(k) for k in doc]


def read_params_file(
    path: str | Path | None = None,
    node: str | None = None,
    extra_keys: Iterable[str] = (),
) -> ParamsFile:
    """Load ``path`` (default: :func:`default_path`).

    ``node`` (a name or fully qualified name) selects every entry that applies to it, as
    rcl does (``/**``, the name, patterns), merged in file order (later keys win); without
    ``node``: the first entry. ``extra_keys`` are accepted into ``other`` besides the node's
    parameters. Raises InvalidInputError on a malformed file, an unknown model or an unknown
    key.
    """
    path = Path(path) if path is not None else default_path()
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise InvalidInputError(f"cannot read params file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise InvalidInputError(f"{path}: not valid YAML: {yaml_error_line(exc)}") from None
    if not isinstance(doc, dict) or not doc:
        raise InvalidInputError(f"{path}: expected '<node>: {{ros__parameters: ...}}'")
    keys = [next(iter(doc))] if node is None else [k for k in doc if matches(str(k), node)]
    if not keys:
        raise InvalidInputError(
            f"{path}: no entry for node {node!r}; has {', '.join(map(str, doc))}"
        )
    values: dict[str, Any] = {}
    for key in keys:
        entry = doc[key]
        if not isinstance(entry, dict) or not isinstance(entry.get("ros__parameters"), dict):
            raise InvalidInputError(f"{path}: node {key!r} has no ros__parameters mapping")
        values.update(flatten(entry["ros__parameters"]))
    name = str(keys[0]) if node is None else node
    return split_parameters(values, name, extra_keys, source=str(path))


def flatten(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as ROS reads them: ``pid: {kp: 2.0}`` is the parameter ``pid.kp``."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def split_parameters(
    values: dict[str, Any],
    node: str = "fuzzy_hdc",
    extra_keys: Iterable[str] = (),
    source: str = "parameters",
) -> ParamsFile:
    """Split a flat parameter mapping (as in ``ros__parameters``) for its ``model``."""
    model_name = str(values.get("model", "hdc"))
    spec: ModelSpec = registry.get(model_name)
    fields = {f.name for f in dataclasses.fields(spec.params_type)}
    initial_keys = {f"initial_{s}": s for s in spec.state_names}
    other_keys = {s.name for s in node_specs(spec) + device_specs()} - set(initial_keys)
    other_keys |= ROS_OWNED | set(extra_keys)
    params: dict[str, Any] = {}
    initial: dict[str, Any] = {}
    other: dict[str, Any] = {"model": model_name}
    unknown = []
    for key, value in values.items():
        if key in fields:
            params[key] = value
        elif key in initial_keys:
            initial[initial_keys[key]] = value
        elif key in other_keys:
            other[key] = value
        else:
            unknown.append(key)
    if unknown:
        every = fields | set(initial_keys) | other_keys
        raise InvalidInputError(
            f"{source}: unknown {model_name} parameter(s) {unknown_names(unknown, every)}; "
            "known: " + ", ".join(sorted(every))
        )
    return ParamsFile(node, model_name, params, initial, other)
