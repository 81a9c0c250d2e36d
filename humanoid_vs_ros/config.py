"""
The package's configuration: the one locator of ``config/`` and declared parameters (ROS-free).

:func:`find_config` finds ``config/<relpath>``: the source tree first (an editable or in-place
checkout), then the installed ``share/humanoid_vs_ros`` (``ament_index_python`` when it is
importable, else ``<sys.prefix>/share``). Every loader of the package (node parameters, scenes,
experiments, ``vision.yaml``, ``wpg.yaml``) goes through it.

A parameter is declared once, by a :class:`ParamSpec`: name, type, description, unit, valid range
and default. Core dataclasses take their defaults from the specs and validate with them; node
modules declare the same specs on their rclpy node (:mod:`humanoid_vs_ros.ros.params`), and
``config/<node>.yaml`` is generated from them (:func:`params_yaml`, ``python -m
humanoid_vs_ros.tools.node_params``). Files are parsed with ``yaml.safe_load`` (data only);
any violation raises :class:`~humanoid_vs_ros.errors.InvalidParameterError` naming the node,
the parameter, the value and the valid range.
"""

from dataclasses import dataclass
import math
import os
from pathlib import Path
import sys
from typing import Any, Iterable, Iterator, Mapping

from humanoid_vs_ros.errors import InvalidParameterError
import yaml

PACKAGE = 'humanoid_vs_ros'
KINDS = ('float', 'int', 'bool', 'str', 'float_list', 'str_list')
#: parameters every node accepts besides its specs (declared by rclpy and the lockstep)
COMMON_PARAMS = ('use_sim_time', 'lockstep_await', 'lockstep_schedule', 'lockstep_mode')


def _ament_share() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE)) / 'config'
    except (ImportError, LookupError, ValueError, OSError):  # no ament index here
        return None


def config_dirs() -> Iterator[Path]:
    """Yield the candidate ``config`` directories: source tree, then the installed share."""
    yield Path(__file__).resolve().parents[1] / 'config'
    share = _ament_share()
    if share is not None:
        yield share
    yield Path(sys.prefix) / 'share' / PACKAGE / 'config'


def find_config(relpath: str) -> Path:
    """Return the path of ``config/<relpath>`` (file or directory) or raise FileNotFoundError."""
    tried = []
    for d in config_dirs():
        path = d / relpath
        if path.exists():
            return path
        tried.append(str(d))
    raise FileNotFoundError(f'config file {relpath!r} not found (looked in {tried})')


@dataclass(frozen=True)
class ParamSpec:
    """
    One declared parameter: ``name``, ``kind``, ``description``, ``unit``, range and ``default``.

    ``kind`` is one of :data:`KINDS`. ``low``/``high`` bound numeric values (every element for
    float_list); ``low_open`` makes the lower bound strict. ``choices`` restricts str values;
    ``length`` fixes the length of a float_list. ``default`` must itself be valid.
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
    default: Any = None

    def __post_init__(self) -> None:
        """Check the spec itself (programming errors, not user input)."""
        if self.kind not in KINDS:
            raise InvalidParameterError(
                f'ParamSpec {self.name!r}: kind must be in {list(KINDS)}, got {self.kind!r}')
        if self.default is not None:
            default = self.validate(self.default, 'default of ')
            object.__setattr__(self, 'default', tuple(default) if isinstance(default, list)
                               else default)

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

    def default_value(self) -> Any:
        """Return the default as a node parameter value (lists as lists)."""
        return list(self.default) if isinstance(self.default, tuple) else self.default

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


def spec_table(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """Return ``{name: spec}``; raise on a name declared twice (a programming error)."""
    out: dict[str, ParamSpec] = {}
    for s in specs:
        if s.name in out:
            raise InvalidParameterError(f'parameter {s.name!r} declared twice')
        out[s.name] = s
    return out


def defaults(specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Return ``{name: default}`` of the specs (lists as lists)."""
    return {s.name: s.default_value() for s in specs}


def validate_params(specs: Iterable[ParamSpec], values: Mapping[str, Any],
                    node_name: str = '', require_all: bool = True) -> dict[str, Any]:
    """
    Validate a name -> value mapping against specs (unknown names are errors).

    Returns the coerced values. ``require_all`` demands a value for every spec.
    ``use_sim_time`` and the lockstep parameters (:data:`COMMON_PARAMS`) are accepted for every
    node.
    """
    where = f'{node_name}.' if node_name else ''
    by_name = spec_table(specs)
    unknown = sorted(set(values) - set(by_name) - set(COMMON_PARAMS))
    if unknown:
        raise InvalidParameterError(
            f'unknown parameter(s) {[where + u for u in unknown]}; '
            f'known: {sorted(by_name)}')
    out = {}
    for spec in by_name.values():
        if spec.name not in values:
            if require_all:
                raise InvalidParameterError(f'parameter {where + spec.name!r} has no value; '
                                            f'valid range: {spec.range_text()}')
            continue
        out[spec.name] = spec.validate(values[spec.name], where)
    if 'use_sim_time' in values:
        out['use_sim_time'] = bool(values['use_sim_time'])
    for key in ('lockstep_await', 'lockstep_schedule'):
        if key in values:
            names = values[key]
            if not isinstance(names, (list, tuple)) or not all(isinstance(x, str) for x in names):
                raise InvalidParameterError(f'parameter {where}{key} must be a list of strings, '
                                            f'got {names!r}')
            out[key] = list(names)
    if 'lockstep_mode' in values:
        if values['lockstep_mode'] not in ('lockstep', 'realtime'):
            raise InvalidParameterError(f'parameter {where}lockstep_mode = '
                                        f'{values["lockstep_mode"]!r}; valid: lockstep, realtime')
        out['lockstep_mode'] = values['lockstep_mode']
    return out


def load_yaml(path: str | os.PathLike, what: str = 'file') -> Any:
    """Return the data of a YAML file (``yaml.safe_load``); InvalidParameterError if unreadable."""
    try:
        return yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except OSError as exc:
        raise InvalidParameterError(f'{what} {path}: {exc}') from None
    except yaml.YAMLError as exc:
        raise InvalidParameterError(f'{path}: not valid YAML: {exc}') from None


def load_yaml_params(path: str | os.PathLike, node_name: str) -> dict[str, Any]:
    """
    Return ``<node_name>.ros__parameters`` of a ROS 2 parameter YAML, parsed as data.

    Accepts the ``/**`` wildcard section too (merged first, node section wins). Raises
    InvalidParameterError when the file is not a mapping in that layout.
    """
    data = load_yaml(path) or {}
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


def dump_params_file(path: str | os.PathLike, node_name: str, values: Mapping[str, Any]) -> None:
    """Write a ROS 2 params YAML for one node (floats stay floats, so rcl keeps their type)."""
    data = {node_name: {'ros__parameters': dict(values)}}
    Path(path).write_text(yaml.safe_dump(data, sort_keys=True), encoding='utf-8')


def _yaml_value(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=1000).strip()
    return text[:-4].strip() if text.endswith('\n...') or text.endswith(' ...') else text


def params_yaml(node_name: str, specs: Iterable[ParamSpec], title: str,
                use_sim_time: bool = True) -> str:
    """
    Return the ``config/<node>.yaml`` text of a node: every spec's default, unit and range.

    ``title`` is the one-line header (what the node is). The file is generated from the specs,
    so it never disagrees with them; edit the specs, not the file.
    """
    lines = [f'# {title}',
             f"# Generated from the node's parameter specs by `python -m {PACKAGE}.tools."
             'node_params`: edit the specs, not this file.',
             f'{node_name}:', '  ros__parameters:']
    rows = [('use_sim_time', _yaml_value(use_sim_time),
             'follow /clock [-]' if use_sim_time else 'a clock master keeps wall time [-]', None)]
    for s in specs:
        rng = s.range_text()
        if s.unit and rng.endswith(' ' + s.unit):
            rng = rng[:-len(s.unit) - 1]
        note = f'{s.description} [{s.unit or "-"}]'
        if not rng.startswith('any'):
            note += f', {rng}'
        value = s.default_value()
        text = _yaml_value(value)
        block = None
        if isinstance(value, list) and len(text) > 48:
            block = [f'      - {_yaml_value(v)}' for v in value]
        rows.append((s.name, text, note, block))
    width = max(len(f'{k}: {v}') for k, v, _, b in rows if b is None)
    for key, value, note, block in rows:
        if block is None:
            lines.append(f'    {f"{key}: {value}".ljust(width)}  # {note}')
        else:
            lines += [f'    # {note}', f'    {key}:'] + block
    return '\n'.join(lines) + '\n'
