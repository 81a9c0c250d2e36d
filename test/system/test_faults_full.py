"""
The fault matrix on the full §5.1 run (slow: 45 s of simulation, 2-5 min wall, per case).

Whole-run frame drops, noise with drops and wrong intrinsics, and a 3 s total loss at t = 20 s,
with the fault injector in the loop (hvs-faults --full). The targets are checked on the ground
truth (metrics.json): the position within 2 % by tf + 3 s and the final error, and on the bag the
arbiter's own account (holds, restarts, tf) read again from /vs/arbiter_status with load_bag.
"""

import json

from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.tools import fault_matrix as fm
import numpy as np
import pytest

TF = 39.0  # tbg_duration of s51_ibvs_eye_in_hand_start_a, t0 = 0 [s]


def _run(tmp_path, name):
    case = fm.full_case(fm.CASES_BY_NAME[name])
    row = fm.run_case(case, tmp_path, base=fm.FULL_EXPERIMENT)
    run = tmp_path / case.name / 'run'
    return row, json.loads((run / 'metrics.json').read_text()), run


@pytest.mark.slow
@pytest.mark.parametrize('name', ['frame_drop_10', 'frame_drop'])
def test_random_frame_drops_keep_tf(tmp_path, name):
    """10 % and 30 % of the frames dropped all run: within 2 % by tf + 3 s, final < 0.02 m."""
    row, m, run = _run(tmp_path, name)
    assert row['survived'] and row['converged'], row
    assert m['position_convergence_time_2pct_s'] <= TF + 3.0
    assert m['final_position_error_m'] < 0.02
    assert m['held_frames'] > 0 and m['tbg_tf_kept'] and m['tbg_tf_final_s'] == TF
    # the arbiter's status: the TBG kept its t0 = 0 while the frames were missing
    st = load_bag(run / 'bag').get('/vs/arbiter_status')
    t0s = {v['tbg_t0'] for v in st.ragged if v.get('law') != 'stopped'}
    assert t0s == {'0'} or m['tbg_restarts'] > 0


@pytest.mark.slow
def test_noise_drops_and_wrong_intrinsics_end_near_the_goal(tmp_path):
    """Pixel noise sigma 5 + 30 % drops + focal +10 %, (+20, -20) px all run: final < 0.05 m."""
    row, m, _ = _run(tmp_path, 'noise_drops_intrinsics')
    assert row['survived'], row
    assert m['final_position_error_m'] < 0.05


@pytest.mark.slow
def test_a_three_second_loss_converges_by_tf_or_names_the_new_tf(tmp_path):
    """Total loss t = 20-23 s: /cmd_vel zero while lost, then converged by tf + 3 s or tf named."""
    row, m, run = _run(tmp_path, 'target_loss')
    assert row['survived'], row                       # includes the zero-within-a-period check
    assert m['tbg_restarts'] == 1
    log = (run / 'logs' / 'arbiter.log').read_text()
    assert 'TBG re-anchored at t=2' in log
    if m['tbg_tf_kept']:
        assert m['position_convergence_time_2pct_s'] <= TF + 3.0
        assert m['final_position_error_m'] < 0.02
    else:
        assert 'chose tf=' in log
        tf = m['tbg_tf_final_s']
        assert m['position_convergence_time_2pct_s'] <= tf + 3.0
    cmd = load_bag(run / 'bag').get('/cmd_vel')
    lost = (cmd.t > 20.1) & (cmd.t < 22.9)
    assert lost.sum() > 200 and np.all(cmd.data[lost] == 0.0)


@pytest.mark.slow
def test_every_full_run_variant_survives(tmp_path):
    """Each case with a full-run variant survives it (about an hour)."""
    names = [c.name for c in fm.CASES if c.full is not None]
    rows = fm.run_matrix(names, tmp_path, say=lambda _: None, full=True)
    assert [r['fault'] for r in rows] == [f'{n}_full' for n in names]
    failed = {r['fault']: r['notes'] for r in rows if not r['survived']}
    assert not failed, failed
    by = {r['fault']: r for r in rows}
    for name in ('none', 'pixel_noise', 'frame_drop_10', 'frame_drop', 'wrong_intrinsics',
                 'depth_holes', 'target_loss'):
        assert by[f'{name}_full']['converged'], by[f'{name}_full']
