"""Declare node parameters the project's way: described with units, ranged, refused clearly.

A bad value at start makes the node exit naming the parameter and the accepted range.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter


class ParameterError(ValueError):
    """A parameter value the node cannot run with; the text names the parameter."""


def declare(node: Node, name: str, default: Any, description: str, *,
            read_only: bool = True, low: float | None = None,
            high: float | None = None) -> Any:
    """Declare one parameter and return its value (checked against [low, high]).

    ``description`` states the unit, e.g. ``'control period [s]'``. A float or int with a
    range gets a FloatingPointRange / IntegerRange descriptor, so that a value set at run
    time outside it is refused by rclpy itself.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None and high is not None:
        if isinstance(default, bool):
            raise TypeError(f'{name}: a bool has no range')
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                                     step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                                  to_value=float(high),
                                                                  step=0.0)]
    if isinstance(default, (list, tuple)) and len(default) == 0:
        value = node.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, descriptor).value
        value = [] if value is None else value
    else:
        value = node.declare_parameter(name, default, descriptor).value
    check_range(name, value, low, high)
    return value


def check_range(name: str, value: Any, low: float | None, high: float | None) -> None:
    """Raise ParameterError unless every number in ``value`` lies in [low, high]."""
    if low is None and high is None:
        return
    values = value if isinstance(value, (list, tuple)) else [value]
    for item in values:
        if (low is not None and item < low) or (high is not None and item > high):
            raise ParameterError(f'parameter {name!r} = {value!r} is outside the accepted '
                                 f'range [{low}, {high}]')


def check_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Raise ParameterError unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ParameterError(f'parameter {name!r} = {value!r}: expected one of '
                             f'{list(choices)}')
    return value


def check_length(name: str, value: Sequence[Any], lengths: Sequence[int]) -> Sequence[Any]:
    """Raise ParameterError unless ``len(value)`` is one of ``lengths``."""
    if len(value) not in lengths:
        raise ParameterError(f'parameter {name!r} needs {" or ".join(map(str, lengths))} '
                             f'values, got {len(value)}: {list(value)!r}')
    return value

