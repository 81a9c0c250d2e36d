"""
Per-frame error of the eye-to-hand dot-pattern estimate against the simulator, from a run's bag.

``python -m humanoid_vs_ros.analysis.dot_pose RUN_DIR`` (an ``hvs-experiment`` output of an
eye-to-hand experiment recorded with its images): every fixed-camera frame goes through the dot
detection and each ``homography_model`` (:mod:`humanoid_vs_ros.vision.eye_to_hand`), then through
the servo task of the run's own parameters (decomposition, metric translation, eq. (18)); the
robot pose in the camera frame it gives is compared with the simulator's torso pose at the image's
stamp (``/ground_truth/odom/batch``), and the dot centres with the projection of the simulator's
dots (the target view is rendered again, as the bridge renders it). Errors: the dot centres (px),
the pattern centre (m) and the orientation (rad, a rotation vector), in the camera frame, and e's
translation (the displacement of eq. (16), m). Decision: the pattern centre, not the base frame
0.61 m under it, is the point compared -- the fixed camera measures the pattern; the torso's own
tilt then moves the base frame's error by the tilt times 0.61 m whatever the estimator.
"""

import argparse
import math
from pathlib import Path
import sys

from humanoid_vs_ros.bags import reader as hb
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core import task_functions as tf
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.vision.eye_to_hand import HOMOGRAPHY_MODELS
import numpy as np
from scipy.spatial.transform import Rotation
import yaml

IMAGE_TOPIC = '/fixed_camera/image_raw'
GROUND_TRUTH = '/ground_truth/odom/batch'


def _servo_config(run: Path) -> sc.ServoConfig:
    doc = yaml.safe_load((run / 'params' / 'servo_controller.yaml').read_text(encoding='utf-8'))
    values = doc['servo_controller']['ros__parameters']
    p = {s.name: s.default for s in sc.SERVO_SPECS}
    p.update({k: v for k, v in values.items() if k in p})
    return sc.config_from_params(p)


def _frames(bag_dir: Path):
    """Yield ('image', stamp s, rgb) and ('truth', stamp s, T_world_torso (4, 4)) in bag order."""
    for m in hb.messages(bag_dir, {IMAGE_TOPIC, GROUND_TRUTH}, images={IMAGE_TOPIC}):
        if m.topic == IMAGE_TOPIC:
            yield 'image', hb.stamp_seconds(m.msg.header.stamp), hb.image_rgb(m.msg)
            continue
        t0 = hb.stamp_seconds(m.msg.header.stamp)
        for pt in m.msg.points:
            tr, q = pt.transforms[0].translation, pt.transforms[0].rotation
            T = pose_matrix(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix(),
                            np.array([tr.x, tr.y, tr.z]))
            yield 'truth', t0 + hb.stamp_seconds(pt.time_from_start), T


def frame_errors(run_dir, noise_sigma: float = 0.0, seed: int = 0) -> dict:
    """
    Return the per-frame errors of a run (module docstring), keyed by homography model.

    ``noise_sigma`` > 0 adds Gaussian pixel noise of that standard deviation (grey levels,
    ``default_rng(seed)``, clipped to 0-255) to every recorded image first (the renderer has
    none).

    Each value: dict of ``t`` (N,) s, ``centroid_px`` (N, n_dots, 2), ``centre_m`` (N, 3),
    ``rotation_rad`` (N, 3) and ``e_translation_m`` (N, 3), camera frame. Frames without the
    pattern (or without ground truth at their stamp) are left out; ``lost`` counts them.
    """
    from humanoid_vs_ros.sim import sensors
    from humanoid_vs_ros.sim.scene import FIXED_CAMERA, load_scene
    from humanoid_vs_ros.sim.simulator import RobotSim
    from humanoid_vs_ros.sim.target_view import render_target_view
    from humanoid_vs_ros.vision.config import load_vision_config
    from humanoid_vs_ros.vision.eye_to_hand import detect_dots, DotPatternTracker
    run = Path(run_dir)
    config = hb.run_config(run / 'bag')
    scene_file = run / 'scene.yaml'
    scene = load_scene(str(scene_file) if scene_file.exists() else config['scene'])
    goal = config['goal_pose']
    cfg = _servo_config(run)
    sim = RobotSim(scene, cameras=(FIXED_CAMERA,))
    target = render_target_view(sim, goal, 'fixed')
    K = sim.intrinsics(FIXED_CAMERA)
    T_world_cam = sim.camera_pose(FIXED_CAMERA)
    T_cam_goal = np.linalg.solve(T_world_cam, sim.torso_pose())
    dots_torso = scene.pattern.dots_in_plate() + np.array(sim.profile.pattern_mount)
    centre = dots_torso.mean(axis=0)
    params = load_vision_config(None).dot_pattern
    trackers = {m: DotPatternTracker.from_target_image(
        target, _with_model(params, m), params.min_contrast, K) for m in HOMOGRAPHY_MODELS}
    desired = trackers[HOMOGRAPHY_MODELS[0]].desired_px
    truth_des = sensors.project(K, T_world_cam, sim.pattern_points_world())
    order = np.argmin(np.linalg.norm(desired[:, None] - truth_des[None], axis=2), axis=1)
    sim.close()
    truth, images = {}, []
    for kind, stamp, value in _frames(run / 'bag'):
        (images.append((stamp, value)) if kind == 'image'
         else truth.__setitem__(round(stamp, 4), value))
    out = {m: {k: [] for k in ('t', 'centroid_px', 'centre_m', 'rotation_rad',
                               'e_translation_m')} for m in HOMOGRAPHY_MODELS}
    lost, previous = 0, None
    rng = np.random.default_rng(seed)
    for stamp, rgb in images:
        if noise_sigma > 0.0:
            rgb = np.clip(rgb + rng.normal(0.0, noise_sigma, rgb.shape), 0, 255).astype(np.uint8)
        T_world_torso = truth.get(round(stamp, 4))
        det = detect_dots(rgb, params, previous)
        previous = det.points_px if det.ok else None
        if T_world_torso is None or not det.ok:
            lost += 1
            continue
        T_true = np.linalg.solve(T_world_cam, T_world_torso)
        dots = sensors.project(K, T_world_cam,
                               dots_torso @ T_world_torso[:3, :3].T + T_world_torso[:3, 3])
        for model, trk in trackers.items():
            res = out[model]
            task = sc.servo_task(trk.homography(det.points_px), K, cfg)
            dec = task.decomposition
            T_bar = pose_matrix(dec.R, tf.metric_translation(dec, cfg.d_target))
            T_est = np.linalg.solve(T_bar, T_cam_goal)
            T_bar_true = T_cam_goal @ np.linalg.inv(T_true)
            res['t'].append(stamp)
            res['centroid_px'].append(det.points_px - dots[order])
            res['centre_m'].append(T_est[:3, :3] @ centre + T_est[:3, 3]
                                   - (T_true[:3, :3] @ centre + T_true[:3, 3]))
            res['rotation_rad'].append(T_true[:3, :3] @ Rotation.from_matrix(
                T_true[:3, :3].T @ T_est[:3, :3]).as_rotvec())
            res['e_translation_m'].append(T_bar[:3, 3] - T_bar_true[:3, 3])
    result = {m: {k: np.asarray(v) for k, v in d.items()} for m, d in out.items()}
    result['lost'] = lost
    return result


def _with_model(params, model: str):
    from dataclasses import replace
    return replace(params, homography_model=model)


def summary_table(errors: dict) -> str:
    """Return a Markdown table of the rms and p95 of each error component (mm, mrad, px)."""
    rows = ['| homography model | frames | dot centres rms / max [px] | pattern centre rms '
            '(x, y, z) [mm] | p95 [mm] | orientation rms (x, y, z) [mrad] | p95 [mrad] | '
            "e's translation rms (x, y, z) [mm] |",
            '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for model in HOMOGRAPHY_MODELS:
        d = errors[model]
        if not len(d['t']):
            continue
        c = np.linalg.norm(d['centroid_px'], axis=2)

        def fmt(a, scale):
            return ', '.join(f'{scale * v:.2f}' for v in a)

        rms = {k: np.sqrt(np.mean(d[k] ** 2, axis=0)) for k in
               ('centre_m', 'rotation_rad', 'e_translation_m')}
        p95 = {k: np.percentile(np.abs(d[k]), 95, axis=0) for k in ('centre_m', 'rotation_rad')}
        rows.append(f'| {model} | {len(d["t"])} | {math.sqrt(np.mean(c ** 2)):.3f} / '
                    f'{c.max():.3f} | {fmt(rms["centre_m"], 1e3)} | {fmt(p95["centre_m"], 1e3)}'
                    f' | {fmt(rms["rotation_rad"], 1e3)} | {fmt(p95["rotation_rad"], 1e3)} | '
                    f'{fmt(rms["e_translation_m"], 1e3)} |')
    return '\n'.join(rows)


def main(argv=None) -> int:
    """Print the per-frame error table of a run directory (exit 2 on a bad directory)."""
    ap = argparse.ArgumentParser(prog='python -m humanoid_vs_ros.analysis.dot_pose',
                                 description=__doc__.strip().splitlines()[0])
    ap.add_argument('run', help='hvs-experiment output directory (eye-to-hand, with images)')
    ap.add_argument('--noise', type=float, default=0.0, metavar='SIGMA',
                    help='add Gaussian pixel noise (grey levels) to the images first')
    args = ap.parse_args(argv)
    if not 0.0 <= args.noise <= 100.0:
        print(f'--noise must be in [0, 100] grey levels, got {args.noise}', file=sys.stderr)
        return 2
    run = Path(args.run)
    if not (run / 'bag').is_dir() or not (run / 'params' / 'servo_controller.yaml').exists():
        print(f'{run}: not an hvs-experiment output (bag/, params/servo_controller.yaml)',
              file=sys.stderr)
        return 2
    errors = frame_errors(run, args.noise)
    print(summary_table(errors))
    print(f'frames without the pattern or ground truth: {errors["lost"]}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
