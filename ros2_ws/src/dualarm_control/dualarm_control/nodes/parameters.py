"""Declare a node's parameters from their specs (dualarm_control.config): units, ranges.

A bad value at start raises ConfigError naming the parameter and what it accepts; the node's
main() exits with it. Values set at run time outside a range are refused by rclpy itself.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from dualarm_control.config import ConfigError, ParameterSpec, check_relations

# What a node's main() catches at start: the message names the parameter.
STARTUP_PARAMETER_ERRORS = (ConfigError, InvalidParameterTypeException,
                            InvalidParameterValueException)


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.low is not None and spec.high is not None and not isinstance(spec.default, bool):
        if isinstance(spec.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(spec.low), to_value=int(spec.high), step=0)]
        elif isinstance(spec.default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return descriptor


def declare_all(node: Node, specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare every spec on ``node``; return the checked values by name.

    Each value is checked alone, then against the others (``ParameterSpec.relation``:
    force_ki * control_period < 1, say), as config.resolve and the starter's check do.
    """
    specs = tuple(specs)
    values = {}
    for spec in specs:
        if isinstance(spec.default, (list, tuple)) and len(spec.default) == 0:
            value = node.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                           _descriptor(spec)).value
            value = [] if value is None else list(value)
        else:
            value = node.declare_parameter(spec.name, spec.default, _descriptor(spec)).value
            if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
                value = list(value)
        values[spec.name] = spec.check(value)
    check_relations(specs, values)
    return values
