# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""
The tracker over 20 s of the MuJoCo NAO really walking (gait bob and sway of the head camera).

Target: "tracking over a 20 s walking sequence with gait bobbing: never lost for more than 2
consecutive frames, and at least 30 inliers throughout", on rendered images. The walking
generator drives the dynamic simulation toward the poster (forward, turning, sideways, stop); the
head camera is rendered at the paper's 12 Hz and fed to the tracker against the target image taken
at the goal. Independent check of every homography: the ground truth of eq. (10) from the two
camera poses the simulator reports and the poster plane, G = K (R + t n^T / d) K^-1, compared by
the transfer error of points spread over the poster.
"""

from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.vision.tracker import FeatureTracker, TrackStatus
from humanoid_vs_ros.walking import WalkingPatternGenerator
import numpy as np

GOAL = (1.0, 0.0, 0.0)      # base pose of the target image [m, m, rad]
RATE = 12.0                 # camera rate [Hz] (the paper's)
DURATION = 20.0             # [s]
CONTROL = 100.0             # walking generator / executor rate [Hz]


def _reference(t: float) -> np.ndarray:
    """(v_x, v_y, w_z) in the base frame [m/s, m/s, rad/s]: stand, walk and turn, side, stop."""
    if t < 1.0:
        return np.zeros(3)
    if t < 9.0:
        return np.array([0.07, 0.0, 0.04])
    if t < 16.0:
        return np.array([0.05, -0.03, -0.05])
    return np.zeros(3)


def _ground_truth_G(K, T_w_target, T_w_cur, corners_world):
    """Return eq. (10)'s pixel homography target image -> current image (3, 3)."""
    T_cur_target = np.linalg.inv(T_w_cur) @ T_w_target
    R, t = T_cur_target[:3, :3], T_cur_target[:3, 3]
    X = (corners_world - T_w_target[:3, 3]) @ T_w_target[:3, :3]   # corners in the target frame
    n = np.cross(X[1] - X[0], X[3] - X[0])
    n /= np.linalg.norm(n)
    d = float(n @ X[0])
    G = K @ (R + np.outer(t, n) / d) @ np.linalg.inv(K)
    return G / G[2, 2], X


def _transfer_px(G_est, G_true, pts):
    """Return the largest distance [px] between the two homographies' images of pts (n, 2)."""
    def apply(G):
        q = np.c_[pts, np.ones(len(pts))] @ G.T
        return q[:, :2] / q[:, 2:]
    return float(np.max(np.linalg.norm(apply(G_est) - apply(G_true), axis=1)))


def test_tracking_20_s_of_rendered_dynamic_walking():
    s = RobotSim('poster', cameras=('CameraTop',))
    try:
        s.reset(stand_sample(*GOAL))
        K = s.intrinsics('CameraTop')
        target = s.render_rgb('CameraTop')
        T_w_target = s.camera_pose('CameraTop')
        wpg = WalkingPatternGenerator()
        first = wpg.step(np.zeros(3))
        s.reset(first)
        ex = WalkingExecutor(s, control_rate=CONTROL)
        tracker = FeatureTracker(target, K)
        corners = s.poster_corners_world()
        _, X_target = _ground_truth_G(K, T_w_target, T_w_target, corners)
        # points over the poster's visible area in the target image (the inner 80 %)
        u = np.linspace(0.1, 0.9, 5)
        P = np.array([X_target[0] + a * (X_target[1] - X_target[0])
                      + b * (X_target[3] - X_target[0]) for a in u for b in u])
        px = P @ K.T
        px = px[:, :2] / px[:, 2:]
        px = px[(px[:, 0] > 5) & (px[:, 0] < 635) & (px[:, 1] > 5) & (px[:, 1] < 475)]
        assert len(px) >= 9
        n_ticks = int(round(DURATION * CONTROL))
        frames, lost_run, worst_run, min_inliers, worst_px = 0, 0, 0, 10 ** 9, 0.0
        camera_xyz = []
        next_frame = 0.0
        for k in range(n_ticks):
            t = k / CONTROL
            st = ex.step(first if k == 0 else wpg.step(_reference(t)))
            assert not st.rejected
            assert s.torso_pose()[2, 3] > 0.25 and s.torso_tilt() < 0.3, f'fell at t={t:.2f}'
            if t + 1e-9 < next_frame:
                continue
            next_frame += 1.0 / RATE
            frames += 1
            T_w_cur = s.camera_pose('CameraTop')
            camera_xyz.append(T_w_cur[:3, 3])
            out = tracker.update(s.render_rgb('CameraTop'))
            if out.status is TrackStatus.OK:
                lost_run = 0
                min_inliers = min(min_inliers, out.inlier_count)
                G_true, _ = _ground_truth_G(K, T_w_target, T_w_cur, corners)
                worst_px = max(worst_px, _transfer_px(out.G / out.G[2, 2], G_true, px))
            else:
                lost_run += 1
                worst_run = max(worst_run, lost_run)
        assert frames == int(DURATION * RATE)
        # the sequence really has gait motion: the head camera bobs and sways
        # (residual about its one-gait-cycle moving average, 17 frames = 1.4 s, while walking)
        xyz = np.asarray(camera_xyz)
        box = np.ones(17) / 17
        walk = slice(24, 16 * 12 - 8)
        resid = np.stack([xyz[:, i] - np.convolve(xyz[:, i], box, 'same') for i in range(3)], 1)
        sway, bob = np.ptp(resid[walk, 1]), np.ptp(resid[walk, 2])
        print(f'camera sway {sway:.4f} m, bob {bob:.4f} m, worst transfer {worst_px:.2f} px, '
              f'min inliers {min_inliers}, worst lost run {worst_run}')
        assert sway > 0.05 and bob > 0.002, (sway, bob)
        assert worst_run <= 2, f'{worst_run} consecutive frames without a homography'
        assert min_inliers >= 30, f'only {min_inliers} inliers in some frame'
        assert worst_px < 3.0, f'transfer error {worst_px:.2f} px against eq. (10)'
        # the robot walked toward the poster (the last frame near the goal's view)
        assert s.base_pose2d()[0] > 0.6
    finally:
        s.close()
