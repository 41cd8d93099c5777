"""Declared parameters with descriptors (description, range, read-only), as Nav2 does.

    p = ParamDeclarer(node)
    rate = p.float('control_period', 0.1, 'Control period (s)', lo=1e-3, hi=10.0)

Out-of-range values are refused by rclpy itself, at start (the node raises, naming the
parameter) and at run time (set_parameters returns the reason). NaN is refused too.
Parameters rclpy declares itself (use_sim_time) cannot be made read-only; a node whose behaviour
a run-time change would break refuses it with `refuse_run_time_changes`.
"""
from __future__ import annotations

import math
from typing import Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter


class ParamDeclarer:
    """Declare typed parameters on `node` and return their (validated) values."""

    def __init__(self, node: Node):
        self._node = node

    def float(self, name: str, default: float, description: str, *, lo: float = -math.inf,
              hi: float = math.inf, read_only: bool = False) -> float:
        desc = ParameterDescriptor(description=description, type=ParameterType.PARAMETER_DOUBLE,
                                   read_only=read_only)
        if math.isfinite(lo) or math.isfinite(hi):
            desc.floating_point_range = [FloatingPointRange(
                from_value=lo if math.isfinite(lo) else -1.0e300,
                to_value=hi if math.isfinite(hi) else 1.0e300, step=0.0)]
        value = self._node.declare_parameter(name, float(default), desc).value
        if not math.isfinite(value):
            raise InvalidParameterValueException(name, value, "must be finite")
        return float(value)

    def int(self, name: str, default: int, description: str, *, lo: int | None = None,
            hi: int | None = None, read_only: bool = False) -> int:
        desc = ParameterDescriptor(description=description, type=ParameterType.PARAMETER_INTEGER,
                                   read_only=read_only)
        if lo is not None or hi is not None:
            desc.integer_range = [IntegerRange(from_value=lo if lo is not None else -(2 ** 63),
                                               to_value=hi if hi is not None else 2 ** 63 - 1, step=1)]
        return int(self._node.declare_parameter(name, int(default), desc).value)

    def bool(self, name: str, default: bool, description: str, *, read_only: bool = False) -> bool:
        desc = ParameterDescriptor(description=description, type=ParameterType.PARAMETER_BOOL,
                                   read_only=read_only)
        return bool(self._node.declare_parameter(name, bool(default), desc).value)

    def str(self, name: str, default: str, description: str, *, choices: Sequence[str] | None = None,
            read_only: bool = False) -> str:
        text = description + (f" (one of: {', '.join(choices)})" if choices else "")
        desc = ParameterDescriptor(description=text, type=ParameterType.PARAMETER_STRING,
                                   read_only=read_only, additional_constraints=(
                                       f"one of {list(choices)}" if choices else ""))
        value = str(self._node.declare_parameter(name, str(default), desc).value)
        if choices is not None and value not in choices:
            raise InvalidParameterValueException(name, value, f"must be one of {list(choices)}")
        return value

    def floats(self, name: str, default: Sequence[float], description: str, *,
               length: int | None = None, read_only: bool = False) -> list[float]:
        desc = ParameterDescriptor(description=description,
                                   type=ParameterType.PARAMETER_DOUBLE_ARRAY, read_only=read_only)
        declared = self._node.declare_parameter(
            name, [float(v) for v in default] if default else Parameter.Type.DOUBLE_ARRAY, desc).value
        value = [float(v) for v in (declared if declared is not None else default)]
        if length is not None and len(value) != length:
            raise InvalidParameterValueException(name, value, f"must have {length} elements")
        if not all(math.isfinite(v) for v in value):
            raise InvalidParameterValueException(name, value, "must be finite")
        return value

    def strs(self, name: str, default: Sequence[str], description: str, *,
             read_only: bool = False) -> list[str]:
        desc = ParameterDescriptor(description=description,
                                   type=ParameterType.PARAMETER_STRING_ARRAY, read_only=read_only)
        # An empty list has no inferable type (rclpy would make it a BYTE_ARRAY and refuse string
        # overrides): declare it by type, unset unless overridden.
        value = self._node.declare_parameter(name, list(default) if default else Parameter.Type.STRING_ARRAY,
                                             desc).value
        return [str(v) for v in (value if value is not None else default)]


def refuse_run_time_changes(node: Node, names: Sequence[str], reason: str) -> None:
    """Refuse changes of the parameters `names` once `node` runs (set_parameters answers
    unsuccessful with `reason`); setting the current value is accepted."""
    watched = set(names)

    def check(params) -> SetParametersResult:
        for p in params:
            if p.name in watched and p.value != node.get_parameter(p.name).value:
                return SetParametersResult(successful=False,
                                           reason=f"{p.name} cannot change at run time: {reason}")
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(check)
