"""
NAO V5 numbers shared by the walking generator, the simulation and the controllers.

Source: the ``nao_description`` URDF/xacro of the ros-naoqi ``nao_robot`` repository (BSD licence,
University of Freiburg), as summarised in ``shared/reference/nao.md``. Metres, radians, kilograms,
newton-metres. Left-side values; the right side mirrors y (and the sign of roll/yaw joints).

Frames (used across the package):
  * world: z up, x forward of the robot's initial pose, y to its left (REP-103).
  * base (robot frame ``F`` of the walking task): origin on the ground between the feet, x forward,
    y left, z up; its yaw is the trunk yaw. ``/cmd_vel`` is expressed in this frame.
  * sole frame of a foot: origin at the ankle joint's vertical projection onto the sole's bottom
    face, axes aligned with the foot (x toward the toes). Foot poses in the walking interface are
    sole frames.
"""

import numpy as np

GRAVITY = 9.81  # m/s^2

# Kinematics (torso origin at the torso link frame).
HIP_OFFSET_Y = 0.050
HIP_OFFSET_Z = -0.085
HIP_YAW_PITCH_AXIS_LEFT = (0.0, 0.7071, -0.7071)
THIGH_LENGTH = 0.100
TIBIA_LENGTH = 0.1029
FOOT_HEIGHT = 0.04511  # ankle joint above the sole
NECK_OFFSET_Z = 0.1265
TOP_CAMERA_IN_HEAD = (0.05871, 0.0, 0.06364)
TOP_CAMERA_PITCH = 0.0209  # rad, pitched down
BOTTOM_CAMERA_IN_HEAD = (0.05071, 0.0, 0.01774)
BOTTOM_CAMERA_PITCH = 0.6929
SHOULDER_OFFSET = (0.0, 0.098, 0.100)
WALK_COM_HEIGHT = 0.26

# Left foot outline in its sole frame (x_min, x_max, y_min, y_max): 157 x 88 mm.
FOOT_OUTLINE_LEFT = (-0.047, 0.110, -0.038, 0.050)

# Masses (kg), per side where paired; total 5.305 kg.
MASSES = {
    'torso': 1.04956, 'neck': 0.07842, 'head': 0.60533, 'pelvis': 0.06981, 'hip': 0.14053,
    'thigh': 0.38968, 'tibia': 0.30142, 'ankle': 0.13416, 'foot': 0.17184, 'shoulder': 0.09304,
    'bicep': 0.15777, 'elbow': 0.06483, 'forearm': 0.07761, 'hand': 0.18533,
}
PAIRED = ('pelvis', 'hip', 'thigh', 'tibia', 'ankle', 'foot', 'shoulder', 'bicep', 'elbow',
          'forearm', 'hand')
TOTAL_MASS = sum(m * (2 if k in PAIRED else 1) for k, m in MASSES.items())

# Left leg joint limits: name -> (lower, upper, effort Nm, velocity rad/s).
LEG_JOINT_LIMITS_LEFT = {
    'HipYawPitch': (-1.14529, 0.740718, 3.348, 4.16),
    'HipRoll': (-0.379435, 0.79046, 3.348, 4.16),
    'HipPitch': (-1.53589, 0.48398, 3.023, 6.40),
    'KneePitch': (-0.0923, 2.11255, 3.023, 6.40),
    'AnklePitch': (-1.18944, 0.922581, 3.023, 6.40),
    'AnkleRoll': (-0.397761, 0.768992, 3.348, 4.16),
}
HEAD_YAW_LIMITS = (-2.08567, 2.08567)
HEAD_PITCH_LIMITS = (-0.671952, 0.514872)

# FSR positions in the left sole frame (x, y); the right foot mirrors y.
FSR_LEFT = {
    'front_left': (0.07025, 0.0299), 'front_right': (0.07025, -0.0231),
    'rear_left': (-0.03025, 0.0299), 'rear_right': (-0.02965, -0.0191),
}

# Cameras.
TOP_CAMERA_WIDTH = 640
TOP_CAMERA_HEIGHT = 480
TOP_CAMERA_HFOV = np.deg2rad(60.9)
TOP_CAMERA_VFOV = np.deg2rad(47.6)
DEPTH_HFOV = np.deg2rad(58.0)
DEPTH_VFOV = np.deg2rad(45.0)
DEPTH_RANGE = (0.5, 3.5)

# Walking (NAO footstep tools): per-step limits relative to the support foot.
STEP_FORWARD_LIMITS = (-0.04, 0.08)
STEP_LATERAL_SPACING = (0.088, 0.16)
STEP_TURN_LIMIT = 0.5


def foot_outline(side: str) -> tuple:
    """Return (x_min, x_max, y_min, y_max) of the 'left' or 'right' foot in its sole frame."""
    x0, x1, y0, y1 = FOOT_OUTLINE_LEFT
    if side == 'left':
        return (x0, x1, y0, y1)
    if side == 'right':
        return (x0, x1, -y1, -y0)
    raise ValueError(f"side must be 'left' or 'right', got {side!r}")
