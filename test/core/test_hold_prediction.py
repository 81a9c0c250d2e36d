"""
The prediction of a late task through its homography (core.prediction), against posed scenes.

Independent checks: homographies built from projected plane points (the displaced homography and
the plane's n / d), finite differences of the servo's task on posed homographies far from the goal
(eye-in-hand on the poster, eye-to-hand with the fixed camera), and a 0.5 s hold at walking speed
through ServoArbiter against the servo's task of the walked pose (the plant: testing.planar_servo,
its own SE(2) step), with the linear prediction of the same hold for comparison.
"""

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core.hierarchy import visual_jacobian
from humanoid_vs_ros.core.prediction import HoldPrediction, predicted_error_rate
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.core.supervisor import ServoArbiter
from humanoid_vs_ros.errors import DegenerateGeometryError
from humanoid_vs_ros.testing.planar_servo import OverheadScene, PosterScene, step_pose
from humanoid_vs_ros.testing.synthetic import pose_pixel_homography
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

K = np.array([[550.0, 0.0, 320.0], [0.0, 550.0, 240.0], [0.0, 0.0, 1.0]])
DT = 0.01
WEIGHTS = (1.0, 1.0, 0.0, 0.0, 0.0, 1.0)   # the eye-to-hand IBVS config's walking projection


def _random_pose(rng, angle, dist):
    R = Rotation.from_rotvec(rng.normal(size=3) * angle).as_matrix()
    return pose_matrix(R, rng.normal(size=3) * dist)


def _project(X):
    return X / X[:, 2:3]


# --- geometry: the displaced homography against projected plane points -----------------------

def test_displaced_homography_and_plane_match_projected_plane_points():
    """H2 maps the plane points' projections in A2 onto those in B; n2/d2 X_A2 = 1 on them."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        T_b_a = _random_pose(rng, 0.3, 0.4)            # X_B = T_b_a X_A
        T_a_a2 = _random_pose(rng, 0.2, 0.2)           # X_A = T_a_a2 X_A2
        # a plane 2 m in front of A, tilted, and points on it
        n = np.array([0.2, -0.1, 1.0]) + rng.normal(size=3) * 0.1
        n /= np.linalg.norm(n)
        base, u, v = n * 2.0, np.cross(n, [1.0, 0, 0]), np.cross(n, [0, 1.0, 0])
        X_a = base + rng.uniform(-0.8, 0.8, (8, 1)) * u + rng.uniform(-0.8, 0.8, (8, 1)) * v
        to = lambda T, X: X @ T[:3, :3].T + T[:3, 3]   # noqa: E731
        X_b = to(T_b_a, X_a)
        X_a2 = to(np.linalg.inv(T_a_a2), X_a)
        H = hg.scale_euclidean(hg.homography_from_pose(T_b_a[:3, :3], T_b_a[:3, 3], n, 2.0))
        # the plane in A from the one in B, fitted on the points in B
        nd_b = np.linalg.lstsq(X_b, np.ones(len(X_b)), rcond=None)[0]
        nd_a = hg.plane_in_source_view(H, nd_b)
        np.testing.assert_allclose(X_a @ nd_a, 1.0, atol=1e-9)
        H2, nd_a2 = hg.displaced_homography(H, nd_a, T_a_a2)
        np.testing.assert_allclose(X_a2 @ nd_a2, 1.0, atol=1e-9)
        np.testing.assert_allclose(_project(_project(X_a2) @ H2.T), _project(X_b), atol=1e-9)
        # the Euclidean scale is kept: H2 = R2 + t2 n2^T / d2 has middle singular value 1
        assert np.linalg.svd(H2, compute_uv=False)[1] == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(DegenerateGeometryError, match='beyond the plane'):
        hg.displaced_homography(np.eye(3), [0.0, 0.0, 0.5], pose_matrix(np.eye(3), [0, 0, 2.5]))


# --- finite differences of posed homographies far from the goal --------------------------------

def _poster_servo(scene, walking_projection=False):
    cfg = sc.ServoConfig(scheme='ibvs', ibvs_interaction='at_goal', d_target=scene.d_goal,
                         target_normal=(0.0, 0.0, 1.0), m_star=scene.m_star[:2],
                         T_base_camera=scene.T_base_camera,
                         walking_projection=walking_projection,
                         walking_projection_weights=(1.0, 1.0, 1.0, 0.0, 1.0, 1.0))

    def task(q):
        T = scene.camera_in_goal(q)
        G = pose_pixel_homography(K, T[:3, :3], T[:3, 3], np.array([0.0, 0.0, 1.0]),
                                  scene.d_goal)
        return sc.servo_task(G, K, cfg)
    return task


def _eye_to_hand_servo():
    scene = OverheadScene()

    def task(q):
        return scene.servo_task(q, K, scheme='ibvs', ibvs_interaction='at_goal',
                                walking_projection=True, walking_projection_weights=WEIGHTS)
    return task


def _predicted_rate(out, config, nu, h=1e-6):
    """Central difference of the geometric prediction over +/- h s of nu (6,)."""
    changes = []
    for s in (1.0, -1.0):
        pred = HoldPrediction(out.L_hat, out.M, config, out.geometry)
        pred.advance(s * nu, h)
        changes.append(pred.change())
    return (changes[0] - changes[1]) / (2 * h)


CASES = [  # (configuration, q far from the goal (>= 1 m), walking twist (v_x, v_y, w_z))
    ('eye_in_hand', (-1.0, 0.0, 0.0), (0.1, 0.0, 0.0)),
    ('eye_in_hand', (-1.1, 0.4, -0.25), (0.08, -0.04, 0.2)),
    ('eye_to_hand', (-0.9, 0.45, 0.5), (0.08, -0.04, 0.2)),
    ('eye_to_hand', (-1.0, -0.3, -0.3), (0.1, 0.02, -0.3)),
]


@pytest.mark.parametrize('config, q, cmd', CASES)
def test_ibvs_prediction_matches_finite_differences_of_posed_homographies(config, q, cmd):
    """
    e_dot of the geometric prediction = d/dt of the servo's task of the walked pose, >= 1 m off.

    The linear model of the goal's L_hat misses it: 2.7x straight ahead on the poster at 1 m.
    """
    eye_to_hand = config == 'eye_to_hand'
    tasks = [_eye_to_hand_servo()] if eye_to_hand else [
        _poster_servo(PosterScene()), _poster_servo(PosterScene(), walking_projection=True)]
    q = np.array(q, float)
    nu = np.zeros(6)
    nu[[0, 1, 5]] = cmd
    ratios = []
    for task in tasks:
        out = task(q)
        assert out.geometry is not None
        h = 1e-6
        fd = (task(step_pose(q, cmd, h)).law_error - task(step_pose(q, cmd, -h)).law_error) / (
            2 * h)
        assert np.linalg.norm(fd) > 0.01
        np.testing.assert_allclose(_predicted_rate(out, config, nu), fd,
                                   atol=1e-7 * np.linalg.norm(fd) + 1e-9)
        linear = predicted_error_rate(visual_jacobian(out.L_hat, out.M), nu, config)
        assert np.linalg.norm(linear - fd) > 0.1 * np.linalg.norm(fd)
        ratios.append(np.linalg.norm(linear) / np.linalg.norm(fd))
    if not eye_to_hand and q[1] == 0.0:
        # straight at the poster from x m: e_v = t / d = (0, 0, -x / (d* + x)), so the true
        # e_dot = v d* / (d* + x)^2 against v / d* of the goal's L: ratio ((d* + x) / d*)^2
        d_star = PosterScene().d_goal
        assert ratios[0] == pytest.approx(((d_star - q[0]) / d_star) ** 2, rel=1e-6)


def test_the_frame_itself_is_predicted_as_the_servo_measured_it():
    """No displacement: e of the geometry is the servo's e (and e_law with the projection)."""
    scene = PosterScene()
    for config, out in (('eye_in_hand', _poster_servo(scene)((-1.2, 0.3, 0.2))),
                        ('eye_in_hand', _poster_servo(scene, True)((-1.2, 0.3, 0.2))),
                        ('eye_to_hand', _eye_to_hand_servo()((-0.9, 0.45, 0.5)))):
        np.testing.assert_array_equal(out.geometry.error(), out.e)
        pred = HoldPrediction(out.L_hat, out.M, config, out.geometry)
        np.testing.assert_array_equal(pred.change(), 0.0)
        pred.advance(np.zeros(6), 0.3)                 # standing still
        np.testing.assert_allclose(pred.change(), 0.0, atol=1e-15)
    # PBVS has no geometry: the linear model
    assert sc.servo_task(pose_pixel_homography(K, np.eye(3), np.array([0.1, 0, -0.3]),
                                               np.array([0.0, 0.0, 1.0]), 1.5),
                         K, sc.ServoConfig(d_target=1.5)).geometry is None


# --- a 0.5 s hold at walking speed through ServoArbiter ----------------------------------------

def _hold(task, config, q0, geometry: bool, hold=0.5):
    """
    Return (|predicted - measured e_law| at the end, |its change|): a frame, then ``hold`` s none.

    The exponential law saturated at 0.1 m/s, 0.5 rad/s walks the kinematic robot (SE(2) steps
    of the commands sent); the measured e is the servo's on the homography of the walked pose.
    """
    arb = ServoArbiter({'configuration': config, 'law': 'exponential', 'obstacle_mode': 'none',
                        'lambda_exponential': 2.0, 'stale_timeout': DT, 'hold_time': hold + DT,
                        'max_linear': 0.1, 'max_angular': 0.5})
    q = np.array(q0, float)
    out = task(q)
    arb.set_task(out.law_error, out.L_hat, out.M, out.geometry if geometry else None)
    n = int(round(hold / DT))
    speeds = []
    for k in range(n + 1):
        c = arb.step(k * DT)
        assert not c.stopped and c.held == (k >= 2)
        if k < n:
            q = step_pose(q, c.cmd, DT)
            speeds.append(np.hypot(c.cmd[0], c.cmd[1]))
    assert np.mean(speeds) > 0.09                                    # walking speed
    assert np.linalg.norm(q[:2] - np.asarray(q0)[:2]) > 0.045       # 5 cm walked on prediction
    measured = task(q).law_error
    return np.linalg.norm(c.e - measured), np.linalg.norm(measured - out.law_error)


@pytest.mark.parametrize('config, q0', [('eye_in_hand', (-1.2, 0.35, 0.25)),
                                        ('eye_to_hand', (-0.9, 0.45, 0.5))])
def test_a_half_second_hold_at_walking_speed_predicts_the_posed_task(config, q0):
    """
    The geometric prediction ends on the walked pose's task; the linear one is far off.

    Measured (the numbers behind the bounds), |e_law| change over the hold and |predicted -
    measured| at its end: eye-in-hand on the poster from 1.25 m, change 0.0196, geometric 4e-16,
    linear 0.0300 (153 % of the change: worse than no prediction); eye-to-hand from 1.19 m,
    change 0.0489, geometric 5e-16, linear 0.0149 (30 %).
    """
    task = (_eye_to_hand_servo() if config == 'eye_to_hand' else
            _poster_servo(PosterScene()))
    err_geo, moved = _hold(task, config, q0, geometry=True)
    err_lin, _ = _hold(task, config, q0, geometry=False)
    assert moved > 0.01
    assert err_geo < 1e-9 * moved + 1e-12
    assert err_lin > 0.2 * moved
