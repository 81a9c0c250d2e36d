"""The per-frame dot-pattern error tool: bad input at its boundary."""

from humanoid_vs_ros.analysis import dot_pose


def test_dot_pose_rejects_a_directory_that_is_not_a_run(tmp_path, capsys):
    assert dot_pose.main([str(tmp_path)]) == 2
    assert 'not an hvs-experiment output' in capsys.readouterr().err
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'params').mkdir()
    (tmp_path / 'params' / 'servo_controller.yaml').write_text('{}')
    assert dot_pose.main([str(tmp_path), '--noise', '-1']) == 2
    assert '--noise' in capsys.readouterr().err
