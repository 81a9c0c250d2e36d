"""
Declared parameters on an rclpy node: descriptors from :class:`~humanoid_vs_ros.config.ParamSpec`.

:func:`setup_node_params` declares every spec of a node with a read-only ``ParameterDescriptor``
(description with unit, type, range) and the spec's default, lets ``--ros-args -p`` /
``--params-file`` override it, and validates the effective values: a bad configuration fails at
start-up with :class:`~humanoid_vs_ros.errors.InvalidParameterError` naming the node, the
parameter and the valid range, never later. Parameters are read-only after start-up: nodes
build frozen core dataclasses from them once.
"""

from typing import Iterable

from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidParameterError
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
import rclpy.exceptions
from rclpy.parameter import Parameter

_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE,
    'int': ParameterType.PARAMETER_INTEGER,
    'bool': ParameterType.PARAMETER_BOOL,
    'str': ParameterType.PARAMETER_STRING,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a spec: description with unit, type, range, read-only."""
    desc = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind], read_only=True,
        description=f'{spec.description} [{spec.unit or "-"}]',
        additional_constraints=f'valid: {spec.range_text()}')
    if spec.low is not None and spec.high is not None and not spec.low_open:
        if spec.kind == 'int':
            desc.integer_range = [IntegerRange(
                from_value=int(spec.low), to_value=int(spec.high), step=1)]
        elif spec.kind == 'float':
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return desc


def declare_parameters(node, specs: Iterable[ParamSpec]) -> dict:
    """
    Declare every spec on ``node`` (default: the spec's) and return the validated values.

    Command-line / params-file overrides win over the defaults. Raises InvalidParameterError
    naming the node, parameter and valid range on any type or range violation.
    """
    where = f'{node.get_name()}.'
    out = {}
    for spec in specs:
        default = spec.default_value()
        typed_empty = isinstance(default, list) and not default
        if typed_empty:
            # An empty list has no ROS type; declare it statically typed and uninitialised.
            default = Parameter.Type.STRING_ARRAY if spec.kind == 'str_list' else \
                Parameter.Type.DOUBLE_ARRAY
        try:
            param = node.declare_parameter(spec.name, default, descriptor(spec))
            if typed_empty and param.type_ == Parameter.Type.NOT_SET:
                out[spec.name] = []
                continue
        except (rclpy.exceptions.InvalidParameterTypeException,
                rclpy.exceptions.InvalidParameterValueException,
                rclpy.exceptions.ParameterUninitializedException) as exc:
            raise InvalidParameterError(
                f'parameter {where + spec.name!r}: {exc}; valid range: {spec.range_text()}'
            ) from None
        out[spec.name] = spec.validate(param.value, where)
    return out


def setup_node_params(node, specs: Iterable[ParamSpec], use_sim_time: bool = True) -> dict:
    """
    Declare ``specs`` on ``node`` and return the validated values.

    Also sets ``use_sim_time`` to ``use_sim_time`` unless it was given on the command line /
    params file (nodes follow ``/clock``; a clock master keeps wall time).
    """
    overrides = getattr(node, '_parameter_overrides', {})
    if 'use_sim_time' not in overrides:
        node.set_parameters([Parameter('use_sim_time', value=use_sim_time)])
    return declare_parameters(node, specs)
