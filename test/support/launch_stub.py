"""A stand-in for the part of ROS 2 ``launch`` / ``launch_ros`` that launch/*.launch.py use.

``launch`` is not installable here, so the tests load the launch files with these classes in
``sys.modules`` and evaluate the description they return: arguments with their defaults and
choices, conditions (``true``/``false``/``1``/``0`` as launch's evaluate_condition_expression),
OpaqueFunction, substitutions, ParameterValue coercion and Node actions. Signatures follow
launch (Jazzy); anything else a launch file uses fails with an AttributeError or a
TypeError, so a file cannot use more of the API than this checks.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import sys
import types
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class Context:
    def __init__(self, shares: dict[str, str]) -> None:
        self.launch_configurations: dict[str, str] = {}
        self.shares = shares


def perform(value: Any, ctx: Context) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, list | tuple):
        return "".join(perform(v, ctx) for v in value)
    return value.perform(ctx)


class LaunchDescription:
    def __init__(self, initial_entities: list | None = None) -> None:
        self.entities = list(initial_entities or [])


class DeclareLaunchArgument:
    def __init__(self, name, *, default_value=None, description=None, choices=None) -> None:
        self.name, self.default_value, self.description = name, default_value, description
        self.choices = choices


class OpaqueFunction:
    def __init__(self, *, function, args=None, kwargs=None) -> None:
        self.function, self.args, self.kwargs = function, list(args or []), dict(kwargs or {})


class LaunchConfiguration:
    def __init__(self, variable_name, *, default=None) -> None:
        self.variable_name, self.default = variable_name, default

    def perform(self, ctx: Context) -> str:
        name = perform(self.variable_name, ctx)
        if name in ctx.launch_configurations:
            return ctx.launch_configurations[name]
        if self.default is None:
            raise KeyError(f"launch configuration '{name}' does not exist")
        return perform(self.default, ctx)


class PathJoinSubstitution:
    def __init__(self, substitutions) -> None:
        self.substitutions = list(substitutions)

    def perform(self, ctx: Context) -> str:
        return os.path.join(*(perform(s, ctx) for s in self.substitutions))


class FindPackageShare:
    def __init__(self, package) -> None:
        self.package = package

    def perform(self, ctx: Context) -> str:
        return ctx.shares[perform(self.package, ctx)]


class IfCondition:
    def __init__(self, predicate_expression) -> None:
        self.predicate_expression = predicate_expression

    def evaluate(self, ctx: Context) -> bool:
        text = perform(self.predicate_expression, ctx).strip().lower()
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise ValueError(f"invalid condition expression {text!r}")


class ParameterValue:
    def __init__(self, value, *, value_type=None) -> None:
        self.value, self.value_type = value, value_type

    def evaluate(self, ctx: Context) -> Any:
        text = perform(self.value, ctx)
        if self.value_type is str:
            return text
        parsed = yaml.safe_load(text)
        if self.value_type is not None and not isinstance(parsed, self.value_type):
            raise TypeError(f"{text!r} is not a {self.value_type.__name__}")
        return parsed


class Node:
    def __init__(
        self,
        *,
        executable,
        package=None,
        name=None,
        namespace=None,
        exec_name=None,
        parameters=None,
        remappings=None,
        ros_arguments=None,
        arguments=None,
        condition=None,
        output="log",
        emulate_tty=False,
    ) -> None:
        self.executable, self.package, self.name, self.namespace = (
            executable,
            package,
            name,
            namespace,
        )
        self.parameters, self.remappings, self.arguments = parameters, remappings, arguments
        self.ros_arguments, self.condition, self.output = ros_arguments, condition, output


@dataclass
class LaunchedNode:
    """A Node action as launch_ros would start it (substitutions performed)."""

    package: str
    executable: str
    namespace: str  # fully qualified, "/" for none
    name: str | None
    params_files: list[str] = field(default_factory=list)
    overrides: dict[str, Any] = field(default_factory=dict)  # the dicts, merged in order
    remappings: list[tuple[str, str]] = field(default_factory=list)

    def ros_args(self, tmp: Path) -> list[str]:
        """``--ros-args ...`` as launch_ros passes them (dict parameters via a params file)."""
        args = ["--ros-args"]
        if self.namespace != "/":
            args += ["-r", f"__ns:={self.namespace}"]
        if self.name:
            args += ["-r", f"__node:={self.name}"]
        for path in self.params_files:
            args += ["--params-file", path]
        if self.overrides:
            f = tmp / f"launch_params_{len(list(tmp.iterdir()))}.yaml"
            f.write_text(yaml.safe_dump({"/**": {"ros__parameters": self.overrides}}))
            args += ["--params-file", str(f)]
        for a, b in self.remappings:
            args += ["-r", f"{a}:={b}"]
        return args


def _resolve_node(node: Node, ctx: Context) -> LaunchedNode:
    ns = perform(node.namespace, ctx) if node.namespace is not None else ""
    ns = "/" + ns.strip("/") if ns.strip("/") else "/"
    out = LaunchedNode(
        perform(node.package, ctx),
        perform(node.executable, ctx),
        ns,
        perform(node.name, ctx) if node.name is not None else None,
    )
    for p in node.parameters or []:
        if isinstance(p, dict):
            for k, v in p.items():
                out.overrides[k] = v.evaluate(ctx) if isinstance(v, ParameterValue) else v
        else:
            out.params_files.append(perform(p, ctx))
    out.remappings = [(perform(a, ctx), perform(b, ctx)) for a, b in node.remappings or []]
    return out


def run_description(desc: LaunchDescription, args: dict[str, str], shares: dict[str, str]):
    """Evaluate ``desc`` with command-line ``args``; returns the nodes it would start."""
    ctx = Context(shares)
    ctx.launch_configurations.update(args)
    declared: set[str] = set()
    nodes: list[LaunchedNode] = []

    def visit(entities: list) -> None:
        for e in entities:
            if isinstance(e, DeclareLaunchArgument):
                declared.add(e.name)
                if e.name not in ctx.launch_configurations:
                    if e.default_value is None:
                        raise KeyError(f"required launch argument {e.name} not given")
                    ctx.launch_configurations[e.name] = perform(e.default_value, ctx)
                value = ctx.launch_configurations[e.name]
                if e.choices is not None and value not in e.choices:
                    raise ValueError(f"argument {e.name}: {value!r} not in {e.choices}")
            elif isinstance(e, Node):
                if e.condition is None or e.condition.evaluate(ctx):
                    nodes.append(_resolve_node(e, ctx))
            elif isinstance(e, OpaqueFunction):
                visit(list(e.function(ctx, *e.args, **e.kwargs) or []))
            else:
                raise TypeError(f"the stub does not know {type(e).__name__}")

    visit(desc.entities)
    unknown = set(args) - declared
    if unknown:
        raise KeyError(f"arguments not declared by the launch file: {sorted(unknown)}")
    return nodes


_MODULES = {
    "launch": {"LaunchDescription": LaunchDescription},
    "launch.actions": {
        "DeclareLaunchArgument": DeclareLaunchArgument,
        "OpaqueFunction": OpaqueFunction,
    },
    "launch.conditions": {"IfCondition": IfCondition},
    "launch.substitutions": {
        "LaunchConfiguration": LaunchConfiguration,
        "PathJoinSubstitution": PathJoinSubstitution,
    },
    "launch_ros": {},
    "launch_ros.actions": {"Node": Node},
    "launch_ros.parameter_descriptions": {"ParameterValue": ParameterValue},
    "launch_ros.substitutions": {"FindPackageShare": FindPackageShare},
}


@contextlib.contextmanager
def stub_modules() -> Iterator[None]:
    """The stand-in modules in sys.modules (restored afterwards)."""
    saved = {name: sys.modules.get(name) for name in _MODULES}
    try:
        for name, attrs in _MODULES.items():
            mod = types.ModuleType(name)
            mod.__dict__.update(attrs)
            sys.modules[name] = mod
        yield
    finally:
        for name, old in saved.items():
            if old is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = old


def load_launch_file(path: Path) -> LaunchDescription:
    """Import a launch file with the stand-in modules and call its
    ``generate_launch_description``."""
    with stub_modules():
        spec = importlib.util.spec_from_file_location(f"launch_file_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.generate_launch_description()
