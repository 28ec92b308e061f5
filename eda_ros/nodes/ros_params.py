"""Declare a :class:`eda_ros.params.Schema` as ROS parameters (with descriptors); read it back validated;
refuse start-up overrides of parameters a node does not declare."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from eda_ros.params import Schema

_TYPES = {
    "float": ParameterType.PARAMETER_DOUBLE,
    "int": ParameterType.PARAMETER_INTEGER,
    "bool": ParameterType.PARAMETER_BOOL,
    "str": ParameterType.PARAMETER_STRING,
    "float_list": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "str_list": ParameterType.PARAMETER_STRING_ARRAY,
}
_ARRAY_TYPES = {"float_list": Parameter.Type.DOUBLE_ARRAY, "str_list": Parameter.Type.STRING_ARRAY}


def declare_schema(node: Node, schema: Schema, read_only: bool = True) -> None:
    """Declare every parameter of ``schema`` on ``node`` with its type, doc, unit and range.

    ``read_only``: the node reads its parameters once, at start-up, so ROS refuses a later set instead of
    reporting success for a value that is never used. A lifecycle node that reads them on configure
    passes False and checks each set with :func:`check_update`. A ``-p`` override of the wrong type or
    outside the declared range raises ValueError naming the parameter.
    """
    for p in schema.params.values():
        desc = ParameterDescriptor(
            name=p.name,
            type=_TYPES[p.kind],
            description=f"{p.doc} [{p.unit}]" if p.unit else p.doc,
            additional_constraints=f"one of {', '.join(p.choices)}" if p.choices else "",
            read_only=read_only,
        )
        if p.kind == "float" and p.low is not None and p.high is not None:
            desc.floating_point_range = [FloatingPointRange(from_value=p.low, to_value=p.high, step=0.0)]
        default = p.default
        if p.kind in _ARRAY_TYPES and not default:  # rclpy would type an empty list as a byte array
            default = _ARRAY_TYPES[p.kind]
        try:
            node.declare_parameter(p.name, default, desc)
        except ParameterException as exc:
            raise ValueError(f"{p.name}: {exc}") from None


def refuse_undeclared_overrides(node: Node, hint: str = "") -> None:
    """ValueError naming each start-up override (``--ros-args -p``, ``--params-file``) of ``node`` that it
    has not declared, with the declared names and ``hint``; call once every parameter is declared.

    rclpy keeps such an override unused and says nothing. ROS's own parameters (``use_sim_time``, ...) are
    declared by rclpy's Node itself, so their overrides pass.
    """
    declared = sorted(node.list_parameters([], 0).names)
    unknown = sorted(set(node._parameter_overrides) - set(declared))
    if not unknown:
        return
    what = "not a parameter" if len(unknown) == 1 else "not parameters"
    message = f"{', '.join(unknown)}: {what} of {node.get_name()} (declared: {', '.join(declared)})"
    raise ValueError(f"{message}; {hint}" if hint else message)


def read_schema(node: Node, schema: Schema) -> dict[str, Any]:
    """The node's current parameter values, validated (ValueError names the parameter)."""
    return schema.validate({name: _value(node, name, p.default) for name, p in schema.params.items()})


def _value(node: Node, name: str, default: Any) -> Any:
    """The parameter's value; ``default`` for a list declared empty and never set."""
    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return default


def check_update(node: Node, schema: Schema, params: list[Parameter]) -> SetParametersResult:
    """Whether a set of ``params`` leaves ``schema`` valid (the reason names the field if not)."""
    values = {name: _value(node, name, p.default) for name, p in schema.params.items()}
    values.update({p.name: p.value for p in params if p.name in schema.params})
    try:
        schema.validate(values)
    except ValueError as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)
