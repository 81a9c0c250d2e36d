"""
Node parameters: YAML defaults (parsed as data), declared descriptors, start-up validation.

A node module lists its parameters as a tuple of :class:`ParamSpec` (type, description, unit,
valid range). The default *values* live in ``config/<node>.yaml`` in the standard ROS 2 layout::

    <node_name>:
      ros__parameters:
        gain: 0.5   # description [unit]

:func:`load_yaml_params` parses that file with ``yaml.safe_load`` (no evaluation of content) and
:func:`declare_parameters` declares every spec on a node with a ``ParameterDescriptor`` carrying
the description, unit and range, then validates the effective values (YAML defaults overridden by
``--ros-args -p`` / ``--params-file``). Any violation raises
:class:`humanoid_vs_ros.errors.InvalidParameterError` whose message names the node, the parameter,
the offending value and the valid range, so a bad configuration fails at start-up, never later.
Parameters are read-only after start-up: nodes build frozen core dataclasses from them once.
"""

from dataclasses import dataclass
import math
import os
from pathlib import Path
from typing import Any, Mapping

from humanoid_vs_ros.errors import InvalidParameterError
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
import rclpy.exceptions
from rclpy.parameter import Parameter
import yaml

PACKAGE = 'humanoid_vs_ros'

_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE,
    'int': ParameterType.PARAMETER_INTEGER,
    'bool': ParameterType.PARAMETER_BOOL,
    'str': ParameterType.PARAMETER_STRING,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
}


@dataclass(frozen=True)
class ParamSpec:
    """
    One declared parameter.

    ``kind`` is one of float, int, bool, str, float_list, str_list. ``low``/``high`` bound
    numeric values (every element for float_list); ``low_open`` makes the lower bound strict.
    ``choices`` restricts str values; ``length`` fixes the length of a float_list.
    """

    name: str
    kind: str
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None

    def __post_init__(self) -> None:
        """Check the spec itself (programming errors, not user input)."""
        if self.kind not in _TYPES:
            raise InvalidParameterError(
                f'ParamSpec {self.name!r}: kind must be in {sorted(_TYPES)}, got {self.kind!r}')

    def range_text(self) -> str:
        """Human-readable valid range, e.g. ``(0, 10] s`` or ``one of ['a', 'b']``."""
        if self.choices:
            return f'one of {list(self.choices)}'
        if self.kind in ('bool', 'str', 'str_list'):
            return f'any {self.kind}'
        lo = '-inf' if self.low is None else f'{self.low:g}'
        hi = '+inf' if self.high is None else f'{self.high:g}'
        left = '(' if self.low_open or self.low is None else '['
        right = ']' if self.high is not None else ')'
        text = f'{left}{lo}, {hi}{right}'
        if self.length is not None:
            text = f'{self.length} values each in {text}'
        return f'{text} {self.unit}'.strip()

    def descriptor(self) -> ParameterDescriptor:
        """Return the ROS descriptor: description with unit, type, range, read-only."""
        desc = ParameterDescriptor(
            name=self.name, type=_TYPES[self.kind], read_only=True,
            description=f'{self.description} [{self.unit or "-"}]',
            additional_constraints=f'valid: {self.range_text()}')
        if self.low is not None and self.high is not None and not self.low_open:
            if self.kind == 'int':
                desc.integer_range = [IntegerRange(
                    from_value=int(self.low), to_value=int(self.high), step=1)]
            elif self.kind == 'float':
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(self.low), to_value=float(self.high), step=0.0)]
        return desc

    def coerce(self, value: Any, where: str = '') -> Any:
        """
        Return ``value`` converted to this spec's Python type, or raise naming the parameter.

        Integers are accepted for float parameters (YAML ``1`` means ``1.0``).
        """
        label = f'{where}{self.name}'

        def fail(why: str) -> InvalidParameterError:
            return InvalidParameterError(
                f'parameter {label!r} = {value!r}: {why}; valid range: {self.range_text()}')

        if self.kind == 'float':
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise fail('expected a number')
            return float(value)
        if self.kind == 'int':
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail('expected an integer')
            return int(value)
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise fail('expected true or false')
            return value
        if self.kind == 'str':
            if not isinstance(value, str):
                raise fail('expected a string')
            return value
        if not isinstance(value, (list, tuple)):
            raise fail('expected a list')
        if self.kind == 'float_list':
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
                raise fail('expected a list of numbers')
            return [float(v) for v in value]
        if any(not isinstance(v, str) for v in value):
            raise fail('expected a list of strings')
        return list(value)

    def validate(self, value: Any, where: str = '') -> Any:
        """Coerce and range-check ``value``; return it or raise InvalidParameterError."""
        value = self.coerce(value, where)
        label = f'{where}{self.name}'

        def fail(why: str) -> InvalidParameterError:
            return InvalidParameterError(
                f'parameter {label!r} = {value!r}: {why}; valid range: {self.range_text()}')

        if self.choices and value not in self.choices:
            raise fail('not an allowed value')
        numbers = value if self.kind == 'float_list' else [value] if self.kind in (
            'float', 'int') else []
        if self.length is not None and self.kind == 'float_list' and len(value) != self.length:
            raise fail(f'expected {self.length} values')
        for x in numbers:
            if not math.isfinite(x):
                raise fail('not finite')
            if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
                raise fail('below the valid range')
            if self.high is not None and x > self.high:
                raise fail('above the valid range')
        return value


def find_config(relpath: str) -> Path:
    """Return the path of ``config/<relpath>`` (source tree first, then the installed share)."""
    here = Path(__file__).resolve().parents[2] / 'config' / relpath
    if here.exists():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config' / relpath
        if share.exists():
            return share
    except (ImportError, LookupError, ValueError):
        pass
    raise FileNotFoundError(f'config file {relpath!r} not found (looked in {here.parent})')


def load_yaml_params(path: str | os.PathLike, node_name: str) -> dict[str, Any]:
    """
    Return ``<node_name>.ros__parameters`` of a ROS 2 parameter YAML, parsed as data.

    Accepts the ``/**`` wildcard section too (merged first, node section wins). Raises
    InvalidParameterError when the file is not a mapping in that layout.
    """
    text = Path(path).read_text(encoding='utf-8')
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise InvalidParameterError(f'{path}: not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise InvalidParameterError(f'{path}: top level must be a mapping of node names')
    merged: dict[str, Any] = {}
    for key in ('/**', node_name, '/' + node_name):
        section = data.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(
                section.get('ros__parameters', {}), dict):
            raise InvalidParameterError(
                f'{path}: section {key!r} must contain a ros__parameters mapping')
        merged.update(section.get('ros__parameters') or {})
    return merged


def validate_params(specs: tuple[ParamSpec, ...], values: Mapping[str, Any],
                    node_name: str = '', require_all: bool = True) -> dict[str, Any]:
    """
    Validate a name -> value mapping against specs (unknown names are errors).

    Returns the coerced values. ``require_all`` demands a value for every spec.
    """
    where = f'{node_name}.' if node_name else ''
    by_name = {s.name: s for s in specs}
    unknown = sorted(set(values) - set(by_name) - {'use_sim_time', 'lockstep_await'})
    if unknown:
        raise InvalidParameterError(
            f'unknown parameter(s) {[where + u for u in unknown]}; '
            f'known: {sorted(by_name)}')
    out = {}
    for spec in specs:
        if spec.name not in values:
            if require_all:
                raise InvalidParameterError(f'parameter {where + spec.name!r} has no value; '
                                            f'valid range: {spec.range_text()}')
            continue
        out[spec.name] = spec.validate(values[spec.name], where)
    if 'use_sim_time' in values:
        out['use_sim_time'] = bool(values['use_sim_time'])
    if 'lockstep_await' in values:
        # declared by humanoid_vs_ros.ros.lockstep on every participant, not by the node's SPECS
        names = values['lockstep_await']
        if not isinstance(names, (list, tuple)) or not all(isinstance(x, str) for x in names):
            raise InvalidParameterError(f'parameter {where}lockstep_await must be a list of '
                                        f'node names, got {names!r}')
        out['lockstep_await'] = list(names)
    return out


def default_params(specs: tuple[ParamSpec, ...], config_name: str,
                   node_name: str | None = None) -> dict[str, Any]:
    """Load and validate the defaults of ``config/<config_name>.yaml`` for ``node_name``."""
    node_name = node_name or config_name
    values = load_yaml_params(find_config(config_name + '.yaml'), config_name)
    return validate_params(specs, values, node_name)


def declare_parameters(node, specs: tuple[ParamSpec, ...],
                       defaults: Mapping[str, Any]) -> dict[str, Any]:
    """
    Declare every spec on ``node`` (default from ``defaults``) and return validated values.

    Command-line / params-file overrides win over ``defaults``. Raises InvalidParameterError naming
    the node, parameter and valid range on any type or range violation.
    """
    where = f'{node.get_name()}.'
    out = {}
    for spec in specs:
        default = defaults.get(spec.name)
        typed_empty = isinstance(default, list) and not default
        if typed_empty:
            # An empty list has no ROS type; declare it statically typed and uninitialised.
            default = Parameter.Type.STRING_ARRAY if spec.kind == 'str_list' else \
                Parameter.Type.DOUBLE_ARRAY
        try:
            param = node.declare_parameter(spec.name, default, spec.descriptor())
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


def dump_params_file(path: str | os.PathLike, node_name: str, values: Mapping[str, Any]) -> None:
    """Write a ROS 2 params YAML for one node (floats stay floats, so rcl keeps their type)."""
    data = {node_name: {'ros__parameters': dict(values)}}
    Path(path).write_text(yaml.safe_dump(data, sort_keys=True), encoding='utf-8')
