"""
The servo overlay on images rendered by the MuJoCo NAO: the desired points against eq. (10).

The desired position of a feature is where it is seen from the goal. Eq. (10) with the simulator's
camera poses and the poster plane maps each tracked current point to the goal view: that must be
the overlay's desired point; and with the robot at the goal (H = I) current and desired coincide.
"""

import cv2
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.sim.target_view import render_target_view
from humanoid_vs_ros.testing.synthetic import plane_in_camera
from humanoid_vs_ros.vision.overlay import CURRENT_RGB, DESIRED_RGB, draw_overlay
from humanoid_vs_ros.vision.overlay import overlay_points, ServoStatus, TRACK_RGB
from humanoid_vs_ros.vision.results import bad_input, FrameResult, Level
from humanoid_vs_ros.vision.tracker import FeatureTracker, track_frame
import numpy as np
import pytest

GOAL = (1.0, 0.0, 0.0)
CAM = 'CameraTop'


@pytest.fixture(scope='module')
def scene():
    s = RobotSim('poster', cameras=(CAM,))
    target = render_target_view(s, GOAL, 'head')
    T_w_goal = s.camera_pose(CAM)
    yield s, target, T_w_goal
    s.close()


def _eq10(K, T_w_goal, T_w_cur, corners, px):
    """Map current pixels (N, 2) to the goal view by eq. (10): m* ~ (R + t n^T / d) m."""
    T = np.linalg.inv(T_w_goal) @ T_w_cur                 # X_goal = R X_cur + t
    n, d = plane_in_camera(T_w_cur, corners)
    H = T[:3, :3] + np.outer(T[:3, 3], n) / d
    G = K @ H @ np.linalg.inv(K)
    q = np.c_[px, np.ones(len(px))] @ G.T
    return q[:, :2] / q[:, 2:]


@pytest.mark.parametrize('pose', [(0.7, -0.15, 0.10), (0.85, 0.10, -0.08)])
def test_desired_points_are_the_current_ones_seen_from_the_goal(scene, pose):
    s, target, T_w_goal = scene
    K = s.intrinsics(CAM)
    s.reset(stand_sample(*pose))
    current = s.render_rgb(CAM)
    res = track_frame(FeatureTracker(target, K), current)
    assert res.state == 'ok' and res.inliers >= 30
    cur, des = overlay_points(res)
    err = np.linalg.norm(_eq10(K, T_w_goal, s.camera_pose(CAM), s.poster_corners_world(), cur)
                         - des, axis=1)
    assert np.median(err) < 0.5 and np.percentile(err, 95) < 1.5, (np.median(err), err.max())
    assert np.median(np.linalg.norm(cur - des, axis=1)) > 10     # away from the goal here
    out = draw_overlay(current, res, ServoStatus(e_norm=0.4, h=0.2, h_t=0.0, t=1.0),
                       (target.shape[1], target.shape[0]))
    assert out.shape == current.shape and out.dtype == np.uint8
    inside = [(int(round(u)), int(round(v))) for u, v in des if 0 <= u < 640 and 30 <= v < 480]
    red = [tuple(out[v, u]) == DESIRED_RGB for u, v in inside]
    assert len(inside) > 20 and np.mean(red) > 0.8
    assert np.any(np.all(out[:22] == (40, 230, 40), axis=2))    # the status text, green: ok
    assert np.any(np.all(out == CURRENT_RGB, axis=2))


def test_at_the_goal_current_and_desired_points_coincide(scene):
    s, target, _ = scene
    s.reset(stand_sample(*GOAL))
    res = track_frame(FeatureTracker(target, s.intrinsics(CAM)), s.render_rgb(CAM))
    cur, des = overlay_points(res)
    assert res.state == 'ok' and len(cur) >= 30
    assert np.max(np.linalg.norm(cur - des, axis=1)) < 0.5      # H = I in eq. (10)


def test_a_lost_frame_shows_its_state_and_no_points(scene):
    _, target, _ = scene
    res = bad_input('all black image')
    out = draw_overlay(np.zeros_like(target), res, ServoStatus())
    assert overlay_points(res)[0].shape == (0, 2)
    assert not np.any(np.all(out == DESIRED_RGB, axis=2))
    assert np.any(out[:22] > 0) and np.any(out[-20:] > 0)          # state and reason written


@pytest.mark.parametrize('n', [12, 150, 400])
def test_marks_are_those_drawn_one_by_one(n):
    """The batched marks equal cv2.line / cv2.drawMarker / cv2.circle called point by point."""
    rng = np.random.default_rng(n)
    image = rng.integers(0, 256, (480, 640, 3), np.uint8)
    cur = rng.uniform(-30.0, 670.0, (n, 2))                  # some points off the image
    des = cur + rng.normal(0.0, 25.0, (n, 2))
    res = FrameResult(Level.OK, 'ok', points_target=des, points_current=cur)
    out = draw_overlay(image, res, ServoStatus())
    ref = image.copy()
    c, d = (np.round(a).astype(int) for a in overlay_points(res))
    r = 6 if res.inliers <= 40 else 3
    for (uc, vc), (ud, vd) in zip(c.tolist(), d.tolist()):
        cv2.line(ref, (uc, vc), (ud, vd), TRACK_RGB, 1, cv2.LINE_AA)
    for ud, vd in d.tolist():
        cv2.drawMarker(ref, (ud, vd), DESIRED_RGB, cv2.MARKER_CROSS, 2 * r + 2, 1)
    for uc, vc in c.tolist():
        cv2.circle(ref, (uc, vc), r, CURRENT_RGB, 1, cv2.LINE_AA)
    assert np.array_equal(out[22:], ref[22:])               # below the status bar
    assert not np.array_equal(out[22:], image[22:])
