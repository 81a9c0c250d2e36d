"""Bad input and failures: rejected/saturated references, solver failure -> safe stop."""

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGStatus
import numpy as np
import pytest
import wpg_checks as chk


def _walk(gen, v, seconds):
    out = []
    for _ in range(int(round(seconds / gen.params.control_period))):
        out.append(gen.step(v))
    return out


@pytest.mark.parametrize('bad', [(np.nan, 0.0, 0.0), (0.1, np.inf, 0.0), (0.0, 0.0, -np.inf),
                                 (0.1, 0.0), 'fast', None, [[0.1, 0.0, 0.0]] * 2,
                                 {'vx': 0.1}])
def test_bad_reference_rejected_and_last_plan_kept(bad):
    gen, twin = WalkingPatternGenerator(), WalkingPatternGenerator()
    _walk(gen, (0.1, 0.0, 0.0), 2.05)
    _walk(twin, (0.1, 0.0, 0.0), 2.05)
    for k in range(30):   # across a re-plan instant
        s = gen.step(bad)
        ref = twin.step((0.1, 0.0, 0.0))
        assert gen.status == WPGStatus.REJECTED_INPUT
        assert gen.status_message
        # same as a twin fed the last valid reference (ProxSuite repeats to round-off)
        assert np.allclose(s.com_pos, ref.com_pos, atol=1e-9)
        assert np.allclose(s.zmp, ref.zmp, atol=1e-9)
        assert np.allclose(s.left_foot, ref.left_foot, atol=1e-9)
    s = gen.step((0.1, 0.0, 0.0))
    assert gen.status == WPGStatus.OK


def test_reference_beyond_capability_is_saturated():
    gen = WalkingPatternGenerator()
    samples, statuses, plans, refs = chk.run(gen, lambda t: (1.0, 0.5, 2.0), 8.0)
    assert set(statuses) == {WPGStatus.SATURATED}
    assert 'saturated' in gen.status_message
    applied = gen.applied_reference
    assert abs(applied[2]) < 2.0 and np.linalg.norm(applied[:2]) < np.linalg.norm([1.0, 0.5])
    worst, worst_k, tol = chk.zmp_violations(gen, samples)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    assert all(ok for _, ok in chk.step_feasible(gen.landed_footsteps))
    assert np.all(np.isfinite([s.com_pos for s in samples]))


def test_solver_failure_brings_robot_to_safe_stop():
    gen = WalkingPatternGenerator()
    samples = _walk(gen, (0.1, 0.0, 0.0), 3.0)
    gen.mpc.qp.settings.max_iter = 1   # the real ProxSuite instance can no longer converge
    later = _walk(gen, (0.1, 0.0, 0.0), 5.0)
    assert gen.status == WPGStatus.SOLVER_FAILED_STOPPING
    assert 'ProxSuite' in gen.status_message
    end = later[-1]
    assert end.support.value == 'double'
    assert np.linalg.norm(end.com_vel[:2]) < 1e-3
    d = end.right_foot[:2] - end.left_foot[:2]
    assert np.linalg.norm(d) == pytest.approx(gen.params.foot_spacing, abs=1e-6)
    worst, worst_k, tol = chk.zmp_violations(gen, samples + later)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    gen.reset()
    gen.step((0.1, 0.0, 0.0))
    assert gen.status == WPGStatus.OK


def test_reset_rejects_malformed_poses():
    gen = WalkingPatternGenerator()
    with pytest.raises(InvalidInputError, match='left_foot'):
        gen.reset([np.nan, 0.0, 0.0], [0.0, -0.05, 0.0])
    with pytest.raises(InvalidInputError, match='right_foot'):
        gen.reset([0.0, 0.05, 0.0], [0.0, 0.0])
    with pytest.raises(InvalidInputError, match='com'):
        gen.reset(com=[0.0, np.inf])
