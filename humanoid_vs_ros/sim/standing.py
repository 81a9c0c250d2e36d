"""
The robot standing still: its WalkingSample at a base pose, and the torso pose it reaches there.

A base pose (x, y, yaw) in the world places the feet side by side (``start_pose`` and
``goal_pose`` of an experiment). Decision: the CoM stands above the centre of the double-support
region (the soles' support-rectangle centres), where the walking generator starts from, so the
simulator's initial state and the generator's first sample agree and nothing jumps at t = 0.
"""

import math

from humanoid_vs_ros.robot.profiles import load_profile, RobotProfile
from humanoid_vs_ros.robot.walking_types import Support, WalkingSample
from humanoid_vs_ros.walking import footsteps as fs
import numpy as np


def stand_sample(x: float, y: float, yaw: float,
                 profile: RobotProfile | None = None) -> WalkingSample:
    """
    Return the standing WalkingSample (feet side by side) of a base pose in the world.

    ``profile``: the robot (None: the default one); its ``walking`` foot spacing and CoM height.
    """
    profile = profile or load_profile()
    c, s = math.cos(yaw), math.sin(yaw)
    h = profile.walking['foot_spacing'] / 2.0
    z = np.zeros(3)
    centre = fs.rotation(yaw) @ fs.support_centre(profile.foot_outline_left)
    com = np.array([x + centre[0], y + centre[1], profile.walking['com_height']])
    return WalkingSample(t=0.0, com_pos=com, com_vel=z, com_acc=z, zmp=com[:2].copy(),
                         left_foot=np.array([x - s * h, y + c * h, 0.0, yaw]),
                         right_foot=np.array([x + s * h, y - c * h, 0.0, yaw]),
                         trunk_yaw=float(yaw), support=Support.DOUBLE)


def goal_torso_pose(sim, goal) -> np.ndarray:
    """
    Return the torso pose (x, y, z, yaw) (4,) of the robot standing at ``goal`` (x, y, yaw).

    Decision: ``/ground_truth/target`` is this pose, where the torso is when the head camera sees
    the reference image, so the final position error compares torso with torso (the CoM, and
    with it the torso, stands about 3 cm ahead of the ankles). Leaves ``sim`` reset to the goal
    posture.
    """
    sim.reset(stand_sample(*goal, sim.profile))
    x, y, yaw = sim.base_pose2d()
    return np.array([x, y, float(sim.torso_pose()[2, 3]), yaw])
