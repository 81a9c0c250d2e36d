# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Feature tracker (§5.1) on poster views rendered at known poses (ground truth from eq. (10))."""

import dataclasses

import cv2
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.sim.texture import poster
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.tracker import FeatureTracker, TrackerParams, TrackStatus
import numpy as np
import pytest

K = sy.camera_matrix()
POSTER = sy.Poster(poster(), 1.2)
TARGET = sy.camera_pose(0.0, 0.0, 1.55, np.deg2rad(10.0))  # the paper: 1.55 m, 10 degrees


@pytest.fixture(scope='module')
def target_image():
    """Target (reference) image I*."""
    return sy.render(POSTER, K, TARGET)


@pytest.fixture()
def tracker(target_image):
    """Fresh tracker on the target image."""
    return FeatureTracker(target_image, K)


def _poster_corners_in_target():
    """Poster corners (4, 2) in target image pixels (the region where the homography holds)."""
    A = sy.texture_to_image(POSTER, K, TARGET)
    h, w = POSTER.texture.shape[:2]
    return ft.transfer(A, np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float))


def _transfer_error(G, pose):
    """Max error (px) of G against the ground truth at the poster corners of the target image."""
    G_gt, _ = sy.ground_truth_homography(K, TARGET, pose)
    c = _poster_corners_in_target()
    return float(np.max(np.linalg.norm(ft.transfer(G, c) - ft.transfer(G_gt, c), axis=1)))


def _pbvs_errors(G, pose):
    """
    PBVS translation (m) and rotation (deg) errors of the pose of F in F* from G.

    Decomposition by cv2.decomposeHomographyMat (independent of the package's decomposition);
    the solution whose normal is closest to the true one is taken (the disambiguation is not
    under test here), t = (t/d*) d* with the true d*.
    """
    R_gt, t_gt, n_gt, d = sy.ground_truth_motion(TARGET, pose)
    count, Rs, ts, ns = cv2.decomposeHomographyMat(G, K)
    k = min(range(count), key=lambda i: np.linalg.norm(ns[i].ravel() - n_gt))
    R, t = Rs[k], ts[k].ravel() * d
    # pose of the current camera F in the target frame F*: X* = R^T X - R^T t
    t_err = np.linalg.norm((-R.T @ t) - (-R_gt.T @ t_gt))
    cos = np.clip((np.trace(R.T @ R_gt) - 1.0) / 2.0, -1.0, 1.0)
    return float(t_err), float(np.degrees(np.arccos(cos)))


def test_renderer_homography_is_eq_10():
    """The rendering's texel->pixel maps compose to the eq. (10) homography (two constructions)."""
    for pose in (sy.camera_pose(0.3, -0.1, 2.2, -0.2, 0.05, 0.03),
                 sy.camera_pose(-0.2, 0.05, 1.1, 0.25)):
        G_render = sy.texture_to_image(POSTER, K, pose) @ np.linalg.inv(
            sy.texture_to_image(POSTER, K, TARGET))
        G_render /= G_render[2, 2]
        G_eq10, H = sy.ground_truth_homography(K, TARGET, pose)
        np.testing.assert_allclose(G_render, G_eq10, atol=1e-9)
        R, t, n, d = sy.ground_truth_motion(TARGET, pose)
        # the plane's points satisfy n^T X* = d* and map consistently: X = R X* + t
        X_star = np.linalg.inv(K) @ [320.0, 240.0, 1.0]
        X_star *= d / (n @ X_star)
        X = R @ X_star + t
        np.testing.assert_allclose(H @ X_star / (H @ X_star)[2], X / X[2], atol=1e-12)


@pytest.mark.parametrize('pose', [
    sy.camera_pose(0.0, 0.0, 1.0, np.deg2rad(10.0)),
    sy.camera_pose(0.15, -0.03, 1.5, 0.0, 0.02, 0.01),
    sy.camera_pose(-0.25, 0.04, 1.3, np.deg2rad(18.0), -0.03),
    sy.camera_pose(0.3, -0.05, 2.0, -0.12, 0.0, -0.02),
])
def test_pbvs_accuracy_at_1_to_2_m(tracker, pose):
    """Re-initialised and then tracked H give PBVS errors < 1 cm and < 0.5 deg at 1-2 m."""
    out = tracker.update(sy.render(POSTER, K, pose))
    assert out.status is TrackStatus.OK and out.reinitialised
    t_err, r_err = _pbvs_errors(out.G, pose)
    assert t_err < 0.01 and r_err < 0.5
    # a few tracked frames of small gait-like motion keep the accuracy
    for k in range(1, 4):
        p = sy.camera_pose(pose.c_poster[0] + 0.004 * k, pose.c_poster[1] + 0.006 * (-1) ** k,
                           -pose.c_poster[2] - 0.01 * k)
        p = sy.CameraPose(pose.R_poster_cam @ sy.rot_x(0.004 * (-1) ** k), p.c_poster)
        out = tracker.update(sy.render(POSTER, K, p))
        assert out.status is TrackStatus.OK and not out.reinitialised
        t_err, r_err = _pbvs_errors(out.G, p)
        assert t_err < 0.01 and r_err < 0.5
    # H is G normalized by K: K H K^-1 ~ G, middle singular value 1
    G_back = K @ out.H @ np.linalg.inv(K)
    np.testing.assert_allclose(G_back / G_back[2, 2], out.G, atol=1e-6)
    assert abs(np.linalg.svd(out.H, compute_uv=False)[1] - 1.0) < 1e-9


def test_walking_sequence_20_s(tracker):
    """
    240 frames at 12 Hz of a bobbing, swaying approach with blur, brightness, occlusion.

    Never more than 2 consecutive frames without a homography, >= 30 inliers in every frame,
    and the homography stays tied to the target (no drift): transfer error < 3 px.
    """
    poses = sy.gait_sequence(240, 12.0, seed=2)
    rng = np.random.default_rng(5)
    run = worst_run = 0
    for k, pose in enumerate(poses):
        out = tracker.update(sy.gait_degradation(sy.render(POSTER, K, pose), k, rng))
        if out.status is TrackStatus.OK:
            run = 0
            assert out.inlier_count >= 30, k
            assert _transfer_error(out.G, pose) < 3.0, k
            assert out.rms_px < 1.5
        else:
            run += 1
            worst_run = max(worst_run, run)
            assert out.G is None and out.H is None
        assert worst_run <= 2, k


def test_lost_and_recovered(tracker, target_image):
    """Target out of view: reinitialising, then lost after 3 frames, no H; then recovered."""
    assert tracker.update(target_image).ok
    blank = sy.add_noise(np.full((480, 640, 3), 120, np.uint8), 8.0, np.random.default_rng(0))
    statuses = [tracker.update(blank) for _ in range(5)]
    assert [s.status for s in statuses] == [TrackStatus.REINITIALISING] * 2 + [
        TrackStatus.LOST] * 3
    assert all(s.G is None and s.H is None and s.reason for s in statuses)
    pose = sy.camera_pose(0.1, 0.0, 1.8, 0.05)
    out = tracker.update(sy.render(POSTER, K, pose))
    assert out.ok and out.reinitialised and _transfer_error(out.G, pose) < 1.0


def test_jump_triggers_reinitialisation(tracker):
    """A jump larger than max_jump_px is not tracked but re-detected (and is right)."""
    a = sy.camera_pose(0.0, 0.0, 1.6, 0.0)
    b = sy.camera_pose(0.45, 0.1, 1.2, 0.3)
    assert tracker.update(sy.render(POSTER, K, a)).ok
    out = tracker.update(sy.render(POSTER, K, b))
    assert out.ok and out.reinitialised and _transfer_error(out.G, b) < 1.0


@pytest.mark.parametrize('bad, words', [
    (np.zeros((480, 640, 3), np.uint8), 'black'),
    (np.zeros((240, 320, 3), np.uint8) + 100, 'size'),
    (np.zeros((480, 640), np.uint16), 'encoding'),
    (np.zeros((480, 640, 3), np.float32), 'encoding'),
    (np.zeros((0, 0), np.uint8), 'empty'),
    (np.zeros((480, 640, 2), np.uint8), 'shape'),
    (np.full((480, 640), 200, np.uint8), 'contrast'),
    (None, 'array'),
])
def test_bad_images_give_status(tracker, target_image, bad, words):
    """Bad frames: status LOST, no homography, a reason naming the problem; then recovery."""
    assert tracker.update(target_image).ok
    out = tracker.update(bad)
    assert out.status is TrackStatus.LOST and out.G is None and out.H is None
    assert words in out.reason
    assert tracker.update(target_image).ok


def test_boundary_errors(target_image):
    """Nonsense at construction raises InvalidInputError / InvalidParameterError."""
    with pytest.raises(InvalidInputError, match=r'shape \(3, 3\)'):
        FeatureTracker(target_image, np.eye(2))
    with pytest.raises(InvalidInputError, match='NaN or inf'):
        FeatureTracker(target_image, np.full((3, 3), np.nan))
    with pytest.raises(InvalidInputError, match='target_image'):
        FeatureTracker(np.zeros((480, 640, 3), np.uint8), K)
    with pytest.raises(InvalidParameterError, match='ransac_method'):
        TrackerParams(ransac_method='LMEDS_X')
    with pytest.raises(InvalidParameterError, match='ratio'):
        TrackerParams(ratio=1.5)


def test_output_is_frozen(tracker, target_image):
    """Outputs cannot be modified by a consumer (frozen dataclass, read-only arrays)."""
    out = tracker.update(target_image)
    with pytest.raises(dataclasses.FrozenInstanceError):
        out.G = None
    with pytest.raises(ValueError):
        out.G[0, 0] = 2.0
    assert out.points_target.shape == out.points_current.shape == (out.inlier_count, 2)
    # inlier correspondences agree with G to rms_px
    err = ft.transfer(out.G, out.points_target) - out.points_current
    assert np.sqrt(np.mean(np.sum(err ** 2, 1))) == pytest.approx(out.rms_px)


@pytest.mark.parametrize('method', sorted(ft.RANSAC_METHODS))
def test_every_robust_estimator_works(target_image, method):
    """Each OpenCV estimator compared in the benchmark gives an accurate re-initialisation."""
    tr = FeatureTracker(target_image, K, TrackerParams(ransac_method=method))
    pose = sy.camera_pose(0.2, -0.04, 2.1, -0.1)
    out = tr.update(sy.render(POSTER, K, pose))
    assert out.ok and _transfer_error(out.G, pose) < 1.0


def test_matching_agrees_with_bf_matcher():
    """Ratio test + cross-check equals OpenCV's brute-force matcher for one descriptor size."""
    g1 = cv2.cvtColor(sy.render(POSTER, K, TARGET), cv2.COLOR_RGB2GRAY)
    g2 = cv2.cvtColor(sy.render(POSTER, K, sy.camera_pose(0.1, 0, 1.8, 0.1)), cv2.COLOR_RGB2GRAY)
    cp = ft.CornerParams()
    a = ft.describe(g2, ft.detect_corners(g2, cp), (4.5,))
    b = ft.describe(g1, ft.detect_corners(g1, cp), (4.5,))
    ic, it = ft.match(a, b, 0.8, cross_check=True)
    bf = cv2.BFMatcher(cv2.NORM_L2)
    knn = bf.knnMatch(a.descriptors, b.descriptors, k=2)
    back = {m.queryIdx: m.trainIdx for m in bf.match(b.descriptors, a.descriptors)}
    expected = {(m.queryIdx, m.trainIdx) for m, n in knn
                if m.distance < 0.8 * n.distance and back.get(m.trainIdx) == m.queryIdx}
    got = set(zip(ic.tolist(), it.tolist()))
    assert len(got ^ expected) <= max(2, len(expected) // 100)  # float ties only
    assert len(got) > 50


@pytest.mark.slow
def test_walking_sequence_strong_gait(tracker):
    """
    Twice the bobbing and head motion of the default sequence (3 cm, 3 deg): same guarantees.

    Slow: another 240 rendered frames.
    """
    poses = sy.gait_sequence(240, 12.0, bob_m=0.03, sway_m=0.04, head_rad=np.deg2rad(3.0),
                             seed=2)
    rng = np.random.default_rng(5)
    run = 0
    for k, pose in enumerate(poses):
        out = tracker.update(sy.gait_degradation(sy.render(POSTER, K, pose), k, rng))
        run = 0 if out.ok else run + 1
        assert run <= 2, k
        if out.ok:
            assert out.inlier_count >= 30 and _transfer_error(out.G, pose) < 3.0, k
