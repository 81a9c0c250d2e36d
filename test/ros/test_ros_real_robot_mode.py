"""
The real-robot set-up of the README ("On a real NAO"): no /clock, wall-clock timers.

Tracker, servo controller and arbiter run with ``use_sim_time:=false`` and ``tick_source:=timer``
(what a user runs next to NAO's driver, whose walk engine takes ``/cmd_vel``); a stand-in for the
driver publishes a rendered head-camera image and its CameraInfo on ``camera/front/*`` at the
paper's 12 Hz, and the target image comes from a file (``target_image_file``).

Independent checks: the servo's PBVS task e of eq. (8) against the camera pose the simulator
reports (the current camera in the target camera's frame); ``/cmd_vel`` against eq. (4) applied
to that ground-truth e by hand (PBVS eye-in-hand: nu = -lambda e, which for e = (t, theta u) of
a camera behind the goal means walking forward); and, when the images stop, a zero ``/cmd_vel``
once the arbiter's hold time has passed (missing frames are held until then), that stays
zero, never a NaN.
"""

import math
import time

import cv2
from geometry_msgs.msg import Twist
from humanoid_vs_ros.core.spatial import rotation_to_theta_u
from humanoid_vs_ros.lockstep.barrier import wait_until
from humanoid_vs_ros.nodes import arbiter as arb_node
from humanoid_vs_ros.nodes import servo_controller as sc
from humanoid_vs_ros.nodes import tracker as tr_node
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros.executors import make_executor
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
import numpy as np
import pytest
import rclpy
import rclpy.utilities
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

GOAL = (1.0, 0.0, 0.0)          # base pose of the target view [m, m, rad]
START = (0.75, 0.08, 0.06)      # the robot 0.25 m behind, 8 cm left, turned 3.4 deg left
STALE = 0.3                     # arbiter stale_timeout [s] (wall time here)
HOLD = 0.4                      # arbiter hold_time: a late task is predicted this long [s]
WALL = ['-p', 'use_sim_time:=false', '-p', 'tick_source:=timer']


@pytest.fixture(scope='module')
def views(tmp_path_factory):
    s = RobotSim('poster', cameras=('CameraTop',))
    try:
        s.reset(stand_sample(*GOAL))
        target, T_w_target = s.render_rgb('CameraTop'), s.camera_pose('CameraTop')
        s.reset(stand_sample(*START))
        current, T_w_cur = s.render_rgb('CameraTop'), s.camera_pose('CameraTop')
        K = s.intrinsics('CameraTop')
    finally:
        s.close()
    path = tmp_path_factory.mktemp('target') / 'target.png'
    cv2.imwrite(str(path), cv2.cvtColor(target, cv2.COLOR_RGB2BGR))
    return path, current, K, np.linalg.inv(T_w_target) @ T_w_cur


def test_timer_driven_nodes_without_clock_servo_toward_the_goal_and_stop(domain, views):
    target_file, image, K, T_target_cur = views
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = make_executor(ctx)
    nodes = [
        tr_node.TrackerNode(context=ctx, cli_args=['--ros-args', *WALL, '-p',
                                                   'control_period:=0.05', '-p',
                                                   f'target_image_file:={target_file}']),
        sc.ServoControllerNode(context=ctx, cli_args=['--ros-args', *WALL, '-p',
                                                      'control_period:=0.05', '-p',
                                                      'scheme:=pbvs', '-p', 'd_target:=1.55']),
        arb_node.ArbiterNode(context=ctx, cli_args=['--ros-args', *WALL, '-p', 'law:=exponential',
                                                    '-p', 'lambda_exponential:=0.15', '-p',
                                                    f'stale_timeout:={STALE}', '-p',
                                                    f'hold_time:={HOLD}', '-p',
                                                    'max_linear:=1.0', '-p', 'max_angular:=5.0',
                                                    '-p', 'walking_limits:=isotropic']),
    ]
    driver = rclpy.create_node('driver', context=ctx)
    for n in (*nodes, driver):
        ex.add_node(n)
    pub_img = driver.create_publisher(Image, '/camera/front/image_raw', 10)
    pub_k = driver.create_publisher(CameraInfo, '/camera/front/camera_info', 10)
    cmd, task = [], []
    driver.create_subscription(Twist, '/cmd_vel', lambda m: cmd.append(
        (time.monotonic(), m.linear.x, m.linear.y, m.angular.z)), 100)
    driver.create_subscription(Float64MultiArray, '/vs/task_error', lambda m: task.append(
        msgs.float64_array_to_numpy(m, 'e', (6,))), 100)
    sending = [True]

    def camera():
        if sending[0]:
            now = driver.get_clock().now().nanoseconds * 1e-9
            pub_k.publish(msgs.camera_info_from_k(K, 640, 480, now, 'CameraTop_optical_frame'))
            pub_img.publish(msgs.numpy_to_image(image, 'rgb8', now, 'CameraTop_optical_frame'))

    driver.create_timer(1.0 / 12.0, camera)
    try:
        def moving():
            return sum(1 for c in cmd if c[1] != 0.0) >= 10 and len(task) >= 5

        assert wait_until(ex, moving, 60.0)
        # e of eq. (8): the current camera's pose in the target frame (t, theta u)
        e_true = np.r_[T_target_cur[:3, 3], rotation_to_theta_u(T_target_cur[:3, :3])]
        e = [x for x in task if x is not None][-1]
        np.testing.assert_allclose(e[:3], e_true[:3], atol=0.01)   # target: < 1 cm
        np.testing.assert_allclose(e[3:], e_true[3:], atol=np.deg2rad(0.5))
        # eq. (4) on the ground-truth e by hand: nu_cam = -lambda e; the head camera's +z is the
        # base's +x, its -x the base's +y and its -y the base's +z (README conventions), so
        # v_x = -lambda t_z, v_y = lambda t_x, w_z = lambda theta_u_y; the tolerances cover the
        # 1 cm / 0.5 deg of e, the camera's 5.9 cm lever arm on w_z and its pitch.
        lam = 0.15
        # the latest moving command (on a loaded machine a frame can come later than the wall
        # hold time, and the arbiter then sends a zero until the next one)
        _, vx, vy, wz = next(c for c in reversed(cmd) if c[1] != 0.0)
        assert all(math.isfinite(v) for c in cmd for v in c[1:])
        assert vx == pytest.approx(-lam * e_true[2], abs=0.003) and vx > 0.03  # toward the poster
        assert vy == pytest.approx(lam * e_true[0], abs=0.003) and vy < 0.0    # right, to the axis
        assert wz == pytest.approx(lam * e_true[4], abs=0.0015) and wz < 0.0   # turns back right
        # the driver stops publishing: /cmd_vel goes to zero once the arbiter's hold time is
        # over (the arbiter's own tests time it in sim time; a wall-clock bound here would
        # depend on the machine's load) and stays zero for more than the stale timeout, never
        # NaN
        sending[0] = False
        t_stop = time.monotonic()
        assert wait_until(ex, lambda: cmd[-1][0] > t_stop and cmd[-1][1:] == (0.0, 0.0, 0.0),
                          60.0)
        n_zero = len(cmd)
        assert wait_until(ex, lambda: cmd[-1][0] - cmd[n_zero - 1][0] > 2 * STALE, 60.0)
        assert all(c[1:] == (0.0, 0.0, 0.0) for c in cmd[n_zero - 1:])   # and stays stopped
        assert all(math.isfinite(v) for c in cmd for v in c[1:])
    finally:
        ex.shutdown()
        for n in (*nodes, driver):
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)
