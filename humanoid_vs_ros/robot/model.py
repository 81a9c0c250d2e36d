"""
MJCF of a NAO-dimensioned humanoid, generated in Python from primitive shapes.

Dimensions, masses, joint limits, names and camera optics are those of the NAO robot profile
(``config/robots/nao.yaml``, from the ``nao_description`` URDF/xacro of the ros-naoqi
``nao_robot`` repository, BSD licence, University of Freiburg). No mesh is used and no other
project's model is copied: every link is a box, capsule or sphere whose mass is the URDF link
mass (inertia from the shape).

Model decisions:
  * Root body ``torso`` (free joint) whose frame is NAO's torso link frame.
  * Legs: the six URDF joints per leg with their URDF axes. The two HipYawPitch joints are
    mechanically coupled on NAO (one motor): here ``RHipYawPitch`` follows ``LHipYawPitch``
    through an equality constraint and only ``LHipYawPitch`` has an actuator.
  * Head: HeadYaw/HeadPitch with actuators. Arms: rigid, in a fixed hanging posture (their
    masses are kept so that the CoM is NAO's).
  * Actuators: MuJoCo position servos (kp, kv), force-limited at the URDF effort times
    ``effort_scale``, control range = joint range (targets are clipped by the executor first).
    Gains: kp = 400 N m/rad, kv = 8 N m s/rad, a stiff, well-damped servo like NAO's geared
    position loops; ``effort_scale`` = 2 leaves margin (docs/decisions.md).
  * Feet: one box sole per foot with NAO's 157 x 88 mm outline (a box on a plane gives its four
    corner contacts). Four sites mark the FSR positions (see :mod:`humanoid_vs_ros.sim.sensors`
    for the readings).
  * Only the soles collide with the floor in normal walking; the other robot geoms collide with
    the floor and obstacles (a fall or a bump is physical) but never with each other.
  * Sensors: ``CameraTop`` (NAO's top camera pose, 640 x 480, 47.6 deg vertical FOV),
    ``CameraBottom`` (NAO's bottom camera pose, same optics) and ``CameraDepth`` (an Xtion-like
    RGB-D on top of the head, 320 x 240, 45 deg vertical FOV, pitched down ``depth_pitch`` so
    that the floor is seen from about 0.7 m and obstacles up to the 3.5 m range).
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import camera_xyaxes, load_profile
import mujoco

#: The profile this generator builds (``mjcf: generated``).
PROFILE = load_profile('nao')
LEFT_LEG_JOINTS = PROFILE.left_leg
RIGHT_LEG_JOINTS = PROFILE.right_leg
HEAD_JOINTS = PROFILE.head_joints
ACTUATED_JOINTS = PROFILE.actuated_joints
ALL_JOINTS = PROFILE.all_joints
#: Joints the walking generator drives (actuated leg joints; RHipYawPitch is coupled).
LEG_TARGET_JOINTS = PROFILE.leg_target_joints
FOOT_GEOMS = PROFILE.foot_geoms
FOOT_BODIES = PROFILE.foot_bodies
SOLE_SITES = PROFILE.sole_sites
CAMERA_TOP = PROFILE.camera('head').name
CAMERA_DEPTH = PROFILE.camera('depth').name
CAMERA_BOTTOM = PROFILE.camera('bottom').name
DEPTH_CAMERA_IN_HEAD = PROFILE.camera('depth').in_head
PATTERN_IN_TORSO = PROFILE.pattern_mount
SOLE_THICKNESS = 0.02


@dataclass(frozen=True)
class RobotParams:
    """
    Actuation and contact parameters of the simulated robot.

    Fields:
        kp: position-servo stiffness of every actuated joint (N m / rad).
        kv: position-servo damping (N m s / rad).
        effort_scale: force limit = URDF effort times this factor (-).
        armature: reflected rotor inertia added to every joint (kg m^2).
        damping: passive joint damping (N m s / rad).
        foot_friction: sliding friction coefficient of the soles (-).
        contact_timeconst: contact softness time constant of the soles (s).
        depth_pitch: downward pitch of the RGB-D camera in the head frame (rad).
    """

    kp: float = 400.0
    kv: float = 8.0
    effort_scale: float = 2.0
    armature: float = 0.01
    damping: float = 0.1
    foot_friction: float = 1.0
    contact_timeconst: float = 0.005
    depth_pitch: float = 0.25

    def __post_init__(self):
        """Validate ranges."""
        checks = {
            'kp': (self.kp, 1.0, 1e4), 'kv': (self.kv, 0.0, 1e3),
            'effort_scale': (self.effort_scale, 0.1, 20.0), 'armature': (self.armature, 0.0, 1.0),
            'damping': (self.damping, 0.0, 100.0),
            'foot_friction': (self.foot_friction, 0.05, 5.0),
            'contact_timeconst': (self.contact_timeconst, 0.001, 0.1),
            'depth_pitch': (self.depth_pitch, -0.8, 0.8),
        }
        for name, (value, lo, hi) in checks.items():
            if not (math.isfinite(value) and lo <= value <= hi):
                raise InvalidParameterError(f'RobotParams.{name}={value} outside [{lo}, {hi}]')


def joint_limits(name: str) -> tuple:
    """Return (lower, upper, effort, velocity) of a joint (the profile's ``joints.limits``)."""
    try:
        return PROFILE.limits[name]
    except KeyError:
        raise KeyError(f'unknown joint {name!r}; valid: {", ".join(ALL_JOINTS)}') from None


def _v(values) -> str:
    """Format numbers for MJCF."""
    return ' '.join(f'{float(v):.6g}' for v in values)


def _camera_xyaxes(pitch_down: float) -> str:
    """Return MJCF ``xyaxes`` of a camera looking along the parent's +x, pitched down."""
    return _v(camera_xyaxes(pitch_down))


def _leg(side: str, params: RobotParams) -> str:
    """Return the MJCF body tree of one leg (``side`` 'left'/'right')."""
    sgn = 1.0 if side == 'left' else -1.0
    p = 'L' if side == 'left' else 'R'
    low = p.lower()
    m = PROFILE.masses
    leg = PROFILE.legs
    x0, x1, y0, y1 = PROFILE.foot_outline(side)
    hx, hy, hz = (x1 - x0) / 2, (y1 - y0) / 2, SOLE_THICKNESS / 2
    sole_c = ((x1 + x0) / 2, (y1 + y0) / 2, -leg.foot_height + hz)
    axis_hyp = (0.0, leg.hip_yaw_pitch_axis_left[1], sgn * leg.hip_yaw_pitch_axis_left[2])

    def joint(suffix, axis):
        lo, hi, _, _ = joint_limits(p + suffix)
        return (f'<joint name="{p}{suffix}" axis="{_v(axis)}" range="{_v((lo, hi))}" '
                f'armature="{params.armature}" damping="{params.damping}"/>')

    fsr = ''.join(
        f'<site name="{low}_fsr_{k}" pos="{_v((fx, sgn * fy, -leg.foot_height))}" size="0.004" '
        f'rgba="1 0 0 1" group="4"/>' for k, (fx, fy) in PROFILE.fsr_left.items())
    tr = params.contact_timeconst
    return f"""
    <body name="{low}_pelvis" pos="{_v((0, sgn * leg.hip_offset_y, leg.hip_offset_z))}">
      {joint('HipYawPitch', axis_hyp)}
      <geom class="link" type="sphere" size="0.015" mass="{m['pelvis']}"/>
      <body name="{low}_hip">
        {joint('HipRoll', (1, 0, 0))}
        <geom class="link" type="sphere" size="0.02" mass="{m['hip']}"/>
        <body name="{low}_thigh">
          {joint('HipPitch', (0, 1, 0))}
          <geom class="link" type="capsule" size="0.028" fromto="0 0 -0.02 0 0 -0.08"
                mass="{m['thigh']}"/>
          <body name="{low}_tibia" pos="0 0 {-leg.thigh_length}">
            {joint('KneePitch', (0, 1, 0))}
            <geom class="link" type="capsule" size="0.026" fromto="0 0 -0.02 0 0 -0.083"
                  mass="{m['tibia']}"/>
            <body name="{low}_ankle_pitch" pos="0 0 {-leg.tibia_length}">
              {joint('AnklePitch', (0, 1, 0))}
              <geom class="link" type="sphere" size="0.018" mass="{m['ankle']}"/>
              <body name="{low}_ankle">
                {joint('AnkleRoll', (1, 0, 0))}
                <geom name="{low}_sole" type="box" size="{_v((hx, hy, hz))}"
                      pos="{_v(sole_c)}" mass="{m['foot']}" contype="1" conaffinity="0"
                      condim="3" friction="{params.foot_friction} 0.005 0.0001"
                      solref="{tr} 1" solimp="0.95 0.99 0.001" rgba="0.3 0.3 0.35 1"/>
                <site name="{low}_sole" pos="0 0 {-leg.foot_height}" size="0.005" group="4"/>
                {fsr}
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>"""


def _arm(side: str) -> str:
    """Return the MJCF of one rigid arm in a fixed hanging posture."""
    sgn = 1.0 if side == 'left' else -1.0
    low = 'l' if side == 'left' else 'r'
    m = PROFILE.masses
    sx, sy, sz = PROFILE.shoulder_offset
    upper = m['bicep'] + m['elbow']
    lower = m['forearm'] + m['hand']
    return f"""
    <body name="{low}_arm" pos="{_v((sx, sgn * sy, sz))}">
      <geom class="link" type="sphere" size="0.03" mass="{m['shoulder']}"/>
      <geom class="link" type="capsule" size="0.025" mass="{upper}"
            fromto="{_v((0, sgn * 0.012, -0.02, 0, sgn * 0.02, -0.105))}"/>
      <geom class="link" type="capsule" size="0.022" mass="{lower}"
            fromto="{_v((0.005, sgn * 0.02, -0.11, 0.06, sgn * 0.02, -0.16))}"/>
    </body>"""


def robot_body(params: RobotParams, pattern_material: str = '',
               pattern_half_size: tuple = (0.08, 0.06)) -> str:
    """
    Return the MJCF ``<body name="torso">`` tree (to be placed in ``<worldbody>``).

    ``pattern_material``: material name of the eye-to-hand dot pattern; when given, a thin
    plate with that material (textured face up, local +z) is mounted rigidly on the torso
    at ``PATTERN_IN_TORSO``, half size ``pattern_half_size`` (x, y) in m.
    """
    m = PROFILE.masses
    top, bottom, depth = (PROFILE.camera(r) for r in ('head', 'bottom', 'depth'))
    pattern = ''
    if pattern_material:
        hx, hy = pattern_half_size
        pattern = (f'<geom name="pattern" class="visual" type="box" '
                   f'size="{_v((hx, hy, 0.002))}" pos="{_v(PATTERN_IN_TORSO)}" '
                   f'material="{pattern_material}"/>'
                   f'<geom class="visual" type="capsule" size="0.006" '
                   f'fromto="-0.05 0 0.08 -0.05 0 {PATTERN_IN_TORSO[2] - 0.003}" '
                   f'rgba="0.5 0.5 0.5 1"/>')
    return f"""
  <body name="torso" pos="0 0 0.33">
    <freejoint name="root"/>
    <site name="torso" size="0.01" group="4"/>
    <geom name="torso" class="link" type="box" size="0.045 0.06 0.07" pos="-0.005 0 0.035"
          mass="{m['torso']}" rgba="0.9 0.9 0.92 1"/>
    {pattern}
    <body name="neck" pos="0 0 {PROFILE.neck_offset_z}">
      <joint name="HeadYaw" axis="0 0 1" range="{_v(joint_limits(HEAD_JOINTS[0])[:2])}"
             armature="{params.armature}" damping="{params.damping}"/>
      <geom class="link" type="sphere" size="0.018" mass="{m['neck']}"/>
      <body name="head">
        <joint name="HeadPitch" axis="0 1 0" range="{_v(joint_limits(HEAD_JOINTS[1])[:2])}"
               armature="{params.armature}" damping="{params.damping}"/>
        <geom name="head" class="link" type="sphere" size="0.055" pos="0 0 0.058"
              mass="{m['head']}" rgba="0.9 0.9 0.92 1"/>
        <geom class="visual" type="box" size="0.015 0.06 0.012" pos="-0.005 0 0.128"
              rgba="0.1 0.1 0.1 1"/>
        <camera name="{top.name}" pos="{_v(top.in_head)}" xyaxes="{_camera_xyaxes(top.pitch)}"
                fovy="{math.degrees(top.vfov):.6g}"
                resolution="{top.width} {top.height}"/>
        <camera name="{bottom.name}" pos="{_v(bottom.in_head)}"
                xyaxes="{_camera_xyaxes(bottom.pitch)}"
                fovy="{math.degrees(bottom.vfov):.6g}"
                resolution="{bottom.width} {bottom.height}"/>
        <camera name="{depth.name}" pos="{_v(depth.in_head)}"
                xyaxes="{_camera_xyaxes(params.depth_pitch)}"
                fovy="{math.degrees(depth.vfov):.6g}" resolution="{depth.width} {depth.height}"/>
      </body>
    </body>
    {_arm('left')}
    {_arm('right')}
    {_leg('left', params)}
    {_leg('right', params)}
  </body>"""


def robot_defaults() -> str:
    """Return the MJCF ``<default>`` classes used by the robot."""
    return """
  <default>
    <default class="link">
      <geom contype="1" conaffinity="0" condim="3" rgba="0.85 0.85 0.88 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
    </default>
  </default>"""


def robot_actuators(params: RobotParams) -> str:
    """Return the ``<actuator>`` and ``<equality>`` sections (one servo per motor)."""
    lines = []
    for name in ACTUATED_JOINTS:
        lo, hi, effort, _ = joint_limits(name)
        f = effort * params.effort_scale
        lines.append(f'<position name="{name}" joint="{name}" kp="{params.kp}" kv="{params.kv}" '
                     f'ctrlrange="{_v((lo, hi))}" forcerange="{_v((-f, f))}"/>')
    act = '\n    '.join(lines)
    return f"""
  <actuator>
    {act}
  </actuator>
  <equality>
    <joint name="hip_yaw_pitch_coupling" joint1="RHipYawPitch" joint2="LHipYawPitch"
           polycoef="0 1 0 0 0" solref="0.004 1"/>
  </equality>"""


def robot_mjcf(params: RobotParams) -> str:
    """Return the MJCF of the robot alone: no floor, no scene, no dot-pattern plate."""
    return f"""<mujoco model="nao">
  <compiler angle="radian" autolimits="true"/>
  {robot_defaults()}
  <worldbody>
    {robot_body(params)}
  </worldbody>
  {robot_actuators(params)}
</mujoco>"""


def build_robot_model(params: RobotParams | None = None) -> mujoco.MjModel:
    """
    Compile the robot alone (:func:`robot_mjcf`) into an :class:`mujoco.MjModel`.

    Its kinematics and masses are those of the robot in every scene (the scene adds the floor,
    obstacles and a massless dot-pattern plate), so the whole-body IK on it gives the same joint
    angles as on a scene's model.
    """
    return mujoco.MjModel.from_xml_string(robot_mjcf(params or RobotParams()))
