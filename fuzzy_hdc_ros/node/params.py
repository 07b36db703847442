"""ROS parameter declarations from the device's parameter table
(:mod:`fuzzy_hdc_ros.device.spec`): descriptors with ranges."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from fuzzy_hdc_ros.device.spec import BIG, RESET, RESTART, ParamSpec
from fuzzy_hdc_ros.errors import InvalidInputError

_TYPES = {
    "bool": ParameterType.PARAMETER_BOOL,
    "int": ParameterType.PARAMETER_INTEGER,
    "float": ParameterType.PARAMETER_DOUBLE,
    "str": ParameterType.PARAMETER_STRING,
}
_NOTE = {RESET: " [applies at ~/reset]", RESTART: " [read-only: restart to change]"}


def descriptor(s: ParamSpec) -> ParameterDescriptor:
    """The descriptor of one parameter: description, range, read-only, dynamic typing."""
    d = ParameterDescriptor(
        name=s.name,
        description=s.description + _NOTE.get(s.apply, " [live]"),
        read_only=s.apply == RESTART and s.name != "model",
    )
    if s.kind in ("initial", "fuzzy"):
        d.dynamic_typing = True
        d.additional_constraints = (
            "a double, or a double array of 1, 3 (triangle) or 4 (trapezoid) values "
            "a <= b <= c <= d"
        )
        return d
    d.type = _TYPES[s.kind]
    if s.choices:
        d.additional_constraints = "one of: " + ", ".join(s.choices)
    if s.kind == "float" and (s.lo is not None or s.hi is not None):
        lo = -BIG if s.lo is None else float(s.lo)
        hi = BIG if s.hi is None else float(s.hi)
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    if s.kind == "int" and s.lo is not None and s.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(s.lo), to_value=int(s.hi), step=1)]
    return d


def declare_model_choice(node: Node, default: str, choices: tuple[str, ...]) -> str:
    """Declare ``model`` first (the other declarations depend on it) and return it."""
    d = ParameterDescriptor(
        name="model",
        type=ParameterType.PARAMETER_STRING,
        read_only=True,
        description="model to run: " + " | ".join(choices) + " [read-only: restart to change]",
        additional_constraints="one of: " + ", ".join(choices),
    )
    return str(node.declare_parameter("model", default, d).value)


def declare_all(node: Node, specs: list[ParamSpec]) -> dict[str, Any]:
    """Declare every parameter except ``model``; returns the values after overrides.
    InvalidInputError (one line) for an override rclpy refuses."""
    out: dict[str, Any] = {"model": node.get_parameter("model").value}
    for s in specs:
        if s.name == "model":
            continue
        default: Any = s.default
        if s.kind in ("initial", "fuzzy") and isinstance(default, list):
            default = [float(v) for v in default]
        try:
            p = _declare(node, s, default)
        except ParameterException as exc:
            text = " ".join(str(exc).split())
            raise InvalidInputError(f"parameter {s.name}: {text}") from None
        out[s.name] = value_of(p)
    return out


def _declare(node: Node, s: ParamSpec, default: Any) -> Parameter:
    """Declare one parameter. A double given as an integer (``-p rate_hz:=1000``) is
    accepted: its override is read with a dynamically typed declaration, which is then
    replaced by the double one with that value."""
    d = descriptor(s)
    try:
        return node.declare_parameter(s.name, default, d)
    except InvalidParameterTypeException:
        if s.kind != "float":
            raise
    probe = ParameterDescriptor(name=s.name, dynamic_typing=True)
    given = node.declare_parameter(s.name, default, probe)
    node.undeclare_parameter(s.name)
    if given.type_ != Parameter.Type.INTEGER:
        return node.declare_parameter(s.name, default, d)  # raises rclpy's type error
    return node.declare_parameter(s.name, float(given.value), d, ignore_override=True)


def value_of(p: Parameter) -> Any:
    """A parameter's Python value (number arrays as lists of floats)."""
    v = p.value
    if p.type_ in (Parameter.Type.DOUBLE_ARRAY, Parameter.Type.INTEGER_ARRAY):
        return [float(a) for a in v]
    return v


def declare_specs(node: Node, specs: list[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` (a table without ``model``, e.g. the position controller's);
    returns the values after overrides. InvalidInputError (one line) as :func:`declare_all`."""
    out: dict[str, Any] = {}
    for s in specs:
        try:
            p = _declare(node, s, s.default)
        except ParameterException as exc:
            text = " ".join(str(exc).split())
            raise InvalidInputError(f"parameter {s.name}: {text}") from None
        out[s.name] = value_of(p)
    return out
