"""Sweeps without running anything: the sweep file, its samples, success, Wilson and summaries."""

import math

from humanoid_vs_ros.analysis import sweep as sw
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment import spec as hx
from humanoid_vs_ros.tools.sweep import spec as ss
import numpy as np
import pytest
import yaml


def _write(tmp_path, **data):
    body = {'experiment': 's51_ibvs_eye_in_hand_short', **data}
    path = tmp_path / 'sweep.yaml'
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path


# --- Wilson interval ----------------------------------------------------------------------

@pytest.mark.parametrize('k,n', [(0, 10), (3, 10), (10, 10), (37, 50), (1, 1), (19, 20)])
def test_wilson_bounds_are_the_roots_of_the_score_equation(k, n):
    """(k/n - p)^2 = z^2 p (1 - p) / n, solved as a quadratic in p, gives the two bounds."""
    z, ph = sw.Z95, k / n
    a, b, c = 1 + z * z / n, -(2 * ph + z * z / n), ph * ph
    roots = np.sort(np.roots([a, b, c]).real)
    lo, hi = sw.wilson_interval(k, n)
    assert lo == pytest.approx(max(0.0, roots[0]), abs=1e-12)
    assert hi == pytest.approx(min(1.0, roots[1]), abs=1e-12)
    assert lo <= ph <= hi


def test_wilson_closed_forms_at_the_edges_and_bad_counts():
    # k = 0: the upper bound is z^2 / (n + z^2); k = n: the lower bound is n / (n + z^2)
    z2 = sw.Z95 ** 2
    assert sw.wilson_interval(0, 50) == pytest.approx((0.0, z2 / (50 + z2)))
    assert sw.wilson_interval(50, 50) == pytest.approx((50 / (50 + z2), 1.0))
    assert all(math.isnan(x) for x in sw.wilson_interval(0, 0))
    with pytest.raises(ValueError, match='k=11'):
        sw.wilson_interval(11, 10)


# --- success -----------------------------------------------------------------------------

GOOD = {'status': 'finished', 'fell': False, 'final_position_error_m': 0.009,
        'position_convergence_time_2pct_s': 38.8, 'convergence_time_2pct_s': 40.5,
        'tbg_tf_s': 39.0, 'min_obstacle_distance_m': float('nan'), 'security_distance_m': 0.5}


def test_each_success_criterion_fails_the_run_alone_with_its_reason():
    c = sw.success_criteria({'final_position_error_max': 0.02, 'converged_within_s_of_tf': 1.0})
    assert sw.judge(GOOD, c) == (True, [])
    cases = [({'final_position_error_m': 0.021}, 'final error'),
             ({'position_convergence_time_2pct_s': 40.01}, 'converged late'),
             ({'position_convergence_time_2pct_s': None}, 'never converged'),
             ({'fell': True}, 'fell'),
             ({'min_obstacle_distance_m': 0.499}, 'inside d_s'),
             ({'status': 'node_died', 'reason': 'a required node died'}, 'run ended'),
             ({'tbg_tf_s': float('nan')}, 'no tf'),
             ({'final_position_error_m': None}, 'no ground truth')]
    for change, kind in cases:
        ok, why = sw.judge({**GOOD, **change}, c)
        assert not ok and [w.split(':')[0] for w in why] == [kind], (change, why)
    # the limits are inclusive; the task-error time is used on request (40.5 s > 39 + 1 s)
    assert sw.judge({**GOOD, 'final_position_error_m': 0.02,
                     'position_convergence_time_2pct_s': 40.0, 'min_obstacle_distance_m': 0.5},
                    c)[0]
    task = sw.success_criteria({'convergence': 'task', 'converged_within_s_of_tf': 1.0})
    assert sw.judge(GOOD, task)[1] == ['converged late: task error within 2 % at 40.5 s > '
                                       'tf + 1 s = 40.0 s']
    relaxed = sw.success_criteria({'no_fall': False, 'outside_security_distance': False})
    assert sw.judge({**GOOD, 'fell': True, 'min_obstacle_distance_m': 0.1}, relaxed)[0]


def test_success_criteria_are_validated_naming_the_key():
    with pytest.raises(InvalidParameterError, match=r"'success.final_position_error_max'.*"
                                                    r'valid range'):
        sw.success_criteria({'final_position_error_max': -1.0})
    with pytest.raises(InvalidParameterError, match=r"unknown parameter.*'success.final_err'"):
        sw.success_criteria({'final_err': 0.1})


def test_summary_counts_rates_and_percentiles_per_value():
    c = sw.success_criteria({})
    rows = []
    for i, (err, mem) in enumerate([(0.01, False), (0.03, False), (0.005, True), (0.015, True)]):
        m = {**GOOD, 'final_position_error_m': err,
             'position_convergence_time_2pct_s': 38.0 + i}
        ok, why = sw.judge(m, c)
        rows.append({'id': str(i), 'axes': {'memory': mem}, 'metrics': m, 'success': ok,
                     'why_not': why})
    s = sw.summarize(rows, c, {'memory': [False, True]})
    assert (s['n'], s['successes']) == (4, 3)
    assert s['wilson95'] == pytest.approx(list(sw.wilson_interval(3, 4)))
    # p50 of [0.005, 0.01, 0.015, 0.03] by linear interpolation: (0.01 + 0.015) / 2
    assert s['final_position_error_m']['p50'] == pytest.approx(0.0125)
    assert s['final_position_error_m']['max'] == 0.03
    assert s['convergence_time_s']['p50'] == pytest.approx(39.5)
    assert s['failures'] == {'final error': 1}
    off, on = s['per_value']['memory']['false'], s['per_value']['memory']['true']
    assert (off['n'], off['successes'], on['n'], on['successes']) == (2, 1, 2, 2)
    text = sw.markdown({'name': 't', 'experiment': 'e', 'seed': 0, 'success_text': 'x',
                        'criteria': c}, s, rows)
    assert '| `false` | 2 | 1 |' in text and '| `true` | 2 | 2 |' in text


# --- the sweep file ----------------------------------------------------------------------

def test_bad_sweep_files_fail_naming_the_axis_key_or_range(tmp_path):
    bad = [({'axes': {'start_pose': {'uniform': [0, 1], 'values': [1]}}},
            r"axis 'start_pose': expected exactly one of"),
           ({'axes': {'start_pose': {'between': [0, 1]}}}, r"axis 'start_pose': expected"),
           ({'axes': {'poster.seed': {'values': []}}}, 'values must be a non-empty list'),
           ({'axes': {'poster.seed': {'values': [7, 7]}}}, 'values repeat an entry'),
           ({'axes': {'start_pose': {'uniform': [[0, 0], [1, 1, 1]]}}}, 'equal-length lists'),
           ({'axes': {'obstacles.tube.x': {'uniform': [1.0, 0.5]}}}, 'low > high'),
           ({'axes': {'arbiter.tbg_duration': {'uniform': [1, 2]}}, 'runs': 0},
            'runs must be an integer >= 1'),
           ({'axes': {'poster.seed': {'values': [7, 11]}}, 'runs': 3},
            'without a uniform axis'),
           ({'axis': {}}, r"unknown key\(s\) \['axis'\]"),
           ({'axes': {'posterr.seed': {'values': [1]}}}, "override 'posterr.seed': unknown key"),
           ({'axes': {'obstacle_detector.memory': {'values': [True]}}},
            "node 'obstacle_detector' is not in this experiment"),
           ({'axes': {'start_pose': {'uniform': [[-200, 0, 0], [0, 0, 0]]}}},
            r"uniform low bound.*'geometry.start_pose'.*below the valid range.*\[-100, 100\]"),
           ({'axes': {'experiment.duration': {'values': [4.0, -1.0]}}},
            r"sample 0000-01.*'experiment.duration' = -1.0: below the valid range"),
           ({'axes': {'poster.width': {'values': [30.0]}}}, r'poster.width=30.0 outside'),
           ({'set': {'poster.seed': 3}, 'axes': {'poster.seed': {'values': [1]}}},
            'both in "set" and "axes"'),
           ({'success': {'final_position_error_max': 0.0}}, 'success.final_position_error_max'),
           ({'experiment': 'no_such_experiment'}, "experiment 'no_such_experiment' not found")]
    for data, message in bad:
        with pytest.raises(InvalidParameterError, match=message):
            ss.load_sweep(_write(tmp_path, **data))


def test_samples_are_reproducible_from_the_seed_and_grid_axes_multiply(tmp_path):
    axes = {'start_pose': {'uniform': [[-0.4, -0.5, -0.35], [0.4, 0.5, 0.35]]},
            'experiment.duration': {'uniform': [2.0, 3.0]},
            'poster.seed': {'values': [7, 11, 31]}}
    a = ss.load_sweep(_write(tmp_path, runs=5, seed=1, axes=axes))
    b = ss.load_sweep(_write(tmp_path, runs=5, seed=1, axes=axes))
    c = ss.load_sweep(_write(tmp_path, runs=5, seed=2, axes=axes))
    sa, sb, sc = a.samples(), b.samples(), c.samples()
    assert len(sa) == 15 and sa == sb and sa != sc
    assert [s.sample_id for s in sa[:4]] == ['0000-00', '0000-01', '0000-02', '0001-00']
    # the grid varies fastest within one random draw, which all its values share
    assert [s.axes['poster.seed'] for s in sa[:3]] == [7, 11, 31]
    assert sa[0].axes['start_pose'] == sa[1].axes['start_pose'] == sa[2].axes['start_pose']
    # draw i does not depend on how many runs there are (a sweep can be extended)
    longer = ss.with_runs(a, 9).samples()
    assert longer[:15] == sa and len(longer) == 27
    # per-component bounds hold, rounded to 1e-4, and the draws spread over the box
    poses = np.array([s.axes['start_pose'] for s in ss.with_runs(a, 400).samples()[::3]])
    assert np.all(poses >= [-0.4, -0.5, -0.35]) and np.all(poses <= [0.4, 0.5, 0.35])
    assert np.allclose(poses, np.round(poses, 4))
    assert np.allclose(poses.mean(axis=0), 0.0, atol=0.05)
    assert np.allclose(poses.std(axis=0), np.array([0.8, 1.0, 0.7]) / math.sqrt(12), rtol=0.15)


def test_sample_overrides_read_back_exactly_through_the_command_line_form(tmp_path):
    axes = {'start_pose': {'uniform': [[-0.4, -0.5, -0.35], [0.4, 0.5, 0.35]]},
            'poster.seed': {'values': [7, 11]}}
    spec = ss.load_sweep(_write(tmp_path, runs=3, seed=4, set={'arbiter.tbg_delta': 1.0e-3},
                                axes=axes))
    for s in spec.samples():
        assert hx.parse_overrides(hx.format_overrides(s.overrides)) == s.overrides
    # strings that look like YAML stay strings, and 1e-3 is a number
    odd = {'fault_injector.faults': '[{type: pixel_noise, sigma: 2.0}]', 'x.y': 'true',
           'a.b': 1e-05}
    assert hx.parse_overrides(hx.format_overrides(odd)) == odd
    assert hx.parse_overrides(['arbiter.tbg_delta=1e-3']) == {'arbiter.tbg_delta': 0.001}


def test_the_packaged_sweeps_are_valid():
    names = [n for n, _ in ss.list_sweeps()]
    assert {'example', 's51_basin', 's522_tube', 's51_faults'} <= set(names)
    sizes = {n: len(ss.load_sweep(ss.resolve(n)).samples()) for n in names}
    assert sizes['s51_basin'] >= 50 and sizes['s522_tube'] >= 40 and sizes['s51_faults'] == 10


def test_keep_out_discs_are_rejected_and_the_rest_of_the_box_is_uniform(tmp_path):
    """Every draw lies outside the disc; the kept draws fill the box minus it (area ratio)."""
    keep = {'keys': ['obstacles.tube.x', 'obstacles.tube.y'], 'centre': [1.0, 0.0],
            'radius': 0.25}
    path = _write(tmp_path, experiment='s522_ibvs_eye_in_hand_smooth', runs=400, seed=3,
                  axes={'obstacles.tube.x': {'uniform': [0.5, 1.5]},
                        'obstacles.tube.y': {'uniform': [-0.5, 0.5]}}, keep_out=[keep])
    spec = ss.load_sweep(path)
    xy = np.array([[s.axes['obstacles.tube.x'], s.axes['obstacles.tube.y']]
                   for s in spec.samples()])
    d = np.hypot(xy[:, 0] - 1.0, xy[:, 1])
    assert np.all(d >= 0.25)
    # uniform over the rest: the fraction within 0.25-0.5 m of the centre is its area share
    ring = np.pi * (0.5 ** 2 - 0.25 ** 2) - 4 * 0.0   # the ring lies inside the 1 m box
    share = ring / (1.0 - np.pi * 0.25 ** 2)
    assert np.mean(d < 0.5) == pytest.approx(share, abs=0.08)
    # a draw that needed no redraw is the same as without keep_out
    plain = ss.load_sweep(_write(tmp_path, experiment='s522_ibvs_eye_in_hand_smooth', runs=5,
                                 seed=3, axes={'obstacles.tube.x': {'uniform': [0.5, 1.5]},
                                               'obstacles.tube.y': {'uniform': [-0.5, 0.5]}}))
    for a, b in zip(plain.samples(), spec.samples()):
        pa = np.array([a.axes['obstacles.tube.x'], a.axes['obstacles.tube.y']])
        if np.hypot(pa[0] - 1.0, pa[1]) >= 0.25:
            assert a.axes == b.axes
    with pytest.raises(InvalidParameterError, match='keep_out'):
        ss.load_sweep(_write(tmp_path, experiment='s522_ibvs_eye_in_hand_smooth', runs=2,
                             axes={'obstacles.tube.x': {'uniform': [0.5, 1.5]}},
                             keep_out=[keep]))


def test_success_is_judged_against_the_published_tf_and_moves_are_summarised():
    """A re-timed run converged by its published tf + slack succeeds; the summary counts it."""
    c = sw.success_criteria({'converged_within_s_of_tf': 3.0})
    moved = dict(GOOD, position_convergence_time_2pct_s=44.0, tbg_tf_s=42.0,
                 tbg_tf_first_s=39.0, tbg_tf_final_s=42.0)
    assert sw.judge(moved, c) == (True, [])
    assert not sw.judge(dict(moved, tbg_tf_s=39.0), c)[0]
    rows = [{'success': True, 'why_not': [], 'metrics': moved, 'axes': {}},
            {'success': True, 'why_not': [], 'metrics': dict(GOOD, tbg_tf_first_s=39.0,
                                                             tbg_tf_final_s=39.0), 'axes': {}}]
    s = sw.summarize_rows(rows, c)
    assert s['tf_moved']['runs'] == 1 and s['tf_moved']['of'] == 2
    assert s['tf_moved']['max'] == pytest.approx(3.0)


def test_the_code_digest_follows_every_module_and_config_file(tmp_path):
    """One byte more in a module or a config file, or a new module, changes the digest."""
    from humanoid_vs_ros.tools.sweep.runner import code_digest
    pkg, cfg = tmp_path / 'pkg', tmp_path / 'config'
    (pkg / 'sub').mkdir(parents=True)
    cfg.mkdir()
    (pkg / 'a.py').write_text('x = 1\n')
    (pkg / 'sub' / 'b.py').write_text('y = 2\n')
    (cfg / 'c.yaml').write_text('k: 1\n')
    base = code_digest(pkg, cfg)
    assert code_digest(pkg, cfg) == base
    (pkg / 'sub' / 'b.py').write_text('y = 3\n')
    edited = code_digest(pkg, cfg)
    assert edited != base
    (cfg / 'c.yaml').write_text('k: 2\n')
    assert code_digest(pkg, cfg) not in (base, edited)
    (pkg / 'new.py').write_text('')
    assert len({base, edited, code_digest(pkg, cfg)}) == 3
