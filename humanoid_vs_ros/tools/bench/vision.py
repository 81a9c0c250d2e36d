"""
``hvs-bench vision``: per-frame cost of the vision pipeline on one core, and the estimator choice.

Measures, on synthetic 640 x 480 views of the target poster (``vision.synthetic``, rendering not
timed):

* tracking: ``FeatureTracker.update`` on frames handled by Lucas-Kanade + per-frame homography
  (gray conversion, contrast normalization, forward-backward LK, robust H, checks);
* re-initialisation: ``update`` after ``reset()`` (Shi-Tomasi + SIFT + ratio/cross-check
  matching + robust H + LK refinement against the warped target);
* obstacle detection per depth frame (``detect_obstacle``, 640 x 480 closed-form depth);
* the robust-estimator comparison (RANSAC, USAC_DEFAULT, USAC_MAGSAC, USAC_ACCURATE) on the same
  matches: time, inliers, transfer error against the ground truth, success rate, with the
  matcher's own outliers and with 40 % extra random outliers;
* robustness of the degraded 20 s gait sequence (blur, brightness steps, occlusion, noise).

``cv2.setNumThreads(1)``; ``hvs-bench`` limits BLAS to one thread before this module loads.
Targets: tracking >= 100 Hz median, re-initialisation < 60 ms.
"""

import argparse
import json
import os
import sys
import time

import cv2
from humanoid_vs_ros.sim.texture import poster
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.checks import local_normalize
from humanoid_vs_ros.vision.obstacle_depth import detect_obstacle
from humanoid_vs_ros.vision.tracker import FeatureTracker, TrackerParams
import numpy as np


class _Timer:
    """Wall-clock and thread CPU time of a block (CPU time is robust to a shared machine)."""

    def __enter__(self):
        """Start."""
        self.w0, self.c0 = time.perf_counter(), time.thread_time()
        return self

    def __exit__(self, *exc):
        """Stop; ``wall`` and ``cpu`` in seconds."""
        self.wall = time.perf_counter() - self.w0
        self.cpu = time.thread_time() - self.c0
        return False


def _stats(samples) -> dict:
    """
    Return median / p95 / max in milliseconds (wall and thread CPU) and the count.

    ``samples``: list of ``_Timer`` or of wall-clock seconds.
    """
    wall = np.asarray([getattr(x, 'wall', x) for x in samples], float) * 1e3
    out = {'median_ms': float(np.median(wall)), 'p95_ms': float(np.percentile(wall, 95)),
           'max_ms': float(wall.max()), 'n': int(wall.size)}
    if samples and hasattr(samples[0], 'cpu'):
        cpu = np.asarray([x.cpu for x in samples], float) * 1e3
        out.update(cpu_median_ms=float(np.median(cpu)), cpu_p95_ms=float(np.percentile(cpu, 95)))
    return out


def bench_tracking(n_frames: int, scene) -> dict:
    """Time tracked and re-initialised frames over a (clean and degraded) gait sequence."""
    K, P, target = scene
    tracker = FeatureTracker(sy.render(P, K, target), K)
    poses = sy.gait_sequence(n_frames, 12.0, seed=2)
    th, tw = P.texture.shape[:2]
    corners = ft.transfer(sy.texture_to_image(P, K, target),
                          np.array([[0, 0], [tw - 1, 0], [tw - 1, th - 1], [0, th - 1]], float))
    rng = np.random.default_rng(5)
    out = {}
    for label, degrade in (('clean', False), ('degraded', True)):
        frames = [sy.render(P, K, p) for p in poses]
        if degrade:
            frames = [sy.gait_degradation(f, k, rng) for k, f in enumerate(frames)]
        tracker.reset()
        track_t, reinit_t, inliers, errors = [], [], [], []
        run = worst_run = lost = 0
        for k, img in enumerate(frames):
            with _Timer() as dt:
                res = tracker.update(img)
            if res.ok:
                (reinit_t if res.reinitialised else track_t).append(dt)
                inliers.append(res.inlier_count)
                G_gt, _ = sy.ground_truth_homography(K, target, poses[k])
                c = corners
                errors.append(float(np.max(np.linalg.norm(
                    ft.transfer(res.G, c) - ft.transfer(G_gt, c), axis=1))))
                run = 0
            else:
                lost += 1
                run += 1
                worst_run = max(worst_run, run)
        out[label] = {'tracking': _stats(track_t), 'reinit_in_sequence': _stats(reinit_t)
                      if reinit_t else None, 'frames': len(frames), 'frames_without_H': lost,
                      'max_consecutive_without_H': worst_run, 'min_inliers': int(min(inliers)),
                      'median_inliers': float(np.median(inliers)),
                      'max_transfer_error_px': float(max(errors)),
                      'median_transfer_error_px': float(np.median(errors))}
    return out


def _random_pose(rng):
    """Random camera pose 1.0-2.6 m from the poster, within +-25 deg of yaw."""
    return sy.camera_pose(rng.uniform(-0.35, 0.35), rng.uniform(-0.1, 0.1), rng.uniform(1.0, 2.6),
                          rng.uniform(-0.45, 0.45), rng.uniform(-0.06, 0.06),
                          rng.uniform(-0.05, 0.05))


def bench_reinit(n: int, scene) -> dict:
    """Time a full re-initialisation (update after reset) on random views, with a breakdown."""
    K, P, target = scene
    tracker = FeatureTracker(sy.render(P, K, target), K)
    rng = np.random.default_rng(11)
    total, parts = [], {'corners': [], 'sift': [], 'match': [], 'ransac': [], 'lcn': []}
    ok = 0
    p = tracker.params
    for _ in range(n):
        img = sy.render(P, K, _random_pose(rng))
        tracker.reset()
        with _Timer() as dt:
            res = tracker.update(img)
        total.append(dt)
        ok += res.ok
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        t0 = time.perf_counter()
        pts = ft.detect_corners(gray, p.corner_params)
        t1 = time.perf_counter()
        cur = ft.describe(gray, pts, (p.sift_size_px,))
        t2 = time.perf_counter()
        ic, it = ft.match(cur, tracker.target_features, p.ratio, p.cross_check)
        t3 = time.perf_counter()
        ft.robust_homography(tracker.target_features.points[it], cur.points[ic], p.ransac_method,
                             p.ransac_threshold_px)
        t4 = time.perf_counter()
        local_normalize(gray)
        t5 = time.perf_counter()
        for key, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            parts[key].append(dt)
    return {'reinit': _stats(total), 'success_rate': ok / n,
            'breakdown_median_ms': {k: float(np.median(v) * 1e3) for k, v in parts.items()}}


def bench_ransac(n: int, scene) -> dict:
    """Compare the robust estimators on identical matches (own outliers, +40 % random)."""
    K, P, target = scene
    tracker = FeatureTracker(sy.render(P, K, target), K)
    p = tracker.params
    rng = np.random.default_rng(3)
    cases = []
    for _ in range(n):
        pose = _random_pose(rng)
        gray = cv2.cvtColor(sy.add_noise(sy.render(P, K, pose), 3.0, rng), cv2.COLOR_RGB2GRAY)
        cur = ft.describe(gray, ft.detect_corners(gray, p.corner_params), (p.sift_size_px,))
        ic, it = ft.match(cur, tracker.target_features, p.ratio, p.cross_check)
        G_gt, _ = sy.ground_truth_homography(K, target, pose)
        cases.append((tracker.target_features.points[it], cur.points[ic], G_gt))
    # error evaluated over the poster region of the target image (where H is defined)
    A = sy.texture_to_image(P, K, target)
    th, tw = P.texture.shape[:2]
    grid = np.stack(np.meshgrid(np.linspace(0, tw - 1, 5), np.linspace(0, th - 1, 5)), -1)
    grid = ft.transfer(A, grid.reshape(-1, 2))
    out = {}
    for extra in (0.0, 0.4):
        res = {}
        for method in ft.RANSAC_METHODS:
            times, errs, inl_counts, fails, outlier_rates = [], [], [], 0, []
            rng2 = np.random.default_rng(7)
            for src, dst, G_gt in cases:
                if extra:
                    m = int(extra * len(src) / (1 - extra))
                    src = np.vstack([src, rng2.uniform([0, 0], [640, 480], (m, 2))])
                    dst = np.vstack([dst, rng2.uniform([0, 0], [640, 480], (m, 2))])
                true_err = np.linalg.norm(ft.transfer(G_gt, src) - dst, axis=1)
                outlier_rates.append(float(np.mean(true_err > 3.0)))
                reps = []
                for _ in range(3):
                    t0 = time.perf_counter()
                    G, inl = ft.robust_homography(src, dst, method, p.ransac_threshold_px,
                                                  p.ransac_confidence, p.ransac_max_iters)
                    reps.append(time.perf_counter() - t0)
                times.append(min(reps))
                if G is None:
                    fails += 1
                    continue
                e = float(np.max(np.linalg.norm(ft.transfer(G, grid) - ft.transfer(G_gt, grid),
                                                axis=1)))
                errs.append(e)
                inl_counts.append(int(inl.sum()))
                fails += e > 3.0
            res[method] = {'time': _stats(times), 'median_inliers': float(np.median(inl_counts)),
                           'median_error_px': float(np.median(errs)),
                           'p95_error_px': float(np.percentile(errs, 95)),
                           'failures': int(fails), 'cases': len(cases),
                           'mean_outlier_rate': float(np.mean(outlier_rates))}
        out[f'extra_outliers_{int(extra * 100)}pct'] = res
    return out


def bench_obstacle(n: int) -> dict:
    """Time ``detect_obstacle`` on closed-form depth frames (tube, floor, wall)."""
    K = sy.camera_matrix(640, 480, sy.DEPTH_CAMERA.hfov)
    T = sy.depth_camera_pose()
    rng = np.random.default_rng(4)
    times, errs = [], []
    for _ in range(n):
        cyl = sy.Cylinder(rng.uniform(0.7, 2.5), rng.uniform(-0.3, 0.3), 0.05, 0.44)
        D = sy.render_depth(K, (640, 480), T, [cyl], [sy.Wall((-1.0, 0.0), -3.0)])
        D = D + rng.normal(0, 0.005, D.shape).astype(np.float32)
        with _Timer() as dt:
            obs = detect_obstacle(D, K, T)
        times.append(dt)
        if obs.visible:
            errs.append(abs(obs.distance_m - (np.hypot(cyl.x, cyl.y) - cyl.radius)))
    return {'obstacle': _stats(times), 'max_distance_error_m': float(max(errs)),
            'detected': len(errs), 'frames': n}


def main(argv=None) -> int:
    """Run the vision benchmark; print a summary and optionally write JSON."""
    parser = argparse.ArgumentParser(prog='hvs-bench vision', description=__doc__)
    parser.add_argument('--json', metavar='FILE', help='write the results as JSON')
    parser.add_argument('--frames', type=int, default=240, help='gait sequence length')
    parser.add_argument('--reinit', type=int, default=40, help='re-initialisation samples')
    parser.add_argument('--ransac-cases', type=int, default=40, help='view pairs per estimator')
    parser.add_argument('--depth-frames', type=int, default=40, help='depth frames')
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    K = sy.camera_matrix()
    scene = (K, sy.Poster(poster(), 1.2), sy.camera_pose(0.0, 0.0, 1.55, np.deg2rad(10.0)))
    results = {'opencv': cv2.__version__, 'threads': cv2.getNumThreads(),
               'load_average': os.getloadavg()[0],
               'image': '640x480', 'ransac_method': TrackerParams().ransac_method}
    results['tracking'] = bench_tracking(args.frames, scene)
    results['reinit'] = bench_reinit(args.reinit, scene)
    results['obstacle'] = bench_obstacle(args.depth_frames)
    results['ransac'] = bench_ransac(args.ransac_cases, scene)
    tr = results['tracking']
    print(f"OpenCV {results['opencv']}, {results['threads']} thread, 640x480, "
          f"estimator {results['ransac_method']}, load average {results['load_average']:.2f}")
    for label in ('clean', 'degraded'):
        s = tr[label]
        print(f"tracking ({label}): median {s['tracking']['median_ms']:.2f} ms "
              f"({1e3 / s['tracking']['median_ms']:.0f} Hz), p95 {s['tracking']['p95_ms']:.2f} ms"
              f" (CPU median {s['tracking']['cpu_median_ms']:.2f} ms);"
              f" frames without H {s['frames_without_H']}/{s['frames']}, max consecutive "
              f"{s['max_consecutive_without_H']}, min inliers {s['min_inliers']}, max transfer "
              f"error {s['max_transfer_error_px']:.2f} px")
    r = results['reinit']
    parts = ', '.join(f'{k} {v:.1f}' for k, v in r['breakdown_median_ms'].items())
    print(f"re-init: median {r['reinit']['median_ms']:.1f} ms, p95 {r['reinit']['p95_ms']:.1f}"
          f" ms (CPU median {r['reinit']['cpu_median_ms']:.1f} ms), success "
          f"{100 * r['success_rate']:.0f} %, breakdown (median ms) {parts}")
    o = results['obstacle']
    t = o['obstacle']
    print(f"obstacle: median {t['median_ms']:.1f} ms, p95 {t['p95_ms']:.1f} ms (CPU median "
          f"{t['cpu_median_ms']:.1f} ms), max distance error "
          f"{100 * o['max_distance_error_m']:.2f} cm ({o['detected']}/{o['frames']} detected)")
    for case, res in results['ransac'].items():
        print(f'estimators, {case}:')
        for m, s in res.items():
            print(f"  {m:14s} median {s['time']['median_ms']:.3f} ms p95 {s['time']['p95_ms']:.3f}"
                  f" ms, inliers {s['median_inliers']:.0f}, error median "
                  f"{s['median_error_px']:.3f} px p95 {s['p95_error_px']:.3f} px, failures "
                  f"{s['failures']}/{s['cases']}, outlier rate {s['mean_outlier_rate']:.2f}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
