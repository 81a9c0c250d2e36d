# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Homography eq. (10): estimation, normalisation and decomposition against known geometry."""

import cv2
from humanoid_vs_ros.core.homography import (decompose_homography, estimate_homography,
                                             homography_decompositions, homography_from_pose,
                                             normalize_homography, pose_from_plane,
                                             scale_euclidean)
from humanoid_vs_ros.core.spatial import rotation_to_theta_u, theta_u_to_rotation
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
import numpy as np
import pytest

K_NAO = np.array([[556.0, 0.0, 320.0], [0.0, 556.0, 240.0], [0.0, 0.0, 1.0]])


def _random_config(rng, max_tilt_deg=40.0, rot_std=0.25, trans_std=0.4):
    """Return (R, t, n, d, X_A, X_B): a plane in front of both cameras, its points seen by both."""
    grid = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 7), np.linspace(-0.3, 0.3, 7)), -1)
    m = np.column_stack([grid.reshape(-1, 2), np.ones(49)])
    while True:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        n = theta_u_to_rotation(axis * np.deg2rad(rng.uniform(0, max_tilt_deg))) @ [0, 0, 1.0]
        d = rng.uniform(0.5, 3.0)
        R = theta_u_to_rotation(rng.normal(size=3) * rot_std)
        t = rng.normal(size=3) * trans_std
        depth = d / (m @ n)
        if np.any(depth <= 0):
            continue
        X_A = m * depth[:, None]
        X_B = X_A @ R.T + t
        if np.all(X_B[:, 2] > 0.1) and d + (R @ n) @ t > 0.1:
            return R, t, n, d, X_A, X_B


def _project(X, K):
    x = X @ K.T
    return x[:, :2] / x[:, 2:]


def test_homography_maps_points_of_a_to_b():
    rng = np.random.default_rng(3)
    R, t, n, d, X_A, X_B = _random_config(rng)
    H = homography_from_pose(R, t, n, d)
    m_B = (X_A / X_A[:, 2:]) @ H.T
    np.testing.assert_allclose(m_B / m_B[:, 2:], X_B / X_B[:, 2:], atol=1e-12)


def test_noise_free_decomposition_of_200_random_homographies():
    rng = np.random.default_rng(0)
    paper_rule_failures = 0
    for _ in range(200):
        R, t, n, d, X_A, _ = _random_config(rng)
        H = homography_from_pose(R, t, n, d) * rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 3.0)
        m_A = X_A / X_A[:, 2:]
        sols = homography_decompositions(H, points_a=m_A)
        assert 1 <= len(sols) <= 2
        assert any(np.allclose(s.R, R, atol=1e-6) and np.allclose(s.t_over_d, t / d, atol=1e-6)
                   for s in sols)
        # A prior normal within 2 degrees of the truth selects the right solution ...
        axis = np.cross(n, rng.normal(size=3))
        prior = theta_u_to_rotation(axis / np.linalg.norm(axis) * np.deg2rad(2.0)) @ n
        dec = decompose_homography(H, normal_prior=prior, points_a=m_A)
        np.testing.assert_allclose(dec.R, R, atol=1e-6)
        np.testing.assert_allclose(dec.t_over_d, t / d, atol=1e-6)
        np.testing.assert_allclose(dec.n, n, atol=1e-6)
        # ... and so does continuity with a slightly different previous solution.
        prev = decompose_homography(homography_from_pose(
            R @ theta_u_to_rotation([0.01, 0, 0]), t + 0.01, n, d), normal_prior=n)
        dec2 = decompose_homography(H, previous=prev, points_a=m_A)
        np.testing.assert_allclose(dec2.R, R, atol=1e-6)
        paper_rule_failures += not np.allclose(decompose_homography(H, points_a=m_A).R, R,
                                               atol=1e-6)
    # The paper's "largest n_z" rule alone is right for most but not all of these tilted planes.
    assert paper_rule_failures < 40


def test_pose_from_the_plane_known_in_b_of_200_random_homographies():
    """
    The plane (n_B, d_B) known in B gives the one pose (R, t), whatever the scale and sign of H.

    The same random configurations as the decomposition; the plane in B is n_B = R n, d_B = d +
    n_B^T t (independently: X_B = R X_A + t on n^T X_A = d).
    """
    rng = np.random.default_rng(5)
    for _ in range(200):
        R, t, n, d, X_A, X_B = _random_config(rng)
        n_b = R @ n
        d_b = d + n_b @ t
        np.testing.assert_allclose(X_B @ n_b, d_b, atol=1e-12)
        H = homography_from_pose(R, t, n, d) * rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 3.0)
        R_est, t_est = pose_from_plane(H, n_b * rng.uniform(0.5, 2.0), d_b)
        np.testing.assert_allclose(R_est, R, atol=1e-8)
        np.testing.assert_allclose(t_est, t, atol=1e-8)
    with pytest.raises(InvalidInputError, match='d_b'):
        pose_from_plane(np.eye(3), [0.0, 0.0, 1.0], 0.0)


def test_paper_rule_on_the_papers_geometry():
    """Target plane facing the camera (normal within 5 deg of the optical axis), modest motion."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        R, t, n, d, X_A, _ = _random_config(rng, max_tilt_deg=5.0, rot_std=0.05, trans_std=0.3)
        dec = decompose_homography(homography_from_pose(R, t, n, d), points_a=X_A / X_A[:, 2:])
        np.testing.assert_allclose(dec.R, R, atol=1e-6)
        np.testing.assert_allclose(dec.t_over_d, t / d, atol=1e-6)


def test_normalize_recovers_euclidean_homography_from_pixels():
    rng = np.random.default_rng(1)
    R, t, n, d, _, _ = _random_config(rng)
    H = homography_from_pose(R, t, n, d)
    G = K_NAO @ H @ np.linalg.inv(K_NAO) * -3.7
    np.testing.assert_allclose(normalize_homography(G, K_NAO), H, atol=1e-10)
    # The middle singular value of a Euclidean homography is 1 (Malis and Vargas 2007).
    assert np.linalg.svd(scale_euclidean(H), compute_uv=False)[1] == pytest.approx(1.0)


def test_noisy_estimate_through_find_homography():
    """
    50 points, 0.5 px noise, plane 0.5-3 m away.

    Stated tolerance (worst of 30 random scenes): 2.5 deg on R, 0.05 on t/d, 8 deg on n (the
    normal is the least observable part when t/d is small).
    """
    rng = np.random.default_rng(2)
    rot_err, t_err, n_err = [], [], []
    for _ in range(30):
        while True:
            R, t, n, d, _, _ = _random_config(rng, max_tilt_deg=20.0, rot_std=0.1)
            m = np.column_stack([rng.uniform(-0.5, 0.5, 50), rng.uniform(-0.4, 0.4, 50),
                                 np.ones(50)])
            X_A = m * (d / (m @ n))[:, None]
            X_B = X_A @ R.T + t
            u_a, u_b = _project(X_A, K_NAO), _project(X_B, K_NAO)
            if np.all(X_B[:, 2] > 0.1) and np.all((u_b > 0) & (u_b < [640, 480])):
                break
        noise = rng.normal(scale=0.5, size=(2, 50, 2))
        est = estimate_homography(u_a + noise[0], u_b + noise[1], K_NAO, threshold_px=3.0)
        assert est.inliers.sum() >= 45
        assert est.rms_px < 2.0
        dec = decompose_homography(est.H, normal_prior=n, points_a=m)
        rot_err.append(np.rad2deg(np.linalg.norm(rotation_to_theta_u(dec.R @ R.T))))
        t_err.append(np.linalg.norm(dec.t_over_d - t / d))
        n_err.append(np.rad2deg(np.arccos(np.clip(dec.n @ n, -1, 1))))
    assert max(rot_err) < 2.5 and max(t_err) < 0.05 and max(n_err) < 8.0


def test_rotation_only_returns_zero_translation():
    R = theta_u_to_rotation([0.1, -0.2, 0.05])
    G = K_NAO @ R @ np.linalg.inv(K_NAO)
    H = normalize_homography(G, K_NAO)
    dec = decompose_homography(H)
    assert dec.rotation_only
    np.testing.assert_allclose(dec.t_over_d, 0.0)
    np.testing.assert_allclose(dec.R, R, atol=1e-9)


def test_bad_input_raises_clear_errors():
    rng = np.random.default_rng(4)
    a = rng.uniform(0, 600, (10, 2))
    with pytest.raises(InvalidInputError, match='NaN'):
        estimate_homography(np.vstack([a[:-1], [np.nan, 1.0]]), a, K_NAO)
    with pytest.raises(InvalidInputError, match='inf'):
        estimate_homography(a, np.vstack([a[:-1], [np.inf, 1.0]]), K_NAO)
    with pytest.raises(DegenerateGeometryError, match='>= 4'):
        estimate_homography(a[:3], a[:3], K_NAO)
    with pytest.raises(InvalidInputError, match='K'):
        estimate_homography(a, a, np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match='K'):
        estimate_homography(a, a, np.diag([500.0, 500.0, 0.0]))
    with pytest.raises(InvalidInputError, match='shape'):
        estimate_homography(a[:, :1], a, K_NAO)
    collinear = np.column_stack([np.linspace(0, 100, 10), np.linspace(0, 50, 10)])
    with pytest.raises(DegenerateGeometryError):
        estimate_homography(collinear, collinear * 1.1, K_NAO)
    with pytest.raises(InvalidInputError, match='NaN'):
        decompose_homography(np.full((3, 3), np.nan))
    with pytest.raises(DegenerateGeometryError, match='singular'):
        decompose_homography(np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(InvalidInputError):
        normalize_homography(np.eye(3), np.eye(2))
    assert cv2.RANSAC  # the default method exists in this OpenCV build
