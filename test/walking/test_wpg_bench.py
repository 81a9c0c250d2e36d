"""The benchmark's solver cross-check on a short run (no timing is asserted)."""

import json

from humanoid_vs_ros.tools.bench import wpg as bench_wpg


def test_proxsuite_agrees_with_quadprog_and_daqp(tmp_path):
    out = tmp_path / 'wpg.json'
    assert bench_wpg.main(['--duration', '4', '--json', str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures['n_qp'] == 40
    assert figures['targets']['all_agree'] and figures['targets']['all_agree_preview_m']
    assert figures['targets']['all_verified']
    solvers = figures['solvers']
    for name in ('proxsuite_warm', 'proxsuite_cold', 'quadprog_direct', 'quadprog_qpsolvers'):
        assert solvers[name]['max_dx'] <= 1e-5   # against daqp, independently
    warm = solvers['proxsuite_warm']
    assert warm['retries'] == 0 and warm['retry_cases'] == []
    assert warm['verified'] == 40 and warm['max_abs_duality_gap'] <= 1e-10
    assert warm['iterations']['max'] >= warm['iterations']['median'] >= 1
    assert len(figures['generator']) and figures['generator']['retries'] == 0
