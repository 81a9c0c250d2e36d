"""ROS-free pieces of the loop nodes: joint target parsing, sensor schedule, standing start."""

import math

from geometry_msgs.msg import Twist
from humanoid_vs_ros.nodes.sim_bridge import _Rate, joint_vector, stand_sample
from humanoid_vs_ros.nodes.walking_generator import LEG_TARGET_JOINTS, support_centre_world
from humanoid_vs_ros.nodes.walking_generator import twist_reference
from humanoid_vs_ros.robot.walking_types import Support
from humanoid_vs_ros.sim import model as robot_model
from humanoid_vs_ros.walking import WalkingPatternGenerator
import numpy as np


def test_joint_vector_couples_hip_yaw_pitch_and_rejects_bad_input():
    """Leg joints by name; RHipYawPitch = LHipYawPitch; NaN / missing / unknown -> reason."""
    prev = np.full(len(robot_model.ALL_JOINTS), 0.5)
    names = list(reversed(LEG_TARGET_JOINTS))
    pos = [0.01 * (i + 1) for i in range(len(names))]
    q, why = joint_vector(names, pos, prev)
    assert why == ''
    for n, p in zip(names, pos):
        assert q[robot_model.ALL_JOINTS.index(n)] == p
    assert q[robot_model.ALL_JOINTS.index('RHipYawPitch')] == pos[names.index('LHipYawPitch')]
    assert q[robot_model.ALL_JOINTS.index('HeadPitch')] == 0.5   # head untouched
    bad = list(pos)
    bad[3] = float('nan')
    assert joint_vector(names, bad, prev)[0] is None
    assert joint_vector(names[1:], pos[1:], prev)[0] is None
    assert joint_vector(names + ['Elbow'], pos + [0.0], prev)[0] is None
    assert joint_vector(names, pos[:-1], prev)[0] is None


def test_sensor_schedule_averages_the_rate_on_the_tick_grid():
    """12 Hz on 10 ms ticks: frame n at the first tick >= n / 12 s, i.e. tick ceil(100 n / 12)."""
    rate = _Rate(12.0)
    ticks = [k for k in range(301) if rate.due(k * 10_000_000)]
    assert ticks == [math.ceil(100 * n / 12 - 1e-9) for n in range(37)]
    assert set(np.diff(ticks)) <= {8, 9}
    assert not any(_Rate(0.0).due(k * 10_000_000) for k in range(50))


def test_standing_start_matches_the_walking_generator_initial_state():
    """The bridge's standing CoM is the WPG's own default CoM for the same feet (no jump)."""
    s = stand_sample(0.4, -0.3, 0.17)
    wpg = WalkingPatternGenerator()
    wpg.reset(s.left_foot, s.right_foot)
    first = wpg.step(np.zeros(3))
    assert np.allclose(first.com_pos[:2], s.com_pos[:2], atol=1e-9)
    assert math.hypot(*(s.left_foot[:2] - s.right_foot[:2])) == 0.1
    # double support: the support centre is the mean of both soles' centres, the CoM here
    assert np.allclose(support_centre_world(s), s.com_pos[:2])
    left = stand_sample(0.0, 0.0, 0.0).__class__(**{**s.__dict__, 'support': Support.LEFT})
    assert np.linalg.norm(support_centre_world(left) - s.left_foot[:2]) < 0.05


def test_twist_reference_is_eq4_and_rejects_non_finite():
    """(v_x, v_y, w_z) = (linear.x, linear.y, angular.z); any NaN -> None with a reason."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z = 0.05, -0.02, 9.0, 0.3
    v, why = twist_reference(msg)
    assert v.tolist() == [0.05, -0.02, 0.3] and why == ''
    msg.angular.z = float('inf')
    assert twist_reference(msg)[0] is None
