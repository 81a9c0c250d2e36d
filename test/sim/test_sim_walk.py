"""Dynamic and kinematic walking of the simulated NAO under the scripted ZMP-preview reference."""

import math

from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.robot.walking_types import Support
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.testing import scripted_walk as sw
import numpy as np
import pytest

NAO = load_profile('nao')


def _sole_corners(pose4, side, margin=0.0):
    """Return the sole rectangle corners (4, 2) in the world, grown by ``margin``."""
    x0, x1, y0, y1 = NAO.foot_outline(side)
    c, s = math.cos(pose4[3]), math.sin(pose4[3])
    loc = np.array([[x0 - margin, y0 - margin], [x1 + margin, y0 - margin],
                    [x1 + margin, y1 + margin], [x0 - margin, y1 + margin]])
    return pose4[:2] + loc @ np.array([[c, s], [-s, c]])


def _inside_hull(p, pts):
    """Return True if 2D point p is inside the convex hull of pts (N, 2)."""
    from scipy.spatial import ConvexHull
    hull = ConvexHull(pts)
    return bool(np.all(hull.equations[:, :2] @ p + hull.equations[:, 2] <= 1e-9))


def _run(segments, stand, mode='dynamic', gait=None):
    """Run the scripted plan; return a dict of measurements."""
    gait = sw.GaitParams(t_start=stand, **(gait or {}))
    walk = sw.ScriptedWalk(sw.footsteps_from_velocity(segments, gait), gait)
    sim = RobotSim('empty')
    ex = WalkingExecutor(sim, mode)
    start = sim.base_pose2d()
    min_h, max_tilt, cop_out, n_cop = np.inf, 0.0, 0, 0
    for k, s in enumerate(walk.samples()):
        st = ex.step(s)
        assert st.ok and not st.rejected
        min_h = min(min_h, sim.torso_pose()[2, 3])
        max_tilt = max(max_tilt, sim.torso_tilt())
        if mode == 'dynamic' and k % 5 == 0:
            feet = sim.foot_forces()
            cop = sim.cop()
            if np.all(np.isfinite(cop)):
                n_cop += 1
                loaded = {'left': s.left_foot, 'right': s.right_foot}
                if s.support is Support.LEFT:
                    loaded.pop('right')
                elif s.support is Support.RIGHT:
                    loaded.pop('left')
                pts = np.vstack([_sole_corners(sim.sole_pose(side), side, 0.002)
                                 for side in loaded if feet[side].force > 1.0] or
                                [_sole_corners(sim.sole_pose('left'), 'left')])
                cop_out += not _inside_hull(cop, pts)
    return {'walk': walk, 'sim': sim, 'start': start, 'end': sim.base_pose2d(), 'min_h': min_h,
            'max_tilt': max_tilt, 'cop_out': cop_out, 'n_cop': n_cop}


def _check(r):
    """Assert no fall, displacement within 10 % of plan, CoP in the support polygon."""
    assert r['min_h'] > 0.27, 'torso dropped: fall'
    assert r['max_tilt'] < 0.2, 'torso tilted: fall'
    # The base is measured at the torso; the plan gives the feet midpoint. The torso's offset from
    # the midpoint at the start, carried along with the planned yaw, gives the planned torso path.
    walk = r['walk']
    plan = walk.planned_base_displacement()
    mid0 = (walk.initial_feet['left'] + walk.initial_feet['right'])[:2] / 2
    off = r['start'][:2] - mid0
    c, s = math.cos(plan[2]), math.sin(plan[2])
    plan[:2] += np.array([[c, -s], [s, c]]) @ off - off
    got = r['end'] - r['start']
    got[2] = math.atan2(math.sin(got[2]), math.cos(got[2]))
    assert np.linalg.norm(got[:2] - plan[:2]) <= 0.1 * np.linalg.norm(plan[:2]) + 1e-9
    if abs(plan[2]) > 0.1:
        assert abs(got[2] - plan[2]) <= 0.1 * abs(plan[2])
    assert r['n_cop'] > 0
    assert r['cop_out'] <= 0.01 * r['n_cop']


def test_dynamic_walk_short_forward_sideways_turn():
    """Stand, walk forward, sideways and turn under MuJoCo physics: no fall, on plan."""
    r = _run([(4.0, 0.1, 0.0, 0.0), (3.0, 0.0, 0.05, 0.0), (4.0, 0.0, 0.0, 0.2)], stand=1.0)
    _check(r)


def test_dynamic_walk_full_scenario():
    """The reference walk: stand 5 s, 20 s forward at 0.1 m/s, 10 s sideways, turn 90 deg, stop."""
    turn = math.pi / 2
    r = _run([(20.0, 0.1, 0.0, 0.0), (10.0, 0.0, 0.05, 0.0), (8.0, 0.0, 0.0, turn / 8.0)],
             stand=5.0)
    _check(r)


@pytest.mark.parametrize('segments, gait', [
    ([(6.0, 0.16, 0.0, 0.0)], {}),
    ([(4.0, 0.0, -0.08, 0.0)], {}),
    ([(4.0, -0.05, 0.0, -0.4)], {}),
    ([(4.0, 0.1, 0.03, 0.1)], {'t_single': 0.3, 't_double': 0.1, 'com_height': 0.25}),
])
def test_dynamic_walk_other_speeds_and_gaits(segments, gait):
    """Faster, right, backward-turning and quicker/lower gaits also stay up and on plan."""
    r = _run(segments, stand=0.5, gait=gait)
    _check(r)


def test_kinematic_mode_feet_and_com_follow_reference_exactly():
    """Kinematic mode: measured soles and CoM equal the reference (IK exactness, no dynamics)."""
    gait = sw.GaitParams(t_start=0.5)
    walk = sw.ScriptedWalk(sw.footsteps_from_velocity([(2.0, 0.1, 0.0, 0.1)], gait), gait)
    sim = RobotSim('empty')
    ex = WalkingExecutor(sim, 'kinematic')
    for s in walk.samples():
        st = ex.step(s)
        assert st.ok
        np.testing.assert_allclose(sim.com(), s.com_pos, atol=1e-3)
        for side, ref in (('left', s.left_foot), ('right', s.right_foot)):
            got = sim.sole_pose(side)
            np.testing.assert_allclose(got[:3], ref[:3], atol=1e-9)
            assert abs(math.remainder(got[3] - ref[3], 2 * math.pi)) < 1e-9
    assert sim.time == pytest.approx(len(walk) * 0.01)


def test_statically_impossible_plan_makes_the_robot_fall():
    """Lifting a foot while the CoM stays between the feet tips the robot over (real dynamics)."""
    import dataclasses
    gait = sw.GaitParams(t_start=0.5, t_single=1.2, step_height=0.06)
    walk = sw.ScriptedWalk(sw.footsteps_from_velocity([(4.0, 0.0, 0.0, 0.0)], gait), gait)
    sim = RobotSim('empty')
    ex = WalkingExecutor(sim)
    com0 = sim.stand_pose()[0]
    fell = False
    for s in walk.samples():
        ex.step(dataclasses.replace(s, com_pos=com0))
        if sim.torso_tilt() > 0.5 or sim.torso_pose()[2, 3] < 0.2:
            fell = True
            break
    assert fell
