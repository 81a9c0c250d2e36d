"""Start from standing, walk, stop back to standing with the feet side by side."""

from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGStatus
import numpy as np
import pytest
import wpg_checks as chk

NAO = load_profile('nao')


def _side_by_side(sample, spacing):
    left, right = sample.left_foot, sample.right_foot
    c, s = np.cos(left[3]), np.sin(left[3])
    d = right[:2] - left[:2]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]]), left[3] - right[3]


@pytest.mark.parametrize('v', [(0.1, 0.0, 0.0), (0.0, -0.03, 0.0), (0.05, 0.0, -0.3)])
def test_rest_walk_rest(v):
    gen = WalkingPatternGenerator()
    samples, statuses, _, _ = chk.run(gen, lambda t: v if 0.5 <= t < 6.0 else (0, 0, 0), 13.0)
    assert set(statuses) == {WPGStatus.OK}
    end = samples[-1]
    rel, dyaw = _side_by_side(end, gen.params.foot_spacing)
    assert rel == pytest.approx([0.0, -gen.params.foot_spacing], abs=1e-6)
    assert abs(dyaw) < 1e-9
    assert np.linalg.norm(end.com_vel[:2]) < 1e-3
    speed = np.array([np.linalg.norm(s.com_vel[:2]) for s in samples[-400:]])
    assert np.all(np.diff(speed[::50]) < 0)   # still settling towards rest, monotonically
    assert end.support.value == 'double' and end.left_foot[2] == 0 and end.right_foot[2] == 0
    # Standing for the last 5 s: no more footsteps, CoM above the support hull.
    last = [s.footstep.t_land for s in gen.landed_footsteps]
    assert max(last) < 8.0
    assert all(s.support.value == 'double' for s in samples[-500:])
    worst, worst_k, tol = chk.zmp_violations(gen, samples)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    # It walked (mean speed in the direction of the reference).
    moved = samples[int(5.5 / 0.01)].com_pos[:2] - samples[int(2.5 / 0.01)].com_pos[:2]
    if abs(v[2]) < 1e-9:
        assert moved @ np.array(v[:2]) > 0.8 * 3.0 * np.dot(v[:2], v[:2])


def test_standing_with_zero_reference_never_steps():
    gen = WalkingPatternGenerator()
    start = gen.sample()
    samples, statuses, _, _ = chk.run(gen, lambda t: (0.0, 0.0, 0.0), 3.0)
    assert not gen.landed_footsteps
    assert all(s.support.value == 'double' for s in samples)
    assert np.allclose(samples[-1].left_foot, start.left_foot)
    assert np.linalg.norm(samples[-1].com_vel) < 1e-9


def test_start_from_custom_pose_and_first_swing_side():
    gen = WalkingPatternGenerator()
    gen.reset([1.0, 2.05, 0.5], [1.0 + 0.1 * np.sin(0.5), 2.05 - 0.1 * np.cos(0.5), 0.5])
    samples, statuses, _, _ = chk.run(gen, lambda t: (0.0, 0.03, 0.0), 3.0)
    first = gen.landed_footsteps[0].footstep
    assert first.side == 'left'   # walking left: the left foot swings first
    assert abs(samples[-1].trunk_yaw - 0.5) < 1e-12
    worst, worst_k, tol = chk.zmp_violations(gen, samples)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    assert all(ok for _, ok in chk.step_feasible(gen.landed_footsteps))


def test_swing_foot_lifts_and_lands_smoothly():
    gen = WalkingPatternGenerator()
    samples, _, _, _ = chk.run(gen, lambda t: (0.1, 0.0, 0.0), 4.0)
    dt = gen.params.control_period
    for side in ('left', 'right'):
        pose = np.array([getattr(s, f'{side}_foot') for s in samples])
        stance_or_ds = np.array([s.support.value != ('right' if side == 'left' else 'left')
                                 for s in samples])
        assert np.all(pose[stance_or_ds, 2] == 0.0)   # on the ground unless swinging
        assert pose[:, 2].max() == pytest.approx(gen.params.swing_height, rel=0.02)
        vel = np.diff(pose[:, :3], axis=0) / dt
        acc = np.diff(vel, axis=0) / dt
        assert np.abs(vel).max() < 1.0 and np.abs(acc).max() < 40.0   # no jumps
    for step in gen.landed_footsteps:
        k = int(round(step.footstep.t_land / dt)) - 1
        foot = getattr(samples[k], f'{step.footstep.side}_foot')
        assert foot == pytest.approx([step.footstep.x, step.footstep.y, 0.0, step.footstep.yaw],
                                     abs=1e-9)
    assert NAO.walking['step_forward_max'] >= 0.0
