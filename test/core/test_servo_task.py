"""The servo task: synthetic homographies of known poses give the known task (eqs. (8)-(20))."""

from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.testing.synthetic import pose_pixel_homography
import numpy as np
from scipy.spatial.transform import Rotation

K = np.array([[550.0, 0.0, 320.0], [0.0, 550.0, 240.0], [0.0, 0.0, 1.0]])


def test_pbvs_eye_in_hand_task_equals_the_pose():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = Rotation.from_rotvec(rng.normal(scale=0.15, size=3)).as_matrix()
        t = rng.normal(scale=0.2, size=3)
        G = pose_pixel_homography(K, R, t, np.array([0.0, 0.0, 1.0]), 1.5)
        G = G * rng.uniform(0.5, 3.0)                      # arbitrary projective scale
        # Two decompositions are valid (Malis and Vargas 2007): give the true current normal
        # as prior so this checks the wiring (G -> H -> (R, t) -> e), not the paper's rule.
        cfg = sc.ServoConfig(d_target=1.5, normal_prior=tuple(R.T @ [0.0, 0.0, 1.0]))
        out = sc.servo_task(G, K, cfg)
        np.testing.assert_allclose(out.e[:3], t, atol=1e-8)
        np.testing.assert_allclose(out.e[3:], Rotation.from_matrix(R).as_rotvec(), atol=1e-8)


def test_ibvs_error_is_zero_at_goal_and_matches_eq_11():
    cfg = sc.ServoConfig(scheme='ibvs', m_star=(0.1, -0.05))
    np.testing.assert_allclose(sc.servo_task(np.eye(3), K, cfg).e, 0.0, atol=1e-12)
    R = Rotation.from_rotvec([0.0, 0.1, 0.05]).as_matrix()
    t = np.array([0.1, 0.0, -0.2])
    G = pose_pixel_homography(K, R, t, np.array([0.0, 0.0, 1.0]), 1.0)
    out = sc.servo_task(G, K, cfg)
    H = np.linalg.inv(K) @ np.linalg.inv(G) @ K
    H = H / np.linalg.svd(H, compute_uv=False)[1]
    m = np.array([0.1, -0.05, 1.0])
    w = H - H.T
    np.testing.assert_allclose(out.e, np.r_[(H - np.eye(3)) @ m, w[2, 1], w[0, 2], w[1, 0]],
                               atol=1e-12)
    np.testing.assert_array_equal(out.L_hat, np.eye(6))


def test_eye_in_hand_twist_map_moves_the_camera_like_the_base():
    cfg = sc.ServoConfig(T_base_camera=sc.head_camera_pose((0.059, 0.0, 0.48), 0.0))
    M = sc.servo_task(np.eye(3), K, cfg).M
    # Base forward 1 m/s: the camera (optical z forward) moves along +z_cam.
    np.testing.assert_allclose(M @ [1, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], atol=1e-12)
    # Base yaw 1 rad/s: camera angular velocity -y_cam (y down); its centre moves left at
    # w x p = (0, 0.059, 0) in base, i.e. -x_cam.
    np.testing.assert_allclose(M @ [0, 0, 0, 0, 0, 1], [-0.059, 0, 0, 0, -1, 0], atol=1e-12)


def test_eye_to_hand_pbvs_task_and_twist_map_from_the_known_robot_pose():
    from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
    rot = Rotation.from_euler
    # Fixed camera looking down at the pattern on the robot's head (pattern z toward camera).
    T_C_des = pose_matrix(rot('xyz', [np.pi, 0.0, 0.3]).as_matrix(), [0.1, -0.05, 2.0])
    T_C_cur = pose_matrix(rot('xyz', [np.pi + 0.05, -0.04, 0.8]).as_matrix(), [0.5, 0.3, 2.1])
    T_base_pattern = pose_matrix(rot('z', 0.2).as_matrix(), [0.02, 0.0, 0.55])
    T_bar = T_C_des @ np.linalg.inv(T_C_cur)           # X_des = R_bar X_cur + t_bar in C
    R_bar, t_bar = T_bar[:3, :3], T_bar[:3, 3]

    def plane(T):                                      # pattern plane z_p = 0, in C
        n = -T[:3, 2]                                  # normal pointing away from the camera
        return n, float(n @ T[:3, 3])

    n_cur, d_cur = plane(T_C_cur)
    n_des, d_des = plane(T_C_des)
    assert d_cur > 0 and d_des > 0
    H = R_bar + np.outer(t_bar, n_cur) / d_cur         # current view -> desired view, eq. (15)
    G = K @ np.linalg.inv(H) @ np.linalg.inv(K)        # tracker: desired (reference) -> current
    cfg = sc.ServoConfig(configuration='eye_to_hand', d_target=d_des, normal_prior=tuple(n_cur),
                         T_base_pattern=T_base_pattern, T_camera_pattern_desired=T_C_des)
    out = sc.servo_task(G, K, cfg)
    np.testing.assert_allclose(out.e[:3], t_bar, atol=1e-8)
    np.testing.assert_allclose(out.e[3:], Rotation.from_matrix(R_bar).as_rotvec(), atol=1e-8)
    T_C_base = T_C_cur @ np.linalg.inv(T_base_pattern)
    np.testing.assert_allclose(out.M, adjoint(T_C_base), atol=1e-8)


def _project(K_, T_w_cam, X_w):
    """Pinhole pixels (N, 2) of world points (N, 3) (optical frame z forward)."""
    X = (np.linalg.inv(T_w_cam) @ np.c_[X_w, np.ones(len(X_w))].T)[:3]
    assert np.all(X[2] > 0)
    u = K_ @ X
    return (u[:2] / u[2]).T


def _se2_pose(x, y, yaw):
    from humanoid_vs_ros.core.spatial import pose_matrix
    return pose_matrix(Rotation.from_euler('z', yaw).as_matrix(), [x, y, 0.0])


def test_target_base_pose_is_the_base_in_the_goal_base_frame():
    """
    Eye-in-hand: T_target_base from G equals T_world_goal^-1 T_world_base (a second method).

    The poster corners are projected into the goal view and the current view (pinhole), G is
    fitted by cv2.findHomography, nothing of the servo's own homography model is used. The first
    case is the §5.2.2 start (the robot at the origin, the goal 1.55 m ahead turned by 10 deg),
    where the decomposition's current-view largest-n_z rule picks the other solution.
    """
    import cv2
    from humanoid_vs_ros.core import homography as hg
    T_base_cam = sc.head_camera_pose((0.0587, 0.0, 0.502), 0.0209)
    goal = _se2_pose(1.5784, 0.005, np.deg2rad(10.0))
    T_w_cam_goal = goal @ T_base_cam
    # a 1.2 x 0.9 m poster 1.512 m ahead of the goal camera, facing it (and 9 inner points)
    c = T_w_cam_goal[:3, 3] + 1.512 * T_w_cam_goal[:3, 2]
    right, down = T_w_cam_goal[:3, 0], T_w_cam_goal[:3, 1]
    grid = [c + a * 0.6 * right + b * 0.45 * down for a in (-1, 0, 1) for b in (-1, 0, 1)]
    grid += [c + 0.3 * right - 0.2 * down]
    grid = np.array(grid)
    ref = _project(K, T_w_cam_goal, grid)
    cfg = sc.ServoConfig(scheme='ibvs', ibvs_interaction='at_goal', d_target=1.512,
                         T_base_camera=T_base_cam)
    rng = np.random.default_rng(7)
    cases = [(0.0, 0.0, 0.0)] + [(rng.uniform(0.0, 1.4), rng.uniform(-0.4, 0.4),
                                  rng.uniform(-0.3, 0.4)) for _ in range(15)]
    for x, y, yaw in cases:
        base = _se2_pose(x, y, yaw)
        cur = _project(K, base @ T_base_cam, grid)
        G, _ = cv2.findHomography(ref, cur, 0)
        out = sc.servo_task(G, K, cfg)
        expected = np.linalg.inv(goal) @ base
        np.testing.assert_allclose(out.T_target_base, expected, atol=1e-5)   # 10 um
    # why not the decomposition: at the start its current-view rule picks the wrong solution
    G, _ = cv2.findHomography(ref, _project(K, T_base_cam, grid), 0)
    H = np.linalg.inv(np.linalg.inv(K) @ G @ K)
    dec = hg.decompose_homography(H)
    T_rule = T_base_cam @ sc.pose_matrix(dec.R, sc.task_functions.metric_translation(
        dec, 1.512)) @ np.linalg.inv(T_base_cam)
    assert np.linalg.norm(T_rule[:2, 3] - np.linalg.inv(goal)[:2, 3]) > 0.2
    # eye-to-hand has no such pose
    e2h = sc.ServoConfig(configuration='eye_to_hand', d_target=2.0)
    assert sc.servo_task(np.eye(3), K, e2h).T_target_base is None
