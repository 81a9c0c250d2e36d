"""Servo controller: synthetic homographies of known poses give the known task; node wiring."""

from humanoid_vs_ros.nodes import servo_controller as sc
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.lockstep import LockstepClock, wait_until
from humanoid_vs_ros.ros.runner import make_executor
import numpy as np
import rclpy
import rclpy.utilities
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Float64MultiArray

K = np.array([[550.0, 0.0, 320.0], [0.0, 550.0, 240.0], [0.0, 0.0, 1.0]])


def _tracker_homography(R, t, n_target, d_target):
    """
    Pixel homography target -> current for the pose (R, t) of the current camera in F*.

    X* = R X + t. Plane n*^T X* = d* in the target frame; in the current frame n = R^T n*,
    d = d* - n*^T t; current -> target Euclidean H = R + t n^T / d (eq. (10)).
    """
    n = R.T @ n_target
    d = d_target - n_target @ t
    H_cur_to_tgt = R + np.outer(t, n) / d
    return K @ np.linalg.inv(H_cur_to_tgt) @ np.linalg.inv(K)


def test_pbvs_eye_in_hand_task_equals_the_pose():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = Rotation.from_rotvec(rng.normal(scale=0.15, size=3)).as_matrix()
        t = rng.normal(scale=0.2, size=3)
        G = _tracker_homography(R, t, np.array([0.0, 0.0, 1.0]), 1.5)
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
    G = _tracker_homography(R, t, np.array([0.0, 0.0, 1.0]), 1.0)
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


def test_task_message_round_trip_and_empty():
    out = sc.ServoOutput(e=np.arange(6.0), L_hat=np.eye(6) * 2, M=np.eye(6) * 3,
                         decomposition=None)
    e, L, M = sc.unpack_task(sc.pack_task(out))
    np.testing.assert_array_equal(e, out.e)
    np.testing.assert_array_equal(L, out.L_hat)
    np.testing.assert_array_equal(M, out.M)
    assert sc.unpack_task(sc.pack_task(None)) is None


def test_servo_node_publishes_task_error_and_empty_on_loss(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = make_executor(ctx)
    node = sc.ServoControllerNode(context=ctx, cli_args=['--ros-args', '-p', 'd_target:=1.5'])
    other = rclpy.create_node('other', context=ctx)
    for n in (node, other):
        ex.add_node(n)
    R = Rotation.from_rotvec([0.0, 0.2, 0.0]).as_matrix()
    t = np.array([0.1, 0.0, -0.3])
    G = _tracker_homography(R, t, np.array([0.0, 0.0, 1.0]), 1.5)
    pub_h = other.create_publisher(Float64MultiArray, '/vs/homography', 10)
    pub_k = other.create_publisher(CameraInfo, '/camera/front/camera_info', 10)
    got = []
    other.create_subscription(Float64MultiArray, '/vs/task_error',
                              lambda m: got.append(cv.float64_array_to_numpy(m, 'e', (6,))), 10)

    def script(t):
        k = round(t / 0.01)
        pub_k.publish(cv.camera_info_from_k(K, 640, 480, t, 'cam'))
        if k in (2, 3):
            pub_h.publish(cv.homography_to_msg(G))
        elif k == 6:
            pub_h.publish(cv.homography_to_msg(None))
        return True

    clock = LockstepClock(other, 0.01, script, participants=['servo_controller'],
                          ack_timeout=5.0, t_end=0.1)
    try:
        for p in (pub_h, pub_k, clock._pub):
            assert wait_until(ex, lambda: p.get_subscription_count() > 0, 20.0)
        clock.start()
        assert wait_until(ex, lambda: clock.finished, 30.0)
        wait_until(ex, lambda: False, 0.1)
        # two homographies (ticks 2, 3; one may be merged into the next tick), then the loss
        assert len(got) in (2, 3) and got[-1] is None
        for e in got[:-1]:
            np.testing.assert_allclose(e, np.r_[t, 0.0, 0.2, 0.0], atol=1e-8)
    finally:
        ex.shutdown()
        node.destroy_node()
        other.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)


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
