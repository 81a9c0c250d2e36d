"""The whole fault matrix (slow: about 20 short runs of the §5.1 experiment)."""

from humanoid_vs_ros.tools import fault_matrix as fm
import pytest


@pytest.mark.slow
def test_the_whole_matrix_survives(tmp_path):
    """Every case survives; the fault-free baseline, the image faults and the drops converge."""
    rows = fm.run_matrix([c.name for c in fm.CASES], tmp_path, say=lambda _: None)
    assert [r['fault'] for r in rows] == [c.name for c in fm.CASES]
    failed = {r['fault']: r['notes'] for r in rows if not r['survived']}
    assert not failed, failed
    by = {r['fault']: r for r in rows}
    for name in ('none', 'pixel_noise', 'wrong_intrinsics', 'depth_holes', 'frame_drop_10',
                 'frame_drop', 'noise_drops_intrinsics'):
        assert by[name]['converged'], by[name]
    assert by['obstacle_inside_ds']['min_obstacle_distance_m'] < 0.5
    assert by['ctrl_c']['exit_code'] == 130 and by['invalid_param']['exit_code'] == 2
