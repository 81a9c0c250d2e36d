"""The /vs/scene items against the simulator's ground truth, computed another way."""

import math

from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.robot.walking_types import Footstep
from humanoid_vs_ros.sim.scene_markers import footstep_items, perceived_obstacle_items
from humanoid_vs_ros.sim.scene_markers import SceneModel, Trails
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
import mujoco
import numpy as np
import pytest

NAO = load_profile('nao')

GOAL = (1.55, 0.0, 0.17453)


@pytest.fixture(scope='module')
def sim():
    s = RobotSim('eye_in_hand_s522')
    s.reset(stand_sample(0.3, -0.2, 0.4))
    s.step(50)                        # 0.1 s of physics: the robot settles, nothing is exact
    yield s
    s.close()


def _quat_matrix(q):
    """Rotation matrix of a MuJoCo quaternion (w, x, y, z)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float))
    return R.reshape(3, 3)


def test_every_robot_marker_is_its_geom_composed_with_its_body_pose(sim):
    """Body pose (MuJoCo's xpos/xquat) times the geom's local pose from the model, item by item."""
    m, d = sim.model, sim.data
    items = {it.marker_id: it for it in SceneModel(sim).robot_items()}
    checked = 0
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if int(m.body_rootid[b]) != sim.torso_id:
            continue
        T_body = np.eye(4)
        T_body[:3, :3], T_body[:3, 3] = _quat_matrix(d.xquat[b]), d.xpos[b]
        T_local = np.eye(4)
        T_local[:3, :3], T_local[:3, 3] = _quat_matrix(m.geom_quat[g]), m.geom_pos[g]
        T = T_body @ T_local
        it = items[3 * g]
        np.testing.assert_allclose(it.pose, T, atol=1e-9)
        if it.shape == 'cylinder' and int(m.geom_type[g]) == mujoco.mjtGeom.mjGEOM_CAPSULE:
            h = m.geom_size[g][1]
            for k, sign in ((1, 1.0), (2, -1.0)):       # the capsule's end spheres
                np.testing.assert_allclose(items[3 * g + k].pose[:3, 3],
                                           T[:3, 3] + sign * h * T[:3, 2], atol=1e-9)
        checked += 1
    assert checked >= 20


def test_the_soles_stand_on_the_floor_where_the_sole_sites_are(sim):
    """Physical invariant: a standing robot's sole boxes touch z = 0 under the sole sites."""
    items = {it.marker_id: it for it in SceneModel(sim).robot_items()}
    for side, name in (('left', 'l_sole'), ('right', 'r_sole')):
        g = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, name)
        it = items[3 * g]
        bottom = it.pose[:3, 3] - it.pose[:3, 2] * it.scale[2] / 2
        x, y, _, yaw = sim.sole_pose(side)
        assert abs(bottom[2]) < 2e-3                          # on the floor (contact depth)
        outline = NAO.foot_outline(side)
        assert it.scale[0] == pytest.approx(outline[1] - outline[0], abs=1e-6)
        assert math.atan2(it.pose[1, 0], it.pose[0, 0]) == pytest.approx(yaw, abs=2e-3)
        assert np.hypot(bottom[0] - x, bottom[1] - y) < 0.09   # the site is on the sole


def test_world_poster_obstacle_circle_and_goal(sim):
    sm = SceneModel(sim, security_distance=0.5, goal=GOAL)
    items = sm.static_items()
    tri = next(it for it in items if it.shape == 'triangles')
    pts = tri.world_points()
    corners = sim.poster_corners_world()                 # TL, TR, BR, BL from the scene config
    c, R = sim.scene.poster.frame()
    local = (pts - c) @ R                                 # in the poster frame
    np.testing.assert_allclose(local[:, 2], 0.002, atol=1e-12)           # on its face
    lc = (corners - c) @ R
    assert local[:, 0].min() == pytest.approx(lc[:, 0].min(), abs=1e-12)
    assert local[:, 1].max() == pytest.approx(lc[:, 1].max(), abs=1e-12)
    # image row 0 is at the top: the first cell's colour is the mean of the top-left block
    from humanoid_vs_ros.sim import texture
    img = texture.poster(seed=sim.scene.poster.seed)
    block = img[:img.shape[0] // 24, :img.shape[1] // 32].reshape(-1, 3).mean(axis=0) / 255
    np.testing.assert_allclose(tri.colors[0, :3], block, atol=1e-9)
    assert local[0, 1] == pytest.approx(lc[:, 1].max()) and \
        local[0, 0] == pytest.approx(lc[:, 0].min())
    tube = sim.obstacle_poses()['tube']
    cyl = [it for it in items if it.ns == 'world' and it.shape == 'cylinder']
    assert len(cyl) == 1
    np.testing.assert_allclose(cyl[0].pose[:3, 3], tube[:3, 3], atol=1e-12)
    cfg = sim.scene.obstacles[0]
    assert cyl[0].scale[0] == pytest.approx(2 * cfg.size[0])
    circle = next(it for it in items if it.ns == 'security_circle')
    r = np.hypot(*(circle.world_points()[:, :2] - tube[:2, 3]).T)
    np.testing.assert_allclose(r, 0.5, atol=1e-12)
    arrow = next(it for it in items if it.ns == 'goal' and it.shape == 'arrow')
    np.testing.assert_allclose(arrow.pose[:2, 3], GOAL[:2], atol=1e-12)
    assert math.atan2(arrow.pose[1, 0], arrow.pose[0, 0]) == pytest.approx(GOAL[2])
    assert not [it for it in SceneModel(sim).static_items() if it.ns == 'security_circle']


def test_trails_follow_the_com_and_keep_their_ends_when_decimated():
    tr = Trails(max_points=10)
    for i in range(25):
        tr.add(np.array([0.01 * i, 0.0, 0.26]), np.array([0.01 * i, 0.02]) if i % 5 else None)
    items = {it.ns: it for it in tr.items()}
    com = items['com_trail'].points
    assert len(com) <= 10 and com[0][0] == 0.0 and com[-1][0] == pytest.approx(0.24)
    assert np.all(np.diff(com[:, 0]) > 0)
    assert np.all(items['zmp_trail'].points[:, 2] == pytest.approx(0.003))
    tr.add(np.array([np.nan, 0, 0]), np.array([np.nan, np.nan]))     # airborne / invalid: skipped
    assert len(tr.items()[0].points) == len(com)


def test_footstep_outlines_are_the_nao_soles_at_the_planned_poses():
    steps = [Footstep('left', 1.0, 0.05, 0.3, 0.0), Footstep('right', 1.1, -0.05, -0.2, 0.7)]
    (it,) = footstep_items(steps, NAO)
    pts = it.world_points()
    assert it.shape == 'line_list' and len(pts) == 16
    for k, f in enumerate(steps):
        seg = pts[8 * k:8 * k + 8:2]                  # the four corners of this sole
        c, s = math.cos(f.yaw), math.sin(f.yaw)
        local = (seg[:, :2] - [f.x, f.y]) @ np.array([[c, -s], [s, c]])
        x0, x1, y0, y1 = NAO.foot_outline(f.side)
        np.testing.assert_allclose(sorted(set(np.round(local[:, 0], 12))), [x0, x1], atol=1e-12)
        np.testing.assert_allclose(sorted(set(np.round(local[:, 1], 12))), [y0, y1], atol=1e-12)
    assert footstep_items([], NAO)[0].shape == 'delete'


def test_perceived_obstacle_seen_remembered_and_gone():
    seen = perceived_obstacle_items((0.9, 0.12), 0.05, remembered=False)
    kept = perceived_obstacle_items((0.9, 0.12), float('nan'), remembered=True)
    assert seen[0].pose[:2, 3].tolist() == [0.9, 0.12] and seen[0].scale[0] == 0.1
    assert kept[0].rgba != seen[0].rgba and kept[0].rgba[3] < seen[0].rgba[3]
    assert [it.shape for it in perceived_obstacle_items(None, 0.05, False)] == ['delete'] * 2


def test_decimated_trails_are_every_other_point_of_what_was_added():
    """Against a list kept by hand: append, and past max_points keep items 0, 2, 4, ..."""
    rng = np.random.default_rng(5)
    tr, ref = Trails(max_points=7), []
    for i in range(60):
        p = rng.normal(size=3)
        if i % 9 == 4:
            p[1] = np.nan                                # not finite: not added
        tr.add(p, None)
        if np.all(np.isfinite(p)):
            ref.append(tuple(p))
            if len(ref) > 7:
                ref = ref[0::2]
        (item,) = tr.items() if len(ref) >= 2 else (None,)
        if item is not None:
            assert item.points.tolist() == [list(q) for q in ref]
