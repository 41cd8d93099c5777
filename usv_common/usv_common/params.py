"""ROS parameters declared from the core's config dataclasses (usv_core.params), as Nav2 does:
each with a descriptor (description, unit, range, choices; read-only).

    config = declare_config(node, ControllerConfig)        # one parameter per field, sections dotted

Out-of-range numbers are refused by rclpy itself, at start (the node raises, naming the
parameter) and at run time (set_parameters returns the reason); NaN, choices and lengths are
refused here with the field's own check. Parameters rclpy declares itself (use_sim_time) cannot
be made read-only; a node whose behaviour a run-time change would break refuses it with
`refuse_run_time_changes`.
"""
from __future__ import annotations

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

from usv_core.params import ParamField, config_from_values, param, param_fields

_ROS_TYPES = {"bool": ParameterType.PARAMETER_BOOL, "int": ParameterType.PARAMETER_INTEGER,
              "float": ParameterType.PARAMETER_DOUBLE, "str": ParameterType.PARAMETER_STRING,
              "floats": ParameterType.PARAMETER_DOUBLE_ARRAY,
              "strs": ParameterType.PARAMETER_STRING_ARRAY}
_EMPTY_LIST_TYPES = {"floats": Parameter.Type.DOUBLE_ARRAY, "strs": Parameter.Type.STRING_ARRAY}


def descriptor(p: ParamField) -> ParameterDescriptor:
    """The read-only ROS descriptor of one parameter (description with its unit, range, choices)."""
    s = p.spec
    text = s.description + (f" ({s.unit})" if s.unit else "")
    if s.choices:
        text += f" (one of: {', '.join(s.choices)})"
    desc = ParameterDescriptor(description=text, type=_ROS_TYPES[p.kind], read_only=True,
                               additional_constraints=f"one of {list(s.choices)}" if s.choices else "")
    if p.kind == "float" and (s.lo is not None or s.hi is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(s.lo) if s.lo is not None else -1.0e300,
            to_value=float(s.hi) if s.hi is not None else 1.0e300, step=0.0)]
    if p.kind == "int" and (s.lo is not None or s.hi is not None):
        desc.integer_range = [IntegerRange(from_value=int(s.lo) if s.lo is not None else -(2 ** 63),
                                           to_value=int(s.hi) if s.hi is not None else 2 ** 63 - 1,
                                           step=1)]
    return desc


def declare_param(node: Node, p: ParamField):
    """Declare `p` on `node` and return its checked value (InvalidParameterValueException naming it)."""
    default = p.default
    if p.kind in _EMPTY_LIST_TYPES:
        # An empty list has no inferable type (rclpy would make it a BYTE_ARRAY and refuse
        # overrides): declare it by type, unset unless overridden.
        default = list(default) if default else _EMPTY_LIST_TYPES[p.kind]
    value = node.declare_parameter(p.name, default, descriptor(p)).value
    if value is None:
        value = p.default
    if isinstance(value, list) or p.kind in _EMPTY_LIST_TYPES:
        value = tuple(value)
    problem = p.spec.problem(p.kind, value)
    if problem is not None:
        raise InvalidParameterValueException(p.name, value, problem)
    return value


def declare_config(node: Node, cls, prefix: str = ""):
    """Declare every parameter of config class `cls` on `node` and return the config they give
    (its cross-field rules are the caller's `validate()`)."""
    values = {p.name: declare_param(node, p) for p in param_fields(cls, prefix)}
    return config_from_values(cls, values, prefix)


def vessel_config_param(use: str = ""):
    """The `vessel_config` field every node has (which vessel YAML to load; `use`: what this node
    takes from it)."""
    return param("", "Vessel YAML path (empty = the packaged default)" + (f"; {use}" if use else ""))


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
