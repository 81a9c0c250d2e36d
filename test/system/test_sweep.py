"""
``--set`` against the edited file, and ``hvs-sweep`` with real runs.

A killed two-run local sweep that resumes, its results against each run's own files, the Ray
backend on a local instance (two short runs; a task whose worker dies), and what a resume reuses.
"""

import copy
import json
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from humanoid_vs_ros.analysis import sweep as sweep_analysis
from humanoid_vs_ros.bags.reader import load_bag, topic_types
from humanoid_vs_ros.config import load_yaml, load_yaml_params
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.sim import scene as sc
from humanoid_vs_ros.tools.experiment import cli as experiment_cli
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
from humanoid_vs_ros.tools.sweep import runner
from humanoid_vs_ros.tools.sweep import spec as ss
import matplotlib.cbook
import pytest
import yaml

PHOTO = str(matplotlib.cbook.get_sample_data('grace_hopper.jpg', asfileobj=False))
SHORT = 's51_ibvs_eye_in_hand_short'
STARTS = [[0.0, -0.3, 0.17], [0.1, -0.2, 0.0]]


def _params(out: Path) -> dict:
    return {p.stem: load_yaml_params(p, p.stem) for p in sorted((out / 'params').glob('*.yaml'))}


def test_set_gives_what_the_edited_file_gives(tmp_path):
    base = hx.resolve('s522_ibvs_eye_in_hand_smooth')
    overrides = {'arbiter.tbg_duration': 30, 'start_pose': [0.1, -0.2, 0.1],
                 'experiment.duration': 2.5, 'obstacle_detector.memory': True,
                 'obstacles.tube.x': 0.8, 'poster.seed': 11}
    # the same values written into copies of the experiment and scene files by hand
    data = load_yaml(base)
    data['nodes']['arbiter']['params']['tbg_duration'] = 30
    data['nodes']['obstacle_detector']['params']['memory'] = True
    data['geometry']['start_pose'] = [0.1, -0.2, 0.1]
    data['experiment']['duration'] = 2.5
    data['geometry']['obstacles'][0]['position'][0] = 0.8
    scene_params, _ = sc.load_scene_params(data['geometry']['scene'])
    scene_params = copy.deepcopy(scene_params)
    scene_params['obstacles']['tube']['x'] = 0.8
    scene_params['poster']['seed'] = 11
    sc.write_scene(scene_params, str(tmp_path / 'edited_scene.yaml'))
    data['geometry']['scene'] = str(tmp_path / 'edited_scene.yaml')
    edited = tmp_path / 's522_ibvs_eye_in_hand_smooth.yaml'
    edited.write_text(yaml.safe_dump(data, sort_keys=False))

    by_file = hx.load_experiment(edited)
    by_set = hx.load_experiment(base, hx.parse_overrides(hx.format_overrides(overrides)))
    orchestrator.prepare(by_file, tmp_path / 'file')
    orchestrator.prepare(by_set, tmp_path / 'set')
    a, b = _params(tmp_path / 'file'), _params(tmp_path / 'set')
    scene_a, scene_b = (sc.load_scene(x.pop('scene')) for x in (a['sim_bridge'],
                                                                b['sim_bridge']))
    assert scene_a == scene_b and scene_b.obstacles[0].x == 0.8 and scene_b.poster.seed == 11
    for x in (a, b):
        x['walking_generator'].pop('scene')
        x['recorder'].pop('out')
    assert a == b
    assert by_set.settings == by_file.settings
    assert {k: v for k, v in by_set.geometry.items() if k != 'scene'} == \
        {k: v for k, v in by_file.geometry.items() if k != 'scene'}
    assert by_set.geometry['scene'] == str((tmp_path / 'set' / hx.SCENE_FILE).resolve())


def test_a_sweep_run_records_no_display_topics_unless_kept(tmp_path):
    """A sweep run's recorder takes no camera image, overlay or scene; --keep-images all three."""
    display = {'/camera/front/image_raw', '/camera/depth/image_raw', '/fixed_camera/image_raw',
               '/vs/overlay', '/vs/scene'}
    control = {'/cmd_vel', '/vs/task_error', '/ground_truth/odom', '/clock', '/wpg/com'}
    recorded = {}
    for keep in (False, True):
        ov = runner.run_overrides({'start_pose': STARTS[1]}, keep)
        assert ov['start_pose'] == STARTS[1]
        spec = hx.load_experiment(hx.resolve(SHORT), ov)
        out = tmp_path / str(keep)
        orchestrator.prepare(spec, out)
        params = _params(out)
        assert spec.settings['processes'] == 'single'        # every node in one process
        recorded[keep] = {t.split(':', 1)[0] for t in params['recorder']['topics']}
        assert control <= recorded[keep]
        assert params['tracker'].get('overlay', True) is keep   # default True: drawn, fed
    assert not display & recorded[False]
    assert display <= recorded[True]
    assert recorded[True] - recorded[False] == display


def test_a_bad_set_fails_like_the_bad_file(tmp_path, capsys):
    data = load_yaml(hx.resolve(SHORT))
    data['nodes']['arbiter']['params']['tbg_duration'] = -1.0
    edited = tmp_path / f'{SHORT}.yaml'
    edited.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(InvalidParameterError) as exc:
        orchestrator.prepare(hx.load_experiment(edited), tmp_path / 'file')
    assert "'arbiter.tbg_duration' = -1.0" in str(exc.value) and 'valid range' in str(exc.value)
    out = tmp_path / 'run'
    code = experiment_cli.main([SHORT, '--out', str(out), '--set', 'arbiter.tbg_duration=-1'])
    assert code == orchestrator.EXIT_INVALID
    assert capsys.readouterr().err.strip() == f'hvs-experiment: {exc.value}'
    assert not (out / 'bag').exists()
    for bad, message in (('arbiter.nope=1', r"unknown parameter\(s\) \['arbiter.nope'\]"),
                         ('start_pose=[1, 2]', r"'geometry.start_pose' = \[1.0, 2.0\]"),
                         ('poster.image=/no/such.png', 'no such file'),
                         ('tube.x=0.8', "override 'tube.x': unknown key")):
        assert experiment_cli.main([SHORT, '--out', str(out), '--set', bad]) == 2
        assert re.search(message, capsys.readouterr().err), bad


def test_node_parameters_of_a_sweep_are_checked_against_the_node_specs(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'experiment': SHORT, 'axes': {
        'arbiter.tbg_duration': {'values': [5.0, -1.0]}}}))
    spec = ss.load_sweep(path)  # the ROS-free part cannot know the node's range
    with pytest.raises(InvalidParameterError,
                       match=r"sample 0000-01 .*'arbiter.tbg_duration' = -1.0: below"):
        runner.validate_samples(spec)
    run = subprocess.run([sys.executable, '-m', 'humanoid_vs_ros.tools.sweep', str(path),
                          '--out', str(tmp_path / 'o')], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2 and 'arbiter.tbg_duration' in run.stderr
    assert not (tmp_path / 'o' / 'runs').exists()


def _sweep_file(tmp_path, starts=STARTS, name='two') -> Path:
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump({
        'experiment': SHORT, 'runs': 1, 'seed': 0,
        'set': {'experiment.duration': 2.0, 'poster.image': PHOTO, 'poster.width': 0.8},
        'success': {'final_position_error_max': 2.0, 'converged_within_s_of_tf': 3.0},
        'axes': {'start_pose': {'values': starts}}}, sort_keys=False))
    return path


def _processes_under(path: Path) -> list[int]:
    """Return the pids whose command line names ``path`` (a run's processes)."""
    out = []
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                if str(path) in (d / 'cmdline').read_bytes().decode(errors='replace'):
                    out.append(int(d.name))
            except OSError:
                pass
    return out


def _wait_for(condition, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            pytest.fail(f'timed out waiting for {what}')
        time.sleep(0.2)


def _check_results(spec, out: Path) -> dict:
    """Check sweep.json against each run's own files; return it."""
    data = json.loads((out / 'sweep.json').read_text())
    assert [r['id'] for r in data['runs']] == [s.sample_id for s in spec.samples()]
    for r, s in zip(data['runs'], spec.samples()):
        d = out / 'runs' / s.sample_id
        metrics = json.loads((d / 'metrics.json').read_text())
        assert r['metrics'] == metrics and r['overrides'] == s.overrides
        # success by hand from the run's metrics: a 2 s run cannot converge at tf = 8 s
        assert metrics['status'] == 'finished' and not metrics['fell']
        assert metrics['final_position_error_m'] <= 2.0
        assert metrics['position_convergence_time_2pct_s'] is None
        assert (r['success'], r['why_not']) == (
            False, ['never converged: position never stays within 2 %'])
        # the run is what the overrides say: start pose (ground truth), the photo, no images
        rec = load_bag(d / 'bag', topics=['/ground_truth/odom', '/vs/task_error'])
        x, y, _, yaw = rec.get('/ground_truth/odom').data[0, :4]
        sx, sy, syaw = s.overrides['start_pose']
        assert abs(yaw - syaw) < 0.01 and ((x - sx) ** 2 + (y - sy) ** 2) ** 0.5 < 0.05
        assert rec.config['overrides']['poster.image'] == PHOTO
        assert rec.config['settings']['record_images'] is False
        assert rec.config['settings']['record_scene'] is False
        kinds = topic_types(d / 'bag')
        assert '/vs/scene' not in kinds
        assert not [t for t, m in kinds.items() if m.endswith('/Image')]
        # the tracker saw the photo from the start to the end of the run
        te = rec.get('/vs/task_error')
        assert te.t[0] < 0.2 and te.t[-1] > 1.8 and te.data.shape[1] == 6
    s = data['summary']
    assert (s['n'], s['successes']) == (len(spec.samples()), 0)
    assert s['wilson95'] == pytest.approx(list(sweep_analysis.wilson_interval(0, s['n'])))
    assert set(s['per_value']['start_pose']) == {sweep_analysis.value_label(v) for v in STARTS}
    for name in ('basin.png', 'histograms.png'):
        assert (out / 'figures' / name).stat().st_size > 10000
    assert '| 0000-01 |' in (out / 'sweep.md').read_text()
    return data


def test_a_killed_two_run_sweep_resumes(tmp_path):
    path = _sweep_file(tmp_path)
    spec = ss.load_sweep(path)
    out = tmp_path / 'sweep'
    cmd = [sys.executable, '-m', 'humanoid_vs_ros.tools.sweep', str(path), '--out', str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    run0, run1 = out / 'runs' / '0000-00', out / 'runs' / '0000-01'
    try:
        _wait_for(lambda: (run1 / 'sample.json').exists() or first.poll() is not None, 900,
                  'the second run to start')
        assert first.poll() is None, 'the sweep ended before it could be killed'
        assert (run0 / 'done.json').exists() and not (run1 / 'done.json').exists()
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
    # the run in flight dies with the sweep
    _wait_for(lambda: not _processes_under(run1), 60, 'the killed run to stop')
    done0 = (run0 / 'done.json').read_bytes()
    mtime0 = (run0 / 'metrics.json').stat().st_mtime_ns
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert second.returncode == 1, second.stderr[-3000:]  # runs finished, none a success
    assert '2 runs of s51_ibvs_eye_in_hand_short (1 reused)' in second.stderr
    assert (run0 / 'done.json').read_bytes() == done0
    assert (run0 / 'metrics.json').stat().st_mtime_ns == mtime0
    assert (run1 / 'done.json').exists()
    _check_results(spec, out)
    # a directory of another sweep is refused, not overwritten
    other = _sweep_file(tmp_path, starts=[[0.0, -0.3, 0.0], STARTS[1]], name='other')
    third = subprocess.run([*cmd[:3], str(other), '--out', str(out)], capture_output=True,
                           text=True, timeout=300)
    assert third.returncode == 2 and 'holds a run with other overrides' in third.stderr


def _ray_sweep_file(tmp_path, duration, name) -> Path:
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump({
        'experiment': SHORT, 'runs': 1, 'seed': 0,
        'set': {'experiment.duration': duration},
        'success': {'final_position_error_max': 2.0, 'converged_within_s_of_tf': 3.0},
        'axes': {'start_pose': {'values': STARTS}}}, sort_keys=False))
    return path


def test_the_ray_backend_runs_a_two_run_sweep(tmp_path):
    """Two 1 s runs as tasks of a local Ray instance: gathered into DIR like local runs."""
    import ray  # noqa: F401 - the CI install has the cluster extra: no skip
    path = _ray_sweep_file(tmp_path, 1.0, 'ray_two')
    spec = ss.load_sweep(path)
    out = tmp_path / 'ray'
    run = subprocess.run([sys.executable, '-m', 'humanoid_vs_ros.tools.sweep', str(path), '--out',
                          str(out), '--backend', 'ray', '--workers', '2'], capture_output=True,
                         text=True, timeout=1800)
    assert run.returncode == 1, run.stderr[-3000:]   # finished, none converged in 1 s
    assert '2 runs of s51_ibvs_eye_in_hand_short (0 reused), 2 at a time, ray' in run.stderr
    data = json.loads((out / 'sweep.json').read_text())
    keys = runner.run_keys(spec)
    for r, s in zip(data['runs'], spec.samples()):
        d = out / 'runs' / s.sample_id
        assert json.loads((d / 'done.json').read_text())['exit_code'] == 0
        metrics = json.loads((d / 'metrics.json').read_text())
        assert r['metrics'] == metrics and metrics['status'] == 'finished'
        assert json.loads((d / 'sample.json').read_text())['key'] == keys[s.sample_id]
        # the run is what its overrides say: its start pose in the ground truth
        odom = load_bag(d / 'bag', topics=['/ground_truth/odom']).get('/ground_truth/odom')
        x, y, _, yaw = odom.data[0, :4]
        sx, sy, syaw = s.overrides['start_pose']
        assert abs(yaw - syaw) < 0.01 and ((x - sx) ** 2 + (y - sy) ** 2) ** 0.5 < 0.05
        assert odom.t[-1] > 0.9
        # paths in the gathered files name DIR, not the task's temporary directory
        assert load_yaml_params(d / 'params' / 'recorder.yaml', 'recorder')['out'] == \
            str(d.resolve() / 'bag')
        for f in (d / 'params').glob('*.yaml'):     # no file names the task's temporary dir
            assert str(Path(tempfile.gettempdir()) / 'hvs-sweep-') not in f.read_text(), f


def test_the_shared_and_single_layouts_group_the_nodes_and_stop_the_recorder_last(tmp_path):
    spec = hx.load_experiment(hx.resolve('s522_ibvs_eye_in_hand_smooth'))
    nodes = orchestrator.prepare(spec, tmp_path)
    per_node = orchestrator.process_units('per_node', nodes)
    assert {u: [n.name for n in m] for u, m in per_node.items()} == {n.name: [n.name]
                                                                     for n in nodes}
    shared = {u: [n.name for n in m]
              for u, m in orchestrator.process_units('shared', nodes).items()}
    # rendering and image processing keep a process each; the rest share one, recorder last
    own = {'sim_bridge', 'tracker', 'obstacle_detector'}
    assert own <= {n.name for n in nodes}
    assert {u: m for u, m in shared.items() if u != 'control'} == {u: [u] for u in own}
    assert sorted(shared['control']) == sorted(n.name for n in nodes if n.name not in own)
    assert shared['control'][-1] == 'recorder' and len(shared['control']) >= 4
    single = orchestrator.process_units('single', nodes)
    assert list(single) == ['hvs_experiment']
    assert sorted(n.name for n in single['hvs_experiment']) == sorted(n.name for n in nodes)
    assert single['hvs_experiment'][-1].name == 'recorder'


def _parent(pid: int) -> int:
    return int(Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[1])


def _descends_from(pid: int, ancestor: int) -> bool:
    try:
        while pid > 1:
            if pid == ancestor:
                return True
            pid = _parent(pid)
    except (OSError, ValueError, IndexError):
        return False
    return False


def _experiments_of(sweep_pid: int) -> list[int]:
    """Return the pids of the hvs-experiment processes started by this sweep's Ray tasks."""
    out = []
    for p in _processes_under(Path(tempfile.gettempdir()) / 'hvs-sweep-'):
        try:
            cmd = Path(f'/proc/{p}/cmdline').read_bytes()
        except OSError:
            continue
        if b'humanoid_vs_ros.tools.experiment' in cmd and _descends_from(p, sweep_pid):
            out.append(p)
    return out


def test_a_failing_ray_task_cancels_the_runs_in_flight_and_the_sweep_says_so(tmp_path):
    """The Ray worker of one run dies (SIGKILL): the other run is cancelled, exit 3."""
    import ray  # noqa: F401 - the CI install has the cluster extra: no skip
    path = _ray_sweep_file(tmp_path, 30.0, 'ray_fail')
    out = tmp_path / 'fail'
    sweep = subprocess.Popen([sys.executable, '-m', 'humanoid_vs_ros.tools.sweep', str(path),
                              '--out', str(out), '--backend', 'ray', '--workers', '2'],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    try:
        _wait_for(lambda: len(_experiments_of(sweep.pid)) == 2 or sweep.poll() is not None,
                  900, 'both runs to start')
        runs = _experiments_of(sweep.pid)
        assert sweep.poll() is None and len(runs) == 2
        tmp_dirs = {p: _out_of(p).parent for p in runs}    # each task's temporary directory
        os.kill(_parent(runs[0]), signal.SIGKILL)       # the Ray worker of one task
        _, err = sweep.communicate(timeout=600)
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
            sweep.wait()
    shutil.rmtree(tmp_dirs[runs[0]], ignore_errors=True)   # a killed task cannot clean up
    assert sweep.returncode == 3, err[-3000:]
    line = next(x for x in err.splitlines() if x.startswith('hvs-sweep: run '))
    failed, cancelled = re.search(r'run (\S+) failed in its task .*cancelled the runs in '
                                  r'flight \((\S+)\)', line).groups()
    assert {failed, cancelled} == {'0000-00', '0000-01'} and 'WorkerCrashedError' in line
    # the cancelled run really stops (its Ray worker is killed, the run dies with it)
    _wait_for(lambda: not any(Path(f'/proc/{p}').exists() and _state(p) != 'Z'
                              for p in runs), 120, 'both runs to stop')
    for sid in ('0000-00', '0000-01'):
        assert not (out / 'runs' / sid / 'done.json').exists()   # redone on resume
    report = json.loads((out / 'sweep.json').read_text())
    assert [r['metrics']['status'] for r in report['runs']] == ['missing', 'missing']


def _out_of(pid: int) -> Path:
    """Return the ``--out`` directory of an hvs-experiment process."""
    args = Path(f'/proc/{pid}/cmdline').read_bytes().decode().split('\0')
    return Path(args[args.index('--out') + 1])


def _state(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return 'Z'


def test_resume_keys_on_the_configuration_and_the_version_and_redoes_killed_runs(
        tmp_path, monkeypatch):
    """plan() on run directories as a sweep leaves them: what is reused and what is redone."""
    import humanoid_vs_ros
    base = hx.resolve(SHORT)
    exp = tmp_path / f'{SHORT}.yaml'
    exp.write_text(base.read_text())
    sweep_path = tmp_path / 'three.yaml'
    sweep_path.write_text(yaml.safe_dump({
        'experiment': str(exp), 'runs': 1, 'seed': 0, 'set': {'experiment.duration': 2.0},
        'axes': {'start_pose': {'values': [[0.0, -0.3, 0.17], [0.1, -0.2, 0.0],
                                           [0.0, -0.2, 0.0]]}}}, sort_keys=False))
    spec = ss.load_sweep(sweep_path)
    keys = runner.run_keys(spec)
    assert runner.run_keys(spec) == keys and len(set(keys.values())) == 3
    out = tmp_path / 'out'

    def lay(sid, key, exit_code):
        d = out / 'runs' / sid
        d.mkdir(parents=True, exist_ok=True)
        sample = next(s for s in spec.samples() if s.sample_id == sid)
        (d / 'sample.json').write_text(json.dumps({'id': sid, 'overrides': sample.overrides,
                                                   'key': key}))
        (d / 'done.json').write_text(json.dumps({'exit_code': exit_code,
                                                 'killed': exit_code < 0}))
        (d / 'metrics.json').write_text(json.dumps({'status': 'finished'}))

    ids = [s.sample_id for s in spec.samples()]
    lay(ids[0], keys[ids[0]], 0)        # finished: reused
    lay(ids[1], keys[ids[1]], -9)       # killed at its timeout: redone
    lay(ids[2], keys[ids[2]], 3)        # failed (a node died): a result, reused
    said = []
    todo, reused = runner.plan(spec, out, keys, say=said.append)
    assert [s.sample_id for s in todo] == [ids[1]]
    assert [s.sample_id for s in reused] == [ids[0], ids[2]]
    assert said == [f'[hvs-sweep] {ids[1]}: run again, it was killed (exit code -9)']
    assert not (out / 'runs' / ids[1]).exists() and (out / 'runs' / ids[0]).exists()
    # the base experiment edited (not an override): every key changes, every run is redone
    data = yaml.safe_load(exp.read_text())
    data['nodes']['arbiter']['params']['max_linear'] = 0.09
    exp.write_text(yaml.safe_dump(data, sort_keys=False))
    edited = runner.run_keys(spec)
    assert all(edited[k] != keys[k] for k in keys)
    todo, reused = runner.plan(spec, out, edited, say=said.append)
    assert [s.sample_id for s in todo] == ids and reused == []
    assert said[-1] == (f'[hvs-sweep] {ids[2]}: run again, the configuration or the package '
                        'version changed')
    # another package version changes the keys too; the output directory does not
    exp.write_text(base.read_text())
    monkeypatch.setattr(humanoid_vs_ros, '__version__', '0.0.0-other')
    assert all(v != keys[k] for k, v in runner.run_keys(spec).items())
    monkeypatch.undo()
    assert runner.run_keys(spec) == keys
