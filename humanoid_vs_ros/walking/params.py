"""
Parameters of the walking pattern generator and their loader from ``config/wpg.yaml``.

Decision: the parameters that belong to the robot (CoM height, gait timing, step limits, standing
spacing, foot outline) come from its profile (``walking`` and ``feet.outline_left`` of
``config/robots/<robot>.yaml``); ``config/wpg.yaml`` holds the rest, and a value given there
overrides the profile's. The dataclass defaults are those of the default robot profile and of
``config/wpg.yaml`` (a test checks it). Durations are in seconds and must be whole multiples of
the sampling period, which must itself be a whole multiple of the control period: the gait
changes phase only at re-plan instants.
"""

from dataclasses import dataclass, fields
from functools import cached_property
import math
from pathlib import Path
from typing import Optional

from humanoid_vs_ros.config import find_config, ParamSpec
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile, RobotProfile
from humanoid_vs_ros.walking.limits import WalkingLimits
import yaml

NODE_NAME = 'walking_generator'
#: The walking generator's parameter file, a parameter of every node that needs the walker's
#: model (the walking generator itself, the arbiter's walking limits).
WPG_CONFIG_SPEC = ParamSpec('wpg_config', 'str', 'walking generator parameter file (empty: '
                            'config/wpg.yaml)', default='')
_INT_FIELDS = ('horizon', 'n_footsteps', 'qp_max_iter', 'solver_failure_limit')
_BOOL_FIELDS = ('qp_polish', 'qp_preconditioner')
_ROBOT = load_profile().walking_params()
#: Gravity g of the cart-table model (m/s^2), the default of ``gravity``.
GRAVITY = 9.81


def _check(name: str, value: float, low: float, high: float, *, open_low: bool = False) -> None:
    """Raise InvalidParameterError unless ``low (<|<=) value <= high`` and finite."""
    ok = math.isfinite(value) and value <= high and (value > low if open_low else value >= low)
    if not ok:
        bracket = '(' if open_low else '['
        raise InvalidParameterError(
            f'{name} = {value!r} outside the valid range {bracket}{low}, {high}]')


def _ticks(name: str, duration: float, period: float) -> int:
    """Return ``duration / period`` if it is a whole number, else raise InvalidParameterError."""
    ratio = duration / period
    n = int(round(ratio))
    if abs(ratio - n) > 1e-6 or n < 1:
        raise InvalidParameterError(
            f'{name} = {duration!r} must be a positive whole multiple of {period!r} s')
    return n


@dataclass(frozen=True)
class WPGParams:
    """
    Walking pattern generator parameters (SI units), as documented in their files.

    Each field is described in ``config/wpg.yaml`` or in a profile's ``walking`` section.
    ``foot_x_min``, ``foot_x_max``, ``foot_y_min``, ``foot_y_max``: the left foot's outline in
    its sole frame (m), the right one mirrors y; the ZMP constraints use it.
    """

    control_period: float = 0.01
    sampling_period: float = 0.1
    horizon: int = 16
    n_footsteps: int = 2
    com_height: float = _ROBOT['com_height']
    gravity: float = GRAVITY
    single_support: float = _ROBOT['single_support']
    double_support: float = _ROBOT['double_support']
    start_duration: float = _ROBOT['start_duration']
    freeze_time: float = 0.2
    velocity_window: float = 1.4
    alpha: float = 1e-5
    beta: float = 1.0
    gamma: float = 1.0
    footstep_regularization: float = 1e-2
    zmp_margin: float = 0.01
    step_forward_min: float = _ROBOT['step_forward_min']
    step_forward_max: float = _ROBOT['step_forward_max']
    step_lateral_min: float = _ROBOT['step_lateral_min']
    step_lateral_max: float = _ROBOT['step_lateral_max']
    step_turn_max: float = _ROBOT['step_turn_max']
    foot_spacing: float = _ROBOT['foot_spacing']
    foot_x_min: float = _ROBOT['foot_x_min']
    foot_x_max: float = _ROBOT['foot_x_max']
    foot_y_min: float = _ROBOT['foot_y_min']
    foot_y_max: float = _ROBOT['foot_y_max']
    swing_height: float = 0.02
    capability_factor: float = 0.9
    zero_velocity_threshold: float = 1e-4
    qp_eps_abs: float = 1e-10
    qp_max_iter: int = 1000
    qp_polish: bool = False
    qp_duality_gap: float = 1e-10
    qp_mu_in: float = 1e-6
    qp_rho: float = 1e-9
    qp_preconditioner: bool = False
    solver_failure_limit: int = 5

    def __post_init__(self):
        """Validate every field; raise InvalidParameterError naming the first bad one."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _BOOL_FIELDS:
                if not isinstance(value, bool):
                    raise InvalidParameterError(f'{f.name} = {value!r} must be true or false')
            elif f.name in _INT_FIELDS:
                if not isinstance(value, int) or isinstance(value, bool):
                    raise InvalidParameterError(f'{f.name} = {value!r} must be an integer')
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidParameterError(f'{f.name} = {value!r} must be a number')
        _check('control_period', self.control_period, 0.0, 0.1, open_low=True)
        _check('sampling_period', self.sampling_period, 0.0, 1.0, open_low=True)
        _ticks('sampling_period', self.sampling_period, self.control_period)
        _check('horizon', self.horizon, 2, 200)
        _check('n_footsteps', self.n_footsteps, 1, 10)
        _check('com_height', self.com_height, 0.0, 2.0, open_low=True)
        _check('gravity', self.gravity, 0.0, 100.0, open_low=True)
        _check('single_support', self.single_support, 0.0, 5.0, open_low=True)
        _check('double_support', self.double_support, 0.0, 5.0, open_low=True)
        _check('start_duration', self.start_duration, 0.0, 5.0, open_low=True)
        for name in ('single_support', 'double_support', 'start_duration'):
            _ticks(name, getattr(self, name), self.sampling_period)
        _check('freeze_time', self.freeze_time, 0.0, self.single_support - self.sampling_period)
        if self.freeze_time > 0.0:
            _ticks('freeze_time', self.freeze_time, self.sampling_period)
        _check('velocity_window', self.velocity_window, 0.0,
               self.horizon * self.sampling_period)
        _ticks('velocity_window', self.velocity_window, self.sampling_period)
        _check('alpha', self.alpha, 0.0, 1e6, open_low=True)
        _check('beta', self.beta, 0.0, 1e6)
        _check('gamma', self.gamma, 0.0, 1e6)
        _check('footstep_regularization', self.footstep_regularization, 0.0, 1e6, open_low=True)
        _check('foot_x_min', self.foot_x_min, -0.5, 0.0, open_low=True)
        _check('foot_x_max', self.foot_x_max, 0.0, 0.5, open_low=True)
        _check('foot_y_min', self.foot_y_min, -0.5, 0.0, open_low=True)
        _check('foot_y_max', self.foot_y_max, 0.0, 0.5, open_low=True)
        x0, x1, y0, y1 = self.foot_outline
        half = min(x1 - x0, 2.0 * min(-y0, y1)) / 2.0
        _check('zmp_margin', self.zmp_margin, 0.0, 0.9 * half)
        _check('step_forward_min', self.step_forward_min, -0.5, 0.0)
        _check('step_forward_max', self.step_forward_max, 0.0, 0.5, open_low=True)
        _check('step_lateral_min', self.step_lateral_min, 0.0, 0.5, open_low=True)
        _check('step_lateral_max', self.step_lateral_max, self.step_lateral_min, 0.5,
               open_low=True)
        _check('step_turn_max', self.step_turn_max, 0.0, math.pi / 2.0, open_low=True)
        _check('foot_spacing', self.foot_spacing, self.step_lateral_min, self.step_lateral_max)
        _check('swing_height', self.swing_height, 0.0, 0.2)
        _check('capability_factor', self.capability_factor, 0.0, 1.0, open_low=True)
        _check('zero_velocity_threshold', self.zero_velocity_threshold, 0.0, 0.1)
        _check('qp_eps_abs', self.qp_eps_abs, 0.0, 1e-3, open_low=True)
        _check('qp_max_iter', self.qp_max_iter, 1, 1_000_000)
        _check('qp_duality_gap', self.qp_duality_gap, 0.0, 1e-3, open_low=True)
        _check('qp_mu_in', self.qp_mu_in, 0.0, 1.0, open_low=True)
        _check('qp_rho', self.qp_rho, 0.0, 1.0, open_low=True)
        _check('solver_failure_limit', self.solver_failure_limit, 1, 10_000)

    @property
    def foot_outline(self) -> tuple:
        """Return the left foot's ``(x_min, x_max, y_min, y_max)`` in its sole frame, m."""
        return (self.foot_x_min, self.foot_x_max, self.foot_y_min, self.foot_y_max)

    @cached_property
    def ticks_per_sample(self) -> int:
        """Control ticks per sampling period (re-plan every this many ``step`` calls)."""
        return _ticks('sampling_period', self.sampling_period, self.control_period)

    @cached_property
    def n_single(self) -> int:
        """Single-support duration in sampling periods."""
        return _ticks('single_support', self.single_support, self.sampling_period)

    @cached_property
    def n_double(self) -> int:
        """Double-support duration in sampling periods."""
        return _ticks('double_support', self.double_support, self.sampling_period)

    @cached_property
    def n_start(self) -> int:
        """Start (weight transfer) duration in sampling periods."""
        return _ticks('start_duration', self.start_duration, self.sampling_period)

    @cached_property
    def n_velocity_window(self) -> int:
        """Velocity averaging window in sampling periods."""
        return _ticks('velocity_window', self.velocity_window, self.sampling_period)

    @cached_property
    def n_freeze(self) -> int:
        """Return the sampling periods before landing with a frozen swing target."""
        return int(round(self.freeze_time / self.sampling_period))

    @cached_property
    def step_period(self) -> float:
        """Duration of one step (single + double support), s."""
        return self.single_support + self.double_support

    @cached_property
    def limits(self) -> WalkingLimits:
        """Return the walker's velocity limits from these step limits, see walking.limits."""
        return WalkingLimits.from_params(self)


def default_config_path() -> Optional[Path]:
    """Locate ``wpg.yaml`` (:func:`humanoid_vs_ros.config.find_config`), None if absent."""
    try:
        return find_config('wpg.yaml')
    except FileNotFoundError:
        return None


def params_from_dict(values: dict, profile: RobotProfile | None = None) -> WPGParams:
    """
    Build WPGParams from a ``ros__parameters`` mapping over a robot's defaults.

    ``profile``: the robot whose walking defaults fill what ``values`` leaves out (None: the
    default robot). Unknown names are rejected.
    """
    if not isinstance(values, dict):
        raise InvalidParameterError(f'ros__parameters must be a mapping, got {type(values)}')
    known = {f.name for f in fields(WPGParams)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InvalidParameterError(f'unknown walking generator parameter(s): {unknown}')
    converted = {}
    for name, value in values.items():
        if (name not in _INT_FIELDS + _BOOL_FIELDS and isinstance(value, int)
                and not isinstance(value, bool)):
            value = float(value)
        converted[name] = value
    robot = (profile or load_profile()).walking_params()
    return WPGParams(**{**robot, **converted})


def load_wpg_params(path=None, node_name: str = NODE_NAME,
                    profile: RobotProfile | None = None) -> WPGParams:
    """
    Parse ``<node_name>: ros__parameters: {...}`` from the YAML file (default: wpg.yaml).

    ``profile``: the robot whose walking defaults the file's values complete (None: default).
    """
    path = default_config_path() if path is None else Path(path)
    if path is None:
        raise InvalidParameterError('config/wpg.yaml not found; pass its path')
    with open(path, 'r', encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    try:
        values = document[node_name]['ros__parameters']
    except (KeyError, TypeError):
        raise InvalidParameterError(
            f'{path}: expected "{node_name}: ros__parameters:" at the top level') from None
    return params_from_dict(values, profile)
