"""
hvs-reproduce and hvs-replay on a SHORT §5.1 run (config/experiments/repro_short.yaml).

One real run of the graph (sim bridge, walking generator, tracker, servo controller, arbiter,
recorder, each in its own process) feeds every test of the module:

* hvs-reproduce writes the bag, metrics.json, every figure the run's topics allow and the results
  table;
* the metrics recomputed from the bag alone (rosbags, ``metrics.compute_metrics(load_bag())``)
  equal metrics.json (written by the orchestrator while the graph shut down);
* replaying the bag into fresh tracker / servo / arbiter nodes reproduces the recorded task error.

Replay tolerance: max_t ||e_replay - e_recorded|| <= 1e-9. The replay sends the recorded image
bytes in the recorded order and re-renders the same reference image with the same MuJoCo model,
so the tracker, the homography decomposition and the task error run on bit-identical input with
deterministic code (OpenCV's RANSAC is seeded): the errors should be equal to the last bit; 1e-9
(against ||e|| ~ 0.4) leaves room only for a different floating-point summation order, while any
tracker divergence (another image, another target, a lost frame) moves e by >= 1e-4. At least
90 % of the recorded samples must be matched in time (an unmatched sample means the recorder's
clock lagged the image by more than 40 ms, see :mod:`humanoid_vs_ros.tools.replay`).
"""

import json
import math
from pathlib import Path

from humanoid_vs_ros.analysis.metrics import compute_metrics, METRIC_TOPICS
from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools import replay as rp
from humanoid_vs_ros.tools import reproduce as rr
import numpy as np
import pytest

SHORT = 'repro_short'
REPLAY_TOLERANCE = 1e-9
FIGURES = ('fig05_tbg', 'fig06_task_error', 'fig08_image_points', 'fig09_cmd_vel',
           'fig10_cop_frontal', 'fig11_cop_lateral', 'fig12_path')
#: compute_metrics keys that depend on wall time, not on the recorded run.
WALL_KEYS = {'real_time_factor'}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    res = isolate_this_process()
    out = tmp_path_factory.mktemp('repro')
    try:
        result = rr.reproduce([SHORT], out, quiet=True)
        yield out, result
    finally:
        res.release()


def test_reproduce_writes_bag_metrics_figures_and_table(run):
    out, result = run
    assert result['exit_codes'] == {SHORT: 0}
    run_dir = out / SHORT
    assert (run_dir / 'bag' / 'metadata.yaml').exists()
    metrics = json.loads((run_dir / 'metrics.json').read_text())
    assert metrics['status'] == 'finished' and not metrics['node_failures']
    for name in FIGURES:
        png = run_dir / 'figures' / f'{name}.png'
        assert png.exists() and png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', png
    table = (out / 'results.md').read_text()
    row = [line for line in table.splitlines() if f'hvs-reproduce {SHORT}' in line]
    assert len(row) == 1
    # the table shows the final position error of the bag's ground truth (independent read)
    rec = load_bag(run_dir / 'bag')
    odom, target = rec.get('/ground_truth/odom'), rec.get('/ground_truth/target')
    err = float(np.hypot(*(odom.data[-1, :2] - target.data[-1, :2])))
    assert f'| {err:.3g} |' in row[0]


def test_the_video_has_one_decodable_frame_per_overlay_image(run, tmp_path):
    """hvs-reproduce's run.mp4 and hvs-video on the same MCAP bag: frames = overlays."""
    import cv2
    from humanoid_vs_ros.bags.reader import image_rgb, messages, topic_counts
    from humanoid_vs_ros.tools import video
    out, result = run
    bag = out / SHORT / 'bag'
    assert (bag / 'metadata.yaml').read_text().count('storage_identifier: mcap') == 1
    n = topic_counts(bag)['/vs/overlay']
    assert n >= 12 * 2
    assert video.main([str(bag), '--out', str(tmp_path / 'v.mp4'), '--quiet']) == 0
    overlays = [image_rgb(m.msg) for m in messages(bag, ['/vs/overlay'])]
    for path in (out / SHORT / 'run.mp4', tmp_path / 'v.mp4'):
        cap = cv2.VideoCapture(str(path))
        fps = cap.get(cv2.CAP_PROP_FPS)
        frames = []
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            frames.append(frame[..., ::-1])
        cap.release()
        assert len(frames) == n, path
        assert frames[0].shape == (480, 640 + 480, 3)
        assert fps == pytest.approx(12.0, abs=0.01)          # the camera rate
        # the left half is the overlay (lossy codec: a few grey levels on average)
        diff = np.abs(frames[n // 2][:, :640].astype(int) - overlays[n // 2].astype(int))
        assert diff.mean() < 8
    assert str(out / SHORT / 'run.mp4') in [str(p) for p in result['videos']]


def test_metrics_read_only_the_metric_topics(run):
    # the orchestrator reads METRIC_TOPICS alone for metrics.json (the test above compares it
    # with the metrics of the whole bag); every topic compute_metrics asks for is among them
    out, _ = run
    rec = load_bag(out / SHORT / 'bag')
    asked = set()
    get, has = rec.get, rec.has
    rec.get = lambda topic: asked.add(topic) or get(topic)
    rec.has = lambda topic: asked.add(topic) or has(topic)
    compute_metrics(rec, security_distance=0.5)
    assert '/vs/task_error' in asked and '/ground_truth/odom' in asked
    assert asked <= set(METRIC_TOPICS)


def test_metrics_recomputed_from_the_bag_equal_metrics_json(run):
    out, _ = run
    stored = json.loads((out / SHORT / 'metrics.json').read_text())
    again = compute_metrics(load_bag(out / SHORT / 'bag'))
    assert set(again) - WALL_KEYS <= set(stored)
    for key, value in again.items():
        if key in WALL_KEYS:
            continue
        if isinstance(value, float) and math.isnan(value):
            assert stored[key] is None, key   # json stores NaN as null
        else:
            assert stored[key] == value, key


def test_replay_reproduces_the_recorded_task_error(run, tmp_path):
    out, _ = run
    res = isolate_this_process()
    try:
        report = rp.replay(out / SHORT / 'bag', tmp_path / 'replay', quiet=True)
    finally:
        res.release()
    rec = load_bag(out / SHORT / 'bag', topics=('/vs/task_error',)).get('/vs/task_error')
    assert report.nodes == ['tracker', 'servo_controller', 'arbiter']
    assert report.matched >= 0.9 * len(rec.t) and report.matched >= 10
    assert report.max_error <= REPLAY_TOLERANCE, report
    assert report.lost_disagreements == 0
    assert report.rms_error <= report.max_error
    assert report.max_recorded_norm > 0.1   # the comparison is not trivially 0 = 0
    assert json.loads((tmp_path / 'replay' / 'replay.json').read_text())['matched'] == \
        report.matched


def test_compare_task_errors_offset_and_time_jitter():
    t = np.arange(0.0, 2.0, 1.0 / 12.0)
    e = np.column_stack([np.sin(t + k) for k in range(6)])
    offset = np.array([0.0, 3e-3, 0.0, 4e-3, 0.0, 0.0])   # norm 5e-3
    jitter = np.where(np.arange(len(t)) % 3 == 0, 0.02, 0.0)
    c = rp.compare_task_errors(t, e, t + jitter, e + offset)
    assert c['matched'] == len(t) and c['unmatched_replayed'] == 0
    assert c['max_error'] == pytest.approx(5e-3) and c['rms_error'] == pytest.approx(5e-3)
    # a replayed run with one image fewer leaves exactly one recorded sample unmatched
    c = rp.compare_task_errors(t, e, np.delete(t, 5), np.delete(e, 5, axis=0))
    assert c['unmatched_recorded'] == 1 and c['max_error'] == 0.0
    # equal counts are paired in order even when the recorder's clock lagged in a burst
    t_burst = t.copy()
    t_burst[8:11] = t[7] + np.array([0.001, 0.002, 0.003])
    c = rp.compare_task_errors(t_burst, e, t, e)
    assert c['matched'] == len(t) and c['max_error'] == 0.0
    # a lost sample (NaN row) on one side only is counted, not differenced
    e_lost = e.copy()
    e_lost[3] = np.nan
    c = rp.compare_task_errors(t, e, t, e_lost)
    assert c['lost_disagreements'] == 1 and c['max_error'] == 0.0


def test_overrides_must_name_replayed_nodes(tmp_path):
    config = {'nodes': {'tracker': {'module': 'humanoid_vs_ros.nodes.tracker', 'params': {}},
                        'sim_bridge': {'module': 'humanoid_vs_ros.nodes.sim_bridge'}}}
    path = tmp_path / 'p.yaml'
    path.write_text('sim_bridge:\n  ros__parameters: {camera_rate: 1.0}\n')
    with pytest.raises(InvalidParameterError, match='sim_bridge'):
        rp.replay_nodes(config, rp.load_overrides(path))
    path.write_text('tracker:\n  ros__parameters: {control_period: 0.2}\n')
    nodes = rp.replay_nodes(config, rp.load_overrides(path))
    assert nodes == [('tracker', 'humanoid_vs_ros.nodes.tracker', {'control_period': 0.2})]
    path.write_text('tracker: [1, 2]\n')
    with pytest.raises(InvalidParameterError, match='ros__parameters'):
        rp.load_overrides(path)


def test_shorten_cuts_duration_and_tbg():
    from humanoid_vs_ros.tools.experiment import spec as exp
    spec = rr.shorten(exp.load_experiment(exp.resolve('s522_ibvs_eye_in_hand_smooth')))
    assert spec.settings['duration'] == rr.SHORT_DURATION_S
    arb = next(n for n in spec.nodes if n.module.endswith('.arbiter'))
    assert arb.params['tbg_duration'] == rr.SHORT_TBG_S


@pytest.mark.slow
@pytest.mark.parametrize('name', [r.name for r in rr.PAPER])
def test_full_experiment(name, tmp_path):
    """Full-length run: bag, metrics, figures; metrics from the bag; replay reproduces e."""
    res = isolate_this_process()
    try:
        result = rr.reproduce([name], tmp_path, quiet=True)
        assert result['exit_codes'] == {name: 0}
        stored = json.loads((tmp_path / name / 'metrics.json').read_text())
        again = compute_metrics(load_bag(tmp_path / name / 'bag'))
        for key, value in again.items():
            if key not in WALL_KEYS and not (isinstance(value, float) and math.isnan(value)):
                assert stored[key] == value, key
        assert (tmp_path / name / 'figures' / 'fig12_path.png').exists()
        report = rp.replay(tmp_path / name / 'bag', tmp_path / 'replay', quiet=True)
        assert report.max_error <= REPLAY_TOLERANCE, report
    finally:
        res.release()


@pytest.mark.slow
@pytest.mark.parametrize('name', ['s51_ibvs_eye_in_hand_start_a'])
def test_paper_target_final_error(name, tmp_path):
    """The paper's target: final position error < 0.05 m from ground truth."""
    res = isolate_this_process()
    try:
        rr.reproduce([name], tmp_path, quiet=True)
    finally:
        res.release()
    rec = load_bag(Path(tmp_path) / name / 'bag')
    odom, target = rec.get('/ground_truth/odom'), rec.get('/ground_truth/target')
    assert float(np.hypot(*(odom.data[-1, :2] - target.data[-1, :2]))) < 0.05
