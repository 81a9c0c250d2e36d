"""
Robot profiles: the numbers and names of one robot, loaded by name from ``config/robots``.

Decision: a profile is data, one YAML file per robot (``config/robots/<name>.yaml``, installed
with the other config files), read once into the frozen :class:`RobotProfile` and validated here;
code that differs between robots (an MJCF generator, a leg IK) is chosen by a name the profile
gives (``mjcf``, ``ik``). Nothing outside ``robot/`` names a robot: it takes a profile, or the
``robot`` parameter (:data:`ROBOT_SPEC`) whose default is :data:`DEFAULT_ROBOT`.

Frames (used across the package):
  * world: z up, x forward of the robot's initial pose, y to its left (REP-103).
  * base (robot frame ``F`` of the walking task): origin on the ground between the feet, x forward,
    y left, z up; its yaw is the trunk yaw. ``/cmd_vel`` is expressed in this frame.
  * sole frame of a foot: origin at the ankle joint's vertical projection onto the sole's bottom
    face, axes aligned with the foot (x toward the toes). Foot poses in the walking interface are
    sole frames.
"""

from dataclasses import dataclass, field
from functools import lru_cache
import math

from humanoid_vs_ros.config import config_dirs, find_config, ParamSpec
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np
import yaml

#: The robot of every default (the experiments of the paper).
DEFAULT_ROBOT = 'nao'
#: Where a profile's MJCF comes from: built by :mod:`humanoid_vs_ros.robot.model`, or a file of an
#: installed package (``model_file``) loaded by :mod:`humanoid_vs_ros.robot.model_file`.
MJCF_KINDS = ('generated', 'file')
#: Keys of a profile's ``walking`` section (defaults of WPGParams fields of the same name).
WALKING_KEYS = ('com_height', 'single_support', 'double_support', 'start_duration',
                'step_forward_min', 'step_forward_max', 'step_lateral_min', 'step_lateral_max',
                'step_turn_max', 'foot_spacing')


@dataclass(frozen=True)
class CameraSpec:
    """
    One robot camera: MJCF ``name``, pose in the head frame, image size and fields of view.

    ``in_head`` (3,) m; ``pitch`` downward pitch (rad); ``hfov``/``vfov`` (rad, from the file's
    degrees with ``np.deg2rad``); ``depth_range`` (min, max) m for a depth camera, else None.
    """

    name: str
    in_head: tuple
    pitch: float
    width: int
    height: int
    hfov: float
    vfov: float
    depth_range: tuple | None = None


def camera_xyaxes(pitch_down: float) -> tuple:
    """Return MJCF ``xyaxes`` (6,) of a camera looking along its body's +x, pitched down (rad)."""
    s, c = math.sin(pitch_down), math.cos(pitch_down)
    return (0.0, -1.0, 0.0, s, 0.0, c)


@dataclass(frozen=True)
class LegKinematics:
    """Leg dimensions in the torso frame (m): hip offset, the left hip-yaw axis (3,), lengths."""

    hip_offset_y: float
    hip_offset_z: float
    hip_yaw_pitch_axis_left: tuple
    thigh_length: float
    tibia_length: float
    foot_height: float


@dataclass(frozen=True)
class ModelFile:
    """
    An MJCF file shipped by an installed Python package (``mjcf: file`` profiles).

    ``package`` the import name, ``path`` the file below the package directory, ``install`` the
    pip requirement to name when the package is missing. What the package adds to the file
    (:mod:`humanoid_vs_ros.robot.model_file`): a sole site at ``sole_in_foot`` (3,) m in each
    foot body, and the cameras of the profile that the file lacks, in ``head_body``.
    """

    package: str
    path: str
    install: str
    sole_in_foot: tuple
    head_body: str


@dataclass(frozen=True)
class RobotProfile:
    """
    A robot as the package sees it (fields as in ``config/robots/nao.yaml``).

    Joint vectors are in :attr:`all_joints` order (left leg, right leg, head). ``limits`` maps a
    joint name to (lower, upper, effort, velocity); ``coupled`` a follower joint to its leader.
    ``held`` maps a joint outside the vectors (an arm joint) to the angle its servo holds (rad);
    ``actuator_suffix``: a joint's actuator is named ``joint + actuator_suffix``.
    ``foot_outline_left`` is (x_min, x_max, y_min, y_max) of the left sole (m); ``foot_geoms``
    maps a side to the tuple of its sole geoms; ``fsr_left`` maps an FSR name to its (x, y) in
    the left sole frame; ``walking`` holds the walking generator's robot defaults
    (:data:`WALKING_KEYS`). ``legs`` and the body numbers are those of the generated model
    (None / empty for ``mjcf: file``, whose numbers are the file's); ``model_file`` is the file
    of an ``mjcf: file`` profile. ``static_feedforward``: servo targets get the static torque
    over the servo stiffness (:mod:`humanoid_vs_ros.robot.feedforward`).
    ``own_camera_hidden_groups``: MJCF geom groups the robot's own cameras render without (its
    visual meshes, out of their view; other cameras show them).
    """

    name: str
    mjcf: str
    ik: str
    root_body: str
    root_joint: str
    left_leg: tuple
    right_leg: tuple
    head_joints: tuple
    coupled: dict
    limits: dict
    legs: LegKinematics
    neck_offset_z: float
    shoulder_offset: tuple
    masses: dict
    paired: tuple
    cameras: dict
    foot_outline_left: tuple
    foot_geoms: dict
    foot_bodies: dict
    sole_sites: dict
    fsr_left: dict
    pattern_mount: tuple
    walking: dict
    held: dict = field(default_factory=dict)
    actuator_suffix: str = ''
    model_file: ModelFile | None = None
    static_feedforward: bool = False
    own_camera_hidden_groups: tuple = ()

    def actuator(self, joint: str) -> str:
        """Return the name of ``joint``'s actuator."""
        return joint + self.actuator_suffix

    @property
    def all_joints(self) -> tuple:
        """Every joint of the joint vectors: left leg, right leg, head."""
        return self.left_leg + self.right_leg + self.head_joints

    @property
    def actuated_joints(self) -> tuple:
        """Joints with an actuator (named as the joint): all but the coupled followers."""
        return tuple(n for n in self.all_joints if n not in self.coupled)

    @property
    def leg_target_joints(self) -> tuple:
        """Joints the walking generator drives: the actuated leg joints."""
        return tuple(n for n in self.actuated_joints if n not in self.head_joints)

    @property
    def total_mass(self) -> float:
        """Sum of the link masses, paired links counted twice (kg)."""
        return sum(m * (2 if k in self.paired else 1) for k, m in self.masses.items())

    def camera(self, role: str) -> CameraSpec:
        """Return the camera of a role ('head', 'depth', ...) or raise naming the valid roles."""
        try:
            return self.cameras[role]
        except KeyError:
            raise InvalidParameterError(
                f'robot {self.name!r} has no {role!r} camera; valid: {sorted(self.cameras)}'
            ) from None

    def foot_outline(self, side: str) -> tuple:
        """Return (x_min, x_max, y_min, y_max) of the 'left' or 'right' foot in its sole frame."""
        return side_outline(self.foot_outline_left, side)

    def joint_vector(self, names, positions, previous: np.ndarray) -> tuple:
        """
        Return ``(q, '')``, the (n,) :attr:`all_joints` target vector of names/positions.

        Every actuated leg joint must be named; a coupled joint follows its leader (a target
        given for it is ignored); unnamed head joints keep their ``previous`` value. Returns
        (None, reason) for bad input (never raises).
        """
        names, positions = list(names), list(positions)
        if len(names) != len(positions):
            return None, f'{len(names)} names but {len(positions)} positions'
        try:
            pos = np.asarray(positions, dtype=float)
        except (TypeError, ValueError):
            return None, 'positions are not numeric'
        if not np.all(np.isfinite(pos)):
            return None, 'non-finite joint target'
        given = dict(zip(names, pos))
        joints = self.all_joints
        unknown = sorted(set(given) - set(joints))
        if unknown:
            return None, f'unknown joint names {unknown}'
        missing = [n for n in self.leg_target_joints if n not in given]
        if missing:
            return None, f'missing joints {missing}'
        q = np.array(previous, dtype=float)
        for i, n in enumerate(joints):
            if n in given and n not in self.coupled:
                q[i] = given[n]
        for follower, leader in self.coupled.items():
            q[joints.index(follower)] = given[leader]
        return q, ''

    def walking_params(self) -> dict:
        """Return the walking generator's robot defaults: :data:`WALKING_KEYS` and the outline."""
        x0, x1, y0, y1 = self.foot_outline_left
        return dict(self.walking, foot_x_min=x0, foot_x_max=x1, foot_y_min=y0, foot_y_max=y1)


def side_outline(outline_left, side: str) -> tuple:
    """Return the (x_min, x_max, y_min, y_max) outline of a foot from the left one (y mirrors)."""
    x0, x1, y0, y1 = outline_left
    if side == 'left':
        return (x0, x1, y0, y1)
    if side == 'right':
        return (x0, x1, -y1, -y0)
    raise ValueError(f"side must be 'left' or 'right', got {side!r}")


def available_profiles() -> tuple:
    """Return the names of the profiles in every config directory, sorted."""
    names = set()
    for d in config_dirs():
        names.update(p.stem for p in (d / 'robots').glob('*.yaml'))
    return tuple(sorted(names))


#: The robot parameter of every node that builds or drives the robot: one of the profiles there
#: are, so that a wrong name fails when the parameters are checked, before anything starts.
ROBOT_SPEC = ParamSpec('robot', 'str', 'robot profile name (config/robots/<name>.yaml)',
                       choices=available_profiles(), default=DEFAULT_ROBOT)


def _floats(where: str, value, n: int | None = None) -> tuple:
    """Return a tuple of finite floats (``n`` of them if given), or raise naming ``where``."""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f'{where} = {value!r}: expected numbers') from None
    if (n is not None and len(out) != n) or not all(math.isfinite(v) for v in out):
        raise InvalidParameterError(f'{where} = {value!r}: expected {n or "some"} finite numbers')
    return out


def _camera(where: str, d: dict) -> CameraSpec:
    """Build a CameraSpec from a profile's camera mapping."""
    rng = d.get('range')
    return CameraSpec(
        name=str(d['name']), in_head=_floats(f'{where}.in_head', d['in_head'], 3),
        pitch=float(d.get('pitch', 0.0)), width=int(d['width']), height=int(d['height']),
        hfov=np.deg2rad(float(d['hfov_deg'])), vfov=np.deg2rad(float(d['vfov_deg'])),
        depth_range=None if rng is None else _floats(f'{where}.range', rng, 2))


def profile_from_dict(doc: dict, where: str = 'profile') -> RobotProfile:
    """Build and check a RobotProfile from a parsed profile file; raise naming the bad entry."""
    try:
        j, feet = doc['joints'], doc['feet']
        mjcf = str(doc['mjcf'])
        if mjcf not in MJCF_KINDS:
            raise InvalidParameterError(f'{where}: mjcf {mjcf!r}; valid: {list(MJCF_KINDS)}')
        generated = mjcf == 'generated'
        legs = doc['legs'] if generated else None
        # the generated model needs its body numbers; a file has its own (defaults: none)
        body = doc['body'] if generated else {'neck_offset_z': 0.0, 'masses': {}, 'paired': (),
                                              'shoulder_offset': (0.0, 0.0, 0.0),
                                              **(doc.get('body') or {})}
        mf = None if generated else doc['model_file']
        profile = RobotProfile(
            name=str(doc['name']), mjcf=mjcf, ik=str(doc['ik']),
            root_body=str(doc['root_body']), root_joint=str(doc['root_joint']),
            left_leg=tuple(j['left_leg']), right_leg=tuple(j['right_leg']),
            head_joints=tuple(j['head']), coupled=dict(j.get('coupled') or {}),
            limits={k: _floats(f'{where}: joints.limits.{k}', v, 4)
                    for k, v in j['limits'].items()},
            legs=None if legs is None else LegKinematics(
                float(legs['hip_offset_y']), float(legs['hip_offset_z']),
                _floats(f'{where}: legs.hip_yaw_pitch_axis_left',
                        legs['hip_yaw_pitch_axis_left'], 3),
                float(legs['thigh_length']), float(legs['tibia_length']),
                float(legs['foot_height'])),
            neck_offset_z=float(body['neck_offset_z']),
            shoulder_offset=_floats(f'{where}: body.shoulder_offset', body['shoulder_offset'], 3),
            masses={k: float(v) for k, v in body['masses'].items()},
            paired=tuple(body['paired']),
            cameras={k: _camera(f'{where}: cameras.{k}', v) for k, v in doc['cameras'].items()},
            foot_outline_left=_floats(f'{where}: feet.outline_left', feet['outline_left'], 4),
            foot_geoms={k: (v,) if isinstance(v, str) else tuple(v)
                        for k, v in feet['geoms'].items()},
            foot_bodies=dict(feet['bodies']),
            sole_sites=dict(feet['sole_sites']),
            fsr_left={k: _floats(f'{where}: feet.fsr_left.{k}', v, 2)
                      for k, v in (feet.get('fsr_left') or {}).items()},
            pattern_mount=_floats(f'{where}: pattern_mount', doc['pattern_mount'], 3),
            walking={k: float(doc['walking'][k]) for k in WALKING_KEYS},
            held={k: float(v) for k, v in (j.get('held') or {}).items()},
            actuator_suffix=str(j.get('actuator_suffix', '')),
            model_file=None if mf is None else ModelFile(
                package=str(mf['package']), path=str(mf['path']), install=str(mf['install']),
                sole_in_foot=_floats(f'{where}: model_file.sole_in_foot', mf['sole_in_foot'], 3),
                head_body=str(mf['head_body'])),
            static_feedforward=bool(doc.get('static_feedforward', False)),
            own_camera_hidden_groups=tuple(int(g) for g in
                                           doc.get('own_camera_hidden_groups') or ()))
    except KeyError as e:
        raise InvalidParameterError(f'{where}: missing entry {e.args[0]!r}') from None
    except (TypeError, AttributeError) as e:
        raise InvalidParameterError(f'{where}: malformed ({e})') from None
    missing = [n for n in profile.all_joints if n not in profile.limits]
    if missing:
        raise InvalidParameterError(f'{where}: joints.limits lacks {missing}')
    for follower, leader in profile.coupled.items():
        if follower not in profile.all_joints or leader not in profile.actuated_joints:
            raise InvalidParameterError(
                f'{where}: joints.coupled {follower}: {leader} names an unknown joint')
    if not all(0 <= g < 6 for g in profile.own_camera_hidden_groups):
        raise InvalidParameterError(f'{where}: own_camera_hidden_groups '
                                    f'{profile.own_camera_hidden_groups}: MJCF groups are 0-5')
    if 'head' not in profile.cameras:
        raise InvalidParameterError(f'{where}: cameras lacks the head camera')
    x0, x1, y0, y1 = profile.foot_outline_left
    if not (x0 < 0.0 < x1 and y0 < 0.0 < y1):
        raise InvalidParameterError(
            f'{where}: feet.outline_left {profile.foot_outline_left} must contain the sole origin')
    return profile


@lru_cache(maxsize=None)
def load_profile(name: str = DEFAULT_ROBOT) -> RobotProfile:
    """Return the profile ``config/robots/<name>.yaml``; an unknown name raises, listing all."""
    if not isinstance(name, str) or not name or '/' in name or name.startswith('.'):
        raise InvalidParameterError(f'robot profile name {name!r} is not a plain name')
    try:
        path = find_config(f'robots/{name}.yaml')
    except FileNotFoundError:
        raise InvalidParameterError(
            f'unknown robot profile {name!r}; valid: {list(available_profiles())}') from None
    with open(path, 'r', encoding='utf-8') as stream:
        doc = yaml.safe_load(stream)
    if not isinstance(doc, dict):
        raise InvalidParameterError(f'{path}: a robot profile must be a mapping')
    profile = profile_from_dict(doc, str(path))
    if profile.name != name:
        raise InvalidParameterError(f'{path}: name {profile.name!r} differs from the file name')
    return profile
