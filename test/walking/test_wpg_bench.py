"""The benchmark's solver cross-check on a short run (no timing is asserted)."""

import json

from humanoid_vs_ros.tools.bench import wpg as bench_wpg


def test_proxsuite_agrees_with_quadprog_and_daqp(tmp_path):
    out = tmp_path / 'wpg.json'
    assert bench_wpg.main(['--duration', '4', '--json', str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures['n_qp'] == 40
    assert figures['targets']['all_agree'] and figures['targets']['all_agree_preview_m']
    for name in ('proxsuite_warm', 'proxsuite_cold', 'quadprog'):
        assert figures['solvers'][name]['max_dx'] <= 1e-5   # against daqp, independently
    assert figures['solvers']['proxsuite_warm']['retries'] == 0
