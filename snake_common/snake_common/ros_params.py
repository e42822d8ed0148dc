"""Declare snake parameters on an rclpy node with descriptors, ranges and validation."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from snake_common.params import KIND_WORDS, SHARED, ParameterError, ParamSpec


def descriptor(spec: ParamSpec, read_only: bool = False) -> ParameterDescriptor:
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    if spec.choices:
        text += " (one of: " + ", ".join(c or '""' for c in spec.choices) + ")"
    # Floats accept integers (`-p pipe.diameter:=1` is what people type); the
    # validator below still refuses strings and booleans for them.
    desc = ParameterDescriptor(
        description=text, read_only=read_only, dynamic_typing=spec.kind is float
    )
    # A NaN default ("preset") cannot sit inside a ROS range, so those ranges are
    # enforced by the on-set validator only.
    nan_default = isinstance(spec.default, float) and math.isnan(spec.default)
    if spec.kind is float and not nan_default and spec.min is not None and spec.max is not None:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max))
        ]
    elif spec.kind is int and spec.min is not None and spec.max is not None:
        desc.integer_range = [
            IntegerRange(from_value=int(spec.min), to_value=int(spec.max), step=1)
        ]
    return desc


def declare(
    node: Node,
    specs: Iterable[ParamSpec] = SHARED,
    read_only: Iterable[str] = (),
    extra_check: Callable[[dict], str | None] | None = None,
) -> dict:
    """Declare specs on node, validate every later change, return the values.

    extra_check receives the would-be values of all declared specs after a
    change and returns a reason to refuse it (cross-parameter rules such as
    gait.linear_protrusion <= robot.linear_stroke), or None.
    """
    specs = list(specs)
    frozen = set(read_only)
    table = {s.name: s for s in specs}
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, descriptor(spec, spec.name in frozen))
    values = {s.name: spec_value(node, s) for s in specs}
    for spec in specs:
        try:
            values[spec.name] = checked(spec, values[spec.name])
        except ParameterError as exc:
            raise ParameterError(f"{node.get_name()}: {exc}") from None
    if extra_check is not None:
        reason = extra_check(values)
        if reason:
            raise ParameterError(f"{node.get_name()}: {reason}")

    def on_set(params: list[Parameter]) -> SetParametersResult:
        proposed = {s.name: spec_value(node, s) for s in specs}
        for param in params:
            spec = table.get(param.name)
            if spec is None:
                continue
            try:
                proposed[param.name] = checked(spec, param.value)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if extra_check is not None:
            reason = extra_check(proposed)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def checked(spec: ParamSpec, value):
    """value validated without the string conversions a command line needs."""
    if spec.kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ParameterError(f"{spec.name}: {value!r} is not a number")
    if spec.kind is not float and spec.kind is not type(value):
        raise ParameterError(f"{spec.name}: {value!r} is not {KIND_WORDS[spec.kind]}")
    return spec.coerce(value)


def spec_value(node: Node, spec: ParamSpec):
    value = node.get_parameter(spec.name).value
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return value


def current(node: Node, specs: Iterable[ParamSpec] = SHARED) -> dict:
    return {s.name: spec_value(node, s) for s in specs}
