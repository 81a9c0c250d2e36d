"""The standing robot and the joint targets of the simulated NAO (ROS-free)."""

import math

from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.robot.model import LEG_TARGET_JOINTS, PROFILE
from humanoid_vs_ros.robot.walking_types import Support
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.walking import WalkingPatternGenerator
from humanoid_vs_ros.walking.footsteps import support_centre_world
import numpy as np


def test_joint_vector_couples_hip_yaw_pitch_and_rejects_bad_input():
    """Leg joints by name; RHipYawPitch = LHipYawPitch; NaN / missing / unknown -> reason."""
    prev = np.full(len(robot_model.ALL_JOINTS), 0.5)
    names = list(reversed(LEG_TARGET_JOINTS))
    pos = [0.01 * (i + 1) for i in range(len(names))]
    q, why = PROFILE.joint_vector(names, pos, prev)
    assert why == ''
    for n, p in zip(names, pos):
        assert q[robot_model.ALL_JOINTS.index(n)] == p
    assert q[robot_model.ALL_JOINTS.index('RHipYawPitch')] == pos[names.index('LHipYawPitch')]
    assert q[robot_model.ALL_JOINTS.index('HeadPitch')] == 0.5   # head untouched
    bad = list(pos)
    bad[3] = float('nan')
    assert PROFILE.joint_vector(names, bad, prev)[0] is None
    assert PROFILE.joint_vector(names[1:], pos[1:], prev)[0] is None
    assert PROFILE.joint_vector(names + ['Elbow'], pos + [0.0], prev)[0] is None
    assert PROFILE.joint_vector(names, pos[:-1], prev)[0] is None


def test_standing_start_matches_the_walking_generator_initial_state():
    """The bridge's standing CoM is the WPG's own default CoM for the same feet (no jump)."""
    s = stand_sample(0.4, -0.3, 0.17)
    wpg = WalkingPatternGenerator()
    wpg.reset(s.left_foot, s.right_foot)
    first = wpg.step(np.zeros(3))
    assert np.allclose(first.com_pos[:2], s.com_pos[:2], atol=1e-9)
    assert math.hypot(*(s.left_foot[:2] - s.right_foot[:2])) == 0.1
    # double support: the support centre is the mean of both soles' centres, the CoM here
    assert np.allclose(support_centre_world(s, PROFILE.foot_outline_left), s.com_pos[:2])
    left = stand_sample(0.0, 0.0, 0.0).__class__(**{**s.__dict__, 'support': Support.LEFT})
    centre = support_centre_world(left, PROFILE.foot_outline_left)
    assert np.linalg.norm(centre - s.left_foot[:2]) < 0.05
