# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Obstacle memory: keeps the tube after it leaves the field of view (§5.2.2, Fig. 17)."""

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.robot import nao
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision.obstacle_depth import detect_obstacle, ObstacleObservation
from humanoid_vs_ros.vision.obstacle_depth import ObstacleStatus, point_in_view
from humanoid_vs_ros.vision.obstacle_memory import (MemoryParams, ObstacleMemory, ObstacleSource,
                                                    relative_pose)
import numpy as np
import pytest

SIZE = (640, 480)
K = sy.camera_matrix(SIZE[0], SIZE[1], nao.DEPTH_HFOV)
T_BASE_CAM = sy.depth_camera_pose()
TUBE_WORLD = np.array([0.9, 0.25])  # the paper's tube 0.9 m ahead, slightly to the left


def _se2(x, y, yaw):
    """Homogeneous 2D transform (3, 3)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0, 0, 1.0]])


def test_relative_pose_is_se2_composition():
    """relative_pose(a, b) = inv(T_a) T_b (independent matrix computation)."""
    a, b = (0.3, -0.2, 0.4), (0.8, 0.1, -0.3)
    M = np.linalg.inv(_se2(*a)) @ _se2(*b)
    d = relative_pose(a, b)
    np.testing.assert_allclose(d, [M[0, 2], M[1, 2], np.arctan2(M[1, 0], M[0, 0])], atol=1e-12)


def _walk(memory_enabled):
    """Walk forward and turn past the tube; return per-frame (truth_base, obs, estimate)."""
    mem = ObstacleMemory(MemoryParams(enabled=memory_enabled))
    poses = [(0.03 * k, 0.0, -0.012 * k) for k in range(30)]  # world x, y, yaw of the base

    def in_view(p):
        return point_in_view([p[0], p[1], 0.2], K, SIZE, T_BASE_CAM)

    out = []
    for k, pose in enumerate(poses):
        if k:
            mem.propagate(relative_pose(poses[k - 1], pose))
        q = np.linalg.inv(_se2(*pose)) @ [*TUBE_WORLD, 1.0]
        tube = sy.Cylinder(q[0], q[1], 0.05, 0.44)
        obs = detect_obstacle(sy.render_depth(K, SIZE, T_BASE_CAM, [tube]), K, T_BASE_CAM)
        out.append((q[:2], obs, mem.update(obs, 0.1 * k, in_view)))
    return out


def test_memory_keeps_obstacle_out_of_view():
    """After the tube leaves the view the memory still gives its position (< 3 cm)."""
    frames = _walk(True)
    seen = [f for f in frames if f[1].visible]
    unseen = [f for f in frames if not f[1].visible]
    assert seen and len(unseen) >= 5  # the tube really leaves the field of view
    for truth, obs, est in frames:
        assert est.available
        assert np.linalg.norm(est.position_base - truth) < 0.03
        assert est.source is (ObstacleSource.SEEN if obs.visible else ObstacleSource.REMEMBERED)
    # without memory the obstacle is simply lost (the paper's behaviour)
    assert not any(f[2].available for f in _walk(False) if not f[1].visible)


def _seen(x, y):
    """Return a visible observation at base (x, y)."""
    return ObstacleObservation(ObstacleStatus.VISIBLE, position_base=np.array([x, y]),
                               nearest_base=np.array([x - 0.05, y]), distance_m=0.0,
                               radius_m=0.05)


NOT_SEEN = ObstacleObservation(ObstacleStatus.NOT_VISIBLE)


def test_forget_horizon_and_removed_obstacle():
    """Forget after forget_after_s, and when in view but unseen for N frames."""
    mem = ObstacleMemory(MemoryParams(forget_after_s=2.0, unseen_in_view_frames=3))
    mem.update(_seen(1.0, 0.0), 0.0)
    assert mem.update(NOT_SEEN, 1.9).source is ObstacleSource.REMEMBERED
    assert mem.update(NOT_SEEN, 2.1).source is ObstacleSource.NONE
    mem.update(_seen(1.0, 0.0), 3.0)
    states = [mem.update(NOT_SEEN, 3.1 + 0.1 * i, lambda p: True).source for i in range(3)]
    assert states == [ObstacleSource.REMEMBERED] * 2 + [ObstacleSource.NONE]
    # invalid frames carry no information
    mem.update(_seen(1.0, 0.0), 4.0)
    bad = ObstacleObservation(ObstacleStatus.INVALID_INPUT, reason='nan')
    assert all(mem.update(bad, 4.1, lambda p: True).available for _ in range(5))


def test_propagation_against_world_transform():
    """Remembered position = world point expressed in the moved base (independent SE2)."""
    mem = ObstacleMemory()
    mem.update(_seen(1.2, -0.3), 0.0)
    a, b = (0.0, 0.0, 0.0), (0.4, 0.2, 0.7)
    mem.propagate(relative_pose(a, b))
    est = mem.update(NOT_SEEN, 0.5)
    q = np.linalg.inv(_se2(*b)) @ _se2(*a) @ [1.2, -0.3, 1.0]
    np.testing.assert_allclose(est.position_base, q[:2], atol=1e-12)
    with pytest.raises(InvalidInputError):
        mem.propagate([np.nan, 0, 0])
    with pytest.raises(InvalidParameterError):
        MemoryParams(forget_after_s=0.0)


def test_nearer_out_of_view_obstacle_is_kept_over_a_farther_sighting():
    """
    A farther object seen while the tube is beside the robot does not replace the tube.

    Scene of §5.2.2 after the robot has walked past the tube: the tube (world) is beside the base,
    outside the depth camera's view (checked with point_in_view), and the depth image holds only
    a second, farther cylinder. The expected positions are the world points expressed in the
    moved base by an independent SE(2) transform.
    """
    def in_view(p):
        return point_in_view([p[0], p[1], 0.2], K, SIZE, T_BASE_CAM)

    mem = ObstacleMemory(MemoryParams(associate_distance_m=0.3))
    start, moved = (0.0, 0.0, 0.0), (0.7, -0.35, 0.0)
    far_world = np.array([2.4, -0.2])

    def in_base(pose, p_world):
        return (np.linalg.inv(_se2(*pose)) @ [*p_world, 1.0])[:2]

    def observe(pose, worlds):
        tubes = [sy.Cylinder(*in_base(pose, w), 0.05, 0.44) for w in worlds]
        return detect_obstacle(sy.render_depth(K, SIZE, T_BASE_CAM, tubes), K, T_BASE_CAM)

    first = observe(start, [TUBE_WORLD])
    assert mem.update(first, 0.0, in_view).source is ObstacleSource.SEEN
    mem.propagate(relative_pose(start, moved))
    tube_b, far_b = in_base(moved, TUBE_WORLD), in_base(moved, far_world)
    assert not in_view(tube_b) and in_view(far_b)
    obs = observe(moved, [TUBE_WORLD, far_world])
    assert obs.visible and np.linalg.norm(obs.position_base - far_b) < 0.05
    est = mem.update(obs, 0.5, in_view)
    assert est.source is ObstacleSource.REMEMBERED
    assert np.linalg.norm(est.position_base - tube_b) < 0.03
    assert est.age_s == pytest.approx(0.5)
    # a sighting of the remembered obstacle itself (within associate_distance_m) replaces it
    near = _seen(*(tube_b + [0.1, 0.0]))
    assert mem.update(near, 0.6, in_view).source is ObstacleSource.SEEN
    # once the remembered obstacle is in view, a farther sighting replaces it (it was not seen)
    mem2 = ObstacleMemory(MemoryParams(associate_distance_m=0.3))
    mem2.update(_seen(1.0, 0.0), 0.0, in_view)
    assert in_view(np.array([1.0, 0.0]))
    est2 = mem2.update(_seen(2.0, 0.2), 0.1, in_view)
    assert est2.source is ObstacleSource.SEEN
    np.testing.assert_allclose(est2.position_base, [2.0, 0.2])
    with pytest.raises(InvalidParameterError, match='associate_distance_m'):
        MemoryParams(associate_distance_m=0.0)
