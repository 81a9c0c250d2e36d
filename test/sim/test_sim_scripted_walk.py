"""The scripted footstep / ZMP-preview reference used by the simulation tests."""

import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.robot.walking_types import Support
from humanoid_vs_ros.testing import scripted_walk as sw
import numpy as np
import pytest

NAO = load_profile('nao')
GRAVITY = 9.81  # m/s^2


@pytest.fixture(scope='module')
def walk():
    """Return a plan with forward, lateral and turning segments."""
    g = sw.GaitParams()
    return sw.ScriptedWalk(sw.footsteps_from_velocity(
        [(3.0, 0.1, 0.0, 0.0), (2.0, 0.0, -0.05, 0.0), (3.0, 0.0, 0.0, 0.3)], g), g)


def _polygon(sample):
    """Support-polygon corners (N, 2) of a sample's planned support."""
    pts = []
    for side, pose in (('left', sample.left_foot), ('right', sample.right_foot)):
        if (sample.support is Support.LEFT and side == 'right') or \
                (sample.support is Support.RIGHT and side == 'left'):
            continue
        x0, x1, y0, y1 = NAO.foot_outline(side)
        c, s = math.cos(pose[3]), math.sin(pose[3])
        loc = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        pts.append(pose[:2] + loc @ np.array([[c, s], [-s, c]]))
    return np.vstack(pts)


def test_cart_table_zmp_of_com_stays_in_support_polygon(walk):
    """ZMP from finite differences of the CoM (c - z/g c_dd) lies inside the planned support."""
    from scipy.spatial import ConvexHull
    dt = walk.gait.dt
    samples = list(walk.samples())
    c = np.array([s.com_pos[:2] for s in samples])
    acc = (c[2:] - 2 * c[1:-1] + c[:-2]) / dt ** 2
    zmp = c[1:-1] - walk.gait.com_height / GRAVITY * acc
    for k in range(len(zmp)):
        s = samples[k + 1]
        hull = ConvexHull(_polygon(s))
        dist = hull.equations[:, :2] @ zmp[k] + hull.equations[:, 2]
        assert np.all(dist <= 0.005), (s.t, zmp[k])
        np.testing.assert_allclose(s.zmp, zmp[k], atol=2e-3)


def test_com_velocity_is_derivative_of_position(walk):
    """com_vel equals the central difference of com_pos; z is the constant LIPM height."""
    dt = walk.gait.dt
    samples = list(walk.samples())
    c = np.array([s.com_pos for s in samples])
    v = np.array([s.com_vel for s in samples])
    np.testing.assert_allclose((c[2:] - c[:-2]) / (2 * dt), v[1:-1], atol=2e-3)
    assert np.all(c[:, 2] == walk.gait.com_height)


def test_footsteps_respect_nao_step_limits(walk):
    """Each step relative to the stance foot is within NAO's footstep limits."""
    feet = dict(walk.initial_feet)
    for f in walk.footsteps:
        other = 'right' if f.side == 'left' else 'left'
        st = feet[other]
        c, s = math.cos(st[2]), math.sin(st[2])
        dx, dy = f.x - st[0], f.y - st[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        w = NAO.walking
        assert w['step_forward_min'] - 1e-9 <= lx <= w['step_forward_max'] + 1e-9
        assert w['step_lateral_min'] - 1e-9 <= abs(ly) <= w['step_lateral_max'] + 1e-9
        assert abs(math.remainder(f.yaw - st[2], 2 * math.pi)) <= w['step_turn_max']
        feet[f.side] = np.array([f.x, f.y, f.yaw])


def test_plan_displacement_integrates_the_velocity_commands():
    """Straight walking: the feet midpoint moves by v * duration; feet land flat at z = 0."""
    g = sw.GaitParams()
    w = sw.ScriptedWalk(sw.footsteps_from_velocity([(2.0, 0.1, 0.0, 0.0)], g), g)
    np.testing.assert_allclose(w.planned_base_displacement(), [0.2, 0.0, 0.0], atol=1e-9)
    assert np.all(w.left[:, 2] >= 0) and np.all(w.right[:, 2] >= 0)
    assert w.left[-1, 2] == 0 and w.right[-1, 2] == 0
    assert max(w.left[:, 2].max(), w.right[:, 2].max()) == pytest.approx(g.step_height, rel=0.05)


def test_bad_gait_parameters():
    """Out-of-range gait parameters raise naming the parameter."""
    with pytest.raises(InvalidParameterError, match='t_single'):
        sw.GaitParams(t_single=-1.0)
