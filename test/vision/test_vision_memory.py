# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Obstacle memory: keeps the tube after it leaves the field of view (§5.2.2, Fig. 17)."""

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision.obstacle_depth import detect_obstacle, ObstacleObservation
from humanoid_vs_ros.vision.obstacle_depth import ObstacleStatus, point_in_view
from humanoid_vs_ros.vision.obstacle_memory import (MemoryParams, ObstacleMemory, ObstacleSource,
                                                    relative_pose)
import numpy as np
import pytest

NAO = load_profile('nao')

SIZE = (640, 480)
K = sy.camera_matrix(SIZE[0], SIZE[1], NAO.camera('depth').hfov)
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


# --- error bound: anchored on a drift-free pose, or carried by a biased odometry ------------

TUBE_S522 = np.array([0.9, 0.12])         # the §5.2.2 tube (world), d_s = 0.5 m
T_ANCHOR_WORLD = _se2(-1.55, 0.3, -0.17)  # an arbitrary fixed anchor frame (the target base)


def _s522_walk(n=90):
    """Return true base poses (n, 3) past the tube's right, with a ±2 cm / ±3 deg gait sway."""
    k = np.arange(n)
    x = 1.55 * k / (n - 1)
    y = -0.4 * np.sin(np.pi * x / 1.55) ** 2 + 0.02 * np.sin(np.pi * k / 4)
    slope = -0.4 * np.pi / 1.55 * np.sin(2 * np.pi * x / 1.55)
    yaw = np.arctan(slope) + np.deg2rad(3.0) * np.sin(np.pi * k / 4 + 1)
    return np.column_stack([x, y, yaw])


def _biased_odometry(poses, scale, heading_per_m):
    """Integrate the true frame-to-frame motion with a scale and a heading-rate bias."""
    odo = [np.asarray(poses[0], float)]
    for a, b in zip(poses[:-1], poses[1:]):
        d = relative_pose(a, b)
        step = float(np.hypot(d[0], d[1]))
        m = _se2(*odo[-1]) @ _se2(scale * d[0], scale * d[1], d[2] + heading_per_m * step)
        odo.append(np.array([m[0, 2], m[1, 2], np.arctan2(m[1, 0], m[0, 0])]))
    return np.array(odo)


def _run_memory(poses, odo, anchored, params=MemoryParams()):
    """
    Feed the memory one frame per pose; return [(truth_base, seen, RememberedObstacle)].

    The observation is the exact tube position while it is in view (point_in_view), so any error
    of a remembered position comes from the motion alone. ``anchored``: a bool per frame, whether
    the frame has its drift-free base pose (the truth in T_ANCHOR_WORLD).
    """
    mem = ObstacleMemory(params)
    out = []
    for k, pose in enumerate(poses):
        if k:
            mem.propagate(relative_pose(odo[k - 1], odo[k]))
        truth = (np.linalg.inv(_se2(*pose)) @ [*TUBE_S522, 1.0])[:2]
        seen = point_in_view([truth[0], truth[1], 0.2], K, SIZE, T_BASE_CAM, 0.5, 3.5)
        obs = _seen(*truth) if seen else NOT_SEEN
        T = T_ANCHOR_WORLD @ _se2(*pose)
        base_pose = [T[0, 2], T[1, 2], np.arctan2(T[1, 0], T[0, 0])] if anchored[k] else None
        out.append((truth, seen, mem.update(obs, 0.1 * k, base_pose=base_pose)))
    return out


def _remembered(frames):
    rem = [f for f in frames if not f[1]]
    assert len(rem) >= 20 and all(f[2].source is ObstacleSource.REMEMBERED for f in rem)
    return rem


def test_unbiased_odometry_recall_is_exact_and_the_bound_is_the_stated_one():
    """Exact odometry, no pose: the estimate is the truth; the bound is a + k * path walked."""
    poses = _s522_walk()
    p = MemoryParams()
    frames = _run_memory(poses, poses, [False] * len(poses))
    assert frames[0][1]
    for i, (truth, seen, est) in enumerate(frames):
        if seen:
            assert est.bound_m == 0.0
            last_seen = i
            continue
        np.testing.assert_allclose(est.position_base, truth, atol=1e-12)
        path = np.sum(np.hypot(*np.diff(poses[last_seen:i + 1, :2], axis=0).T))
        assert est.bound_m == pytest.approx(p.odometry_bound_m + p.odometry_bound_per_m * path)
        r = np.linalg.norm(truth)
        np.testing.assert_allclose(est.conservative_position(), truth * (r - est.bound_m) / r,
                                   atol=1e-12)
        assert not est.anchored
    _remembered(frames)


@pytest.mark.parametrize('scale, heading_per_m', [(1.05, 0.0), (1.0, np.deg2rad(3.0)),
                                                  (0.95, np.deg2rad(-3.0))])
def test_biased_odometry_stays_within_its_bound(scale, heading_per_m):
    """A 5 % scale or 3 deg/m heading bias: the true distance >= the one the arbiter gets."""
    poses = _s522_walk()
    frames = _run_memory(poses, _biased_odometry(poses, scale, heading_per_m),
                         [False] * len(poses))
    errors = []
    for truth, _, est in _remembered(frames):
        err = np.linalg.norm(est.position_base - truth)
        assert err <= est.bound_m
        assert np.linalg.norm(est.conservative_position()) <= np.linalg.norm(truth)
        errors.append(err)
    assert max(errors) > 0.01     # the bias is real: the odometry alone drifts by > 1 cm


def test_anchored_memory_ignores_a_strong_odometry_bias():
    """
    15 % scale + 10 deg/m heading bias: odometry alone breaks its bound, the anchor does not.

    With a drift-free pose at every frame the recall is the truth whatever the odometry, and the
    distance the arbiter gets is ||truth|| - anchor_bound_m.
    """
    poses = _s522_walk()
    odo = _biased_odometry(poses, 1.15, np.deg2rad(10.0))
    p = MemoryParams()
    alone = _remembered(_run_memory(poses, odo, [False] * len(poses)))
    assert any(np.linalg.norm(est.conservative_position()) > np.linalg.norm(truth)
               for truth, _, est in alone)   # this bias is beyond what the odometry bound covers
    for truth, _, est in _remembered(_run_memory(poses, odo, [True] * len(poses))):
        assert est.anchored
        np.testing.assert_allclose(est.position_base, truth, atol=1e-9)
        assert est.bound_m == pytest.approx(p.anchor_bound_m)
        assert np.linalg.norm(est.conservative_position()) == pytest.approx(
            np.linalg.norm(truth) - p.anchor_bound_m)


def test_pose_gaps_fall_back_on_the_odometry_and_re_anchor():
    """
    Pose gaps: the odometry carries the obstacle, the anchor takes it back.

    The bound grows on the odometry from the last recall, then returns to its anchored value with
    the exact recall; a sighting without a pose is anchored by the next pose.
    """
    poses = _s522_walk()
    odo = _biased_odometry(poses, 1.1, np.deg2rad(6.0))
    p = MemoryParams()
    n = len(poses)
    seen = [f[1] for f in _run_memory(poses, poses, [True] * n)]
    last_seen = max(i for i in range(n) if seen[i])
    gap = range(last_seen + 5, last_seen + 12)
    has_pose = [i not in gap and i != last_seen for i in range(n)]
    frames = _run_memory(poses, odo, has_pose)
    # the last sighting had no pose: its first pose anchors it with the odometry bound of one step
    step = np.hypot(*(odo[last_seen + 1, :2] - odo[last_seen, :2]))
    b_anchor = p.odometry_bound_m + p.odometry_bound_per_m * step
    first = frames[last_seen + 1][2]
    assert not first.anchored and first.bound_m == pytest.approx(b_anchor)
    for i in range(last_seen + 2, n):
        truth, _, est = frames[i]
        if i in gap:
            j0 = gap.start - 1
            path = np.sum(np.hypot(*np.diff(odo[j0:i + 1, :2], axis=0).T))
            expected = (b_anchor + p.anchor_bound_m + p.odometry_bound_m
                        + p.odometry_bound_per_m * path)
            assert not est.anchored and est.bound_m == pytest.approx(expected)
        else:
            assert est.anchored and est.bound_m == pytest.approx(b_anchor + p.anchor_bound_m)
        assert np.linalg.norm(est.position_base - truth) <= est.bound_m
        assert np.linalg.norm(est.conservative_position()) <= np.linalg.norm(truth)


def test_conservative_position_and_bound_parameters():
    """The bound moves x_o along its bearing, never through the base; bounds must be >= 0."""
    from humanoid_vs_ros.vision.obstacle_memory import RememberedObstacle
    est = RememberedObstacle(ObstacleSource.REMEMBERED, np.array([0.3, 0.4]), bound_m=0.1)
    np.testing.assert_allclose(est.conservative_position(), [0.24, 0.32], atol=1e-12)
    near = RememberedObstacle(ObstacleSource.REMEMBERED, np.array([0.03, 0.04]), bound_m=0.1)
    np.testing.assert_allclose(near.conservative_position(), [0.0006, 0.0008], atol=1e-12)
    for name in ('anchor_bound_m', 'odometry_bound_m', 'odometry_bound_per_m'):
        with pytest.raises(InvalidParameterError, match=name):
            MemoryParams(**{name: -0.01})
    assert MemoryParams(odometry_bound_m=0.0).odometry_bound_m == 0.0
    mem = ObstacleMemory()
    with pytest.raises(InvalidInputError, match='base_pose'):
        mem.update(NOT_SEEN, 0.0, base_pose=[0.0, np.nan, 0.0])
    with pytest.raises(InvalidInputError, match='walked_m'):
        mem.propagate([0.0, 0.0, 0.0], walked_m=-1.0)
