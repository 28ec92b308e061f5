"""Declare a :class:`eda_ros.params.Schema` as ROS parameters (with descriptors); read it back validated."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.node import Node

from eda_ros.params import Schema

_TYPES = {
    "float": ParameterType.PARAMETER_DOUBLE,
    "int": ParameterType.PARAMETER_INTEGER,
    "bool": ParameterType.PARAMETER_BOOL,
    "str": ParameterType.PARAMETER_STRING,
    "float_list": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "str_list": ParameterType.PARAMETER_STRING_ARRAY,
}


def declare_schema(node: Node, schema: Schema) -> None:
    """Declare every parameter of ``schema`` on ``node`` with its type, doc, unit and range."""
    for p in schema.params.values():
        desc = ParameterDescriptor(
            name=p.name,
            type=_TYPES[p.kind],
            description=f"{p.doc} [{p.unit}]" if p.unit else p.doc,
            additional_constraints=f"one of {', '.join(p.choices)}" if p.choices else "",
        )
        if p.kind == "float" and p.low is not None and p.high is not None:
            desc.floating_point_range = [FloatingPointRange(from_value=p.low, to_value=p.high, step=0.0)]
        node.declare_parameter(p.name, p.default, desc)


def read_schema(node: Node, schema: Schema) -> dict[str, Any]:
    """The node's current parameter values, validated (ValueError names the parameter)."""
    return schema.validate({name: node.get_parameter(name).value for name in schema.params})
