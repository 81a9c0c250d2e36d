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
