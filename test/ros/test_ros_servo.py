"""Servo controller node: the /vs/task codec and the node's wiring (real rclpy)."""

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from humanoid_vs_ros.core.servo_task import head_camera_pose, servo_task, ServoConfig, ServoOutput
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.lockstep.barrier import LockstepClock, wait_until
from humanoid_vs_ros.nodes import servo_controller as sc
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros.executors import make_executor
from humanoid_vs_ros.testing.synthetic import pose_pixel_homography
import numpy as np
import pytest
import rclpy
import rclpy.utilities
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Float64MultiArray

K = np.array([[550.0, 0.0, 320.0], [0.0, 550.0, 240.0], [0.0, 0.0, 1.0]])


def test_task_message_round_trip_and_empty():
    out = ServoOutput(e=np.arange(6.0), L_hat=np.eye(6) * 2, M=np.eye(6) * 3,
                      decomposition=None)
    msg = msgs.task_to_msg(out.e, out.L_hat, out.M)
    assert msg.layout.dim[0].size == 13                  # no geometry: the 13-row layout
    e, L, M, geometry = msgs.msg_to_task(msg)
    np.testing.assert_array_equal(e, out.e)
    np.testing.assert_array_equal(L, out.L_hat)
    np.testing.assert_array_equal(M, out.M)
    assert geometry is None
    assert msgs.msg_to_task(msgs.task_to_msg(None)) is None


def _ibvs_task(walking_projection):
    R = Rotation.from_rotvec([0.0, 0.2, 0.05]).as_matrix()
    G = pose_pixel_homography(K, R, np.array([0.1, 0.0, -0.9]), np.array([0.0, 0.0, 1.0]), 1.5)
    cfg = ServoConfig(scheme='ibvs', ibvs_interaction='at_goal', d_target=1.5,
                      m_star=(0.05, -0.1), walking_projection=walking_projection,
                      walking_projection_weights=(1.0, 1.0, 0.0, 0.0, 0.0, 1.0))
    return servo_task(G, K, cfg)


def test_task_message_carries_the_ibvs_geometry():
    """IBVS: 17 rows, the geometry back bit for bit (weights None = no walking projection)."""
    for projection in (False, True):
        out = _ibvs_task(projection)
        msg = msgs.task_to_msg(out.law_error, out.L_hat, out.M, out.geometry)
        assert msg.layout.dim[0].size == 17 and msg.layout.dim[0].label == 'task_e_Lhat_M'
        e, L, M, geo = msgs.msg_to_task(msg)
        np.testing.assert_array_equal(e, out.law_error)
        np.testing.assert_array_equal(L, out.L_hat)
        np.testing.assert_array_equal(M, out.M)
        for name in ('H', 'n_over_d', 'm_star'):
            np.testing.assert_array_equal(getattr(geo, name), getattr(out.geometry, name))
        if projection:
            np.testing.assert_array_equal(geo.weights, [1.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        else:
            assert geo.weights is None


def test_task_message_rejects_bad_sizes_and_bad_geometry():
    out = _ibvs_task(True)
    good = msgs.task_to_msg(out.law_error, out.L_hat, out.M, out.geometry)
    a = np.asarray(good.data).reshape(17, 6)

    def msg(rows):
        return msgs.numpy_to_float64_array(rows, 'task_e_Lhat_M')

    for rows, match in ((a[:14], '14 rows, expected 13'), (a[:, :5], r'shape \(17, 5\)'),
                        (np.vstack([a, a[:1]]), '18 rows')):
        with pytest.raises(InvalidInputError, match=match):
            msgs.msg_to_task(msg(rows))
    short = msg(a)
    short.data = short.data[:-1]
    with pytest.raises(InvalidInputError, match='101 values, expected 102'):
        msgs.msg_to_task(short)
    wrong_label = msgs.numpy_to_float64_array(a, 'e')
    with pytest.raises(InvalidInputError, match="label is 'e'"):
        msgs.msg_to_task(wrong_label)
    for edit, match in (((14, 5), 'reserved'), ((15, 4), 'm_star'), ((13, 0), 'Euclidean'),
                        ((16, 5), 'weights')):
        bad = a.copy()
        if edit == (13, 0):
            bad[13:16, :3] *= 2.0                       # H not Euclidean-scaled
        elif edit == (16, 5):
            bad[16] = [1.0, -1.0, 0.0, 0.0, 0.0, 1.0]   # a negative weight
        else:
            bad[edit] = 2.0
        with pytest.raises(InvalidInputError, match=match):
            msgs.msg_to_task(msg(bad))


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
    G = pose_pixel_homography(K, R, t, np.array([0.0, 0.0, 1.0]), 1.5)
    pub_h = other.create_publisher(Float64MultiArray, '/vs/homography', 10)
    pub_k = other.create_publisher(CameraInfo, '/camera/front/camera_info', 10)
    got = []
    other.create_subscription(Float64MultiArray, '/vs/task_error',
                              lambda m: got.append(msgs.float64_array_to_numpy(m, 'e', (6,))), 10)

    def script(t):
        k = round(t / 0.01)
        pub_k.publish(msgs.camera_info_from_k(K, 640, 480, t, 'cam'))
        if k in (2, 3):
            pub_h.publish(msgs.homography_to_msg(G))
        elif k == 6:
            pub_h.publish(msgs.homography_to_msg(None))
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


def test_servo_node_tells_a_reinitialising_frame_from_a_lost_target(domain):
    """
    No homography and the tracker "reinitialising": a missing frame (no /vs/task; empty e).

    Tracker "lost", or no status at all: a declared loss (an empty /vs/task). The frame with a
    task also gives the base pose on /vs/base_pose, stamped with the tracker's image_stamp: the
    camera 0.3 m behind and 0.1 m right of the target view is the base at (-0.3, -0.1).
    """
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = make_executor(ctx)
    node = sc.ServoControllerNode(context=ctx, cli_args=['--ros-args', '-p', 'd_target:=1.5'])
    other = rclpy.create_node('other', context=ctx)
    for n in (node, other):
        ex.add_node(n)
    G = pose_pixel_homography(K, np.eye(3), np.array([0.1, 0.0, -0.3]),
                              np.array([0.0, 0.0, 1.0]), 1.5)
    pub_h = other.create_publisher(Float64MultiArray, '/vs/homography', 10)
    pub_s = other.create_publisher(DiagnosticStatus, '/vs/tracker_status', 10)
    pub_k = other.create_publisher(CameraInfo, '/camera/front/camera_info', 10)
    tasks, errors, poses = [], [], []
    other.create_subscription(Float64MultiArray, '/vs/task',
                              lambda m: tasks.append(msgs.msg_to_task(m)), 10)
    other.create_subscription(PoseStamped, '/vs/base_pose',
                              lambda m: poses.append(msgs.pose_stamped_to_numpy(m)), 10)
    other.create_subscription(Float64MultiArray, '/vs/task_error',
                              lambda m: errors.append(msgs.float64_array_to_numpy(m, 'e', (6,))),
                              10)
    frames = {2: (G, 'ok'), 4: (None, 'reinitialising'), 6: (None, 'lost'), 8: (None, None)}

    def script(t):
        k = round(t / 0.01)
        pub_k.publish(msgs.camera_info_from_k(K, 640, 480, t, 'cam'))
        if k in frames:
            H, state = frames[k]
            pub_h.publish(msgs.homography_to_msg(H))     # the tracker's order: H, then status
            if state is not None:
                pub_s.publish(DiagnosticStatus(values=[KeyValue(key='state', value=state),
                                                       KeyValue(key='image_stamp',
                                                                value=f'{t - 0.005:.9f}')]))
        return True

    clock = LockstepClock(other, 0.01, script, participants=['servo_controller'],
                          ack_timeout=5.0, t_end=0.1)
    try:
        for p in (pub_h, pub_s, pub_k, clock._pub):
            assert wait_until(ex, lambda: p.get_subscription_count() > 0, 20.0)
        clock.start()
        assert wait_until(ex, lambda: clock.finished, 30.0)
        wait_until(ex, lambda: False, 0.1)
        assert len(errors) == 4 and errors[0] is not None and errors[1:] == [None] * 3
        # the re-initialising frame publishes no task: the arbiter holds its last one
        assert len(tasks) == 3 and tasks[0] is not None and tasks[1:] == [None, None]
        assert len(poses) == 1
        R, p, stamp, frame = poses[0]
        assert frame == 'target_base' and stamp == pytest.approx(0.015, abs=1e-9)
        spec = {ps.name: ps.default for ps in sc.SPECS}
        T_bc = head_camera_pose(spec['camera_position_base'], spec['camera_pitch'])
        np.testing.assert_allclose(p[:2], (T_bc[:3, :3] @ [0.1, 0.0, -0.3])[:2], atol=1e-9)
        np.testing.assert_allclose(p[:2], [-0.3, -0.1], atol=0.01)
        np.testing.assert_allclose(R, np.eye(3), atol=1e-6)
    finally:
        ex.shutdown()
        node.destroy_node()
        other.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)
