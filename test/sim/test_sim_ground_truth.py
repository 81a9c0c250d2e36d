"""The ground-truth target is the torso of a robot standing at the goal (final-error metric)."""

import math

from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import goal_torso_pose, stand_sample
import numpy as np


def test_a_robot_standing_at_the_goal_has_zero_final_error_against_the_target():
    """Physics: stand 1 s at the goal; the torso /ground_truth/odom reports stays at the target."""
    sim = RobotSim('empty')
    goal = (1.0, 0.2, 0.3)
    target = goal_torso_pose(sim, goal)
    ex = WalkingExecutor(sim)
    for _ in range(100):
        ex.step(stand_sample(*goal))
    x, y, yaw = sim.base_pose2d()
    assert math.hypot(x - target[0], y - target[1]) < 0.003
    assert abs(yaw - target[3]) < 0.003
    assert abs(sim.torso_pose()[2, 3] - target[2]) < 0.005
    # Against goal_pose itself (the feet frame) the same standing robot reads centimetres off.
    assert math.hypot(x - goal[0], y - goal[1]) > 0.01


def test_goal_torso_offset_is_rigid_in_the_goal_frame():
    """SE(2) equivariance: the torso offset expressed in the goal frame is pose independent."""
    sim = RobotSim('empty')
    ref = goal_torso_pose(sim, (0.0, 0.0, 0.0))
    for goal in ((1.0, 0.0, 0.0), (-0.4, 0.7, 1.2), (2.0, -1.0, -2.5)):
        t = goal_torso_pose(sim, goal)
        c, s = math.cos(goal[2]), math.sin(goal[2])
        offset = np.array([[c, s], [-s, c]]) @ (t[:2] - np.array(goal[:2]))
        np.testing.assert_allclose(offset, ref[:2], atol=1e-6)
        assert abs(math.remainder(t[3] - goal[2], 2 * math.pi)) < 1e-9
    # the torso stands ahead of the ankles (above the soles' support centre), not beside them
    assert ref[0] > 0.01 and abs(ref[1]) < 1e-3
