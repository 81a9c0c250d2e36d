"""
``hvs-video BAG [--out run.mp4]``: the servo overlay and the top view of a run, side by side.

One video frame per recorded ``/vs/overlay`` image (the camera rate; the head or fixed camera
image when a bag has no overlay), at the rate the frames were recorded: on the left the overlay,
on the right the scene seen from above, drawn from the recorded ``/vs/scene`` markers
(:mod:`humanoid_vs_ros.analysis.top_view`). A progress bar goes to stderr.

Decision: OpenCV's writer with the MPEG-4 part 2 codec (``mp4v``): the pip OpenCV has no H.264
encoder, and its VP9 encoder took 340 ms a frame here (``mp4v``: 5 ms). VLC, mpv, ffplay and
QuickTime play it; most web browsers do not.
"""

import argparse
from pathlib import Path
import sys

import cv2
from humanoid_vs_ros.analysis.top_view import items_from_markers, scene_bounds, SceneState
from humanoid_vs_ros.analysis.top_view import TopView
from humanoid_vs_ros.bags.reader import image_rgb, messages, run_config, stamp_seconds
from humanoid_vs_ros.bags.reader import topic_counts
import numpy as np

SCENE = '/vs/scene'
#: frame sources, first present wins
FRAME_TOPICS = ('/vs/overlay', '/camera/front/image_raw', '/fixed_camera/image_raw')
#: namespaces that set the top view's extent (not the long walls)
BOUNDS_NS = ('robot', 'goal', 'security_circle', 'footsteps', 'com_trail', 'perceived_obstacle')


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled, self.shown = max(1, total), enabled, -1

    def __call__(self, done: int) -> None:
        pct = int(100 * done / self.total)
        if self.enabled and pct != self.shown:
            self.shown = pct
            bar = '#' * (pct // 4)
            print(f'\r[hvs-video] [{bar:<25}] {pct:3d} % {done}/{self.total} frames', end='',
                  file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.enabled:
            print(file=sys.stderr, flush=True)


def _bounds(bag) -> tuple:
    pts = []
    for m in messages(bag, [SCENE]):
        for it in items_from_markers(m.msg.markers):
            if it.shape == 'delete' or it.ns not in BOUNDS_NS and not (
                    it.ns == 'world' and it.shape in ('cylinder', 'triangles')):
                continue                # the poster and the obstacles, not the long walls
            pts.append(np.asarray(it.pose)[:2, 3][None])
            if it.points is not None:
                pts.append(it.world_points()[:, :2])
    return scene_bounds(np.vstack(pts) if pts else np.zeros((0, 2)))


def _camera_rate(bag, source: str) -> float:
    """Return the run's camera rate (the sim bridge's parameter), else the frames' mean rate."""
    nodes = run_config(bag).get('nodes') or {}
    bridge = (nodes.get('sim_bridge') or {}).get('params') or {}
    tracker = (nodes.get('tracker') or {}).get('params') or {}
    fixed = source.startswith('/fixed') or tracker.get('configuration') == 'eye_to_hand'
    if nodes.get('sim_bridge') is not None:
        return float(bridge.get('fixed_camera_rate' if fixed else 'camera_rate', 12.0))
    times = [m.t_bag_ns * 1e-9 for m in messages(bag, [source], deserialize=False)]
    span = times[-1] - times[0] if times else 0.0
    return round((len(times) - 1) / span, 3) if len(times) > 1 and span > 0 else 12.0


def make_video(bag, out, size: int = 480, codec: str = 'mp4v', progress: bool = True) -> dict:
    """
    Write the video of ``bag`` to ``out``; return {'path', 'frames', 'fps', 'source'}.

    Raises ValueError when the bag has no camera or overlay image, or the writer cannot open.
    """
    bag, out = Path(bag), Path(out)
    counts = topic_counts(bag)
    source = next((t for t in FRAME_TOPICS if counts.get(t)), None)
    if source is None:
        raise ValueError(f'{bag}: no images on {", ".join(FRAME_TOPICS)}; nothing to show')
    view = TopView(_bounds(bag), size)
    state = SceneState()
    n_total = counts[source]
    frames = []
    fps = _camera_rate(bag, source)
    writer = None
    bar = _Progress(n_total, progress)
    try:
        for m in messages(bag, [SCENE, source]):
            if m.topic == SCENE:
                state.apply(items_from_markers(m.msg.markers))
                continue
            left = image_rgb(m.msg)
            h = left.shape[0]
            top = view.draw(state, stamp_seconds(m.msg.header.stamp))
            if top.shape[0] != h:
                top = cv2.resize(top, (h, h), interpolation=cv2.INTER_AREA)
            frame = np.hstack([left, top])
            if writer is None:
                out.parent.mkdir(parents=True, exist_ok=True)
                writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*codec), fps,
                                         (frame.shape[1], frame.shape[0]))
                if not writer.isOpened():
                    raise ValueError(f'OpenCV cannot write {out} with codec {codec!r}')
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            frames.append(stamp_seconds(m.msg.header.stamp))
            bar(len(frames))
    finally:
        bar.end()
        if writer is not None:
            writer.release()
    return {'path': str(out), 'frames': len(frames), 'fps': fps, 'source': source}


def main(argv=None) -> int:
    """Console script ``hvs-video``."""
    parser = argparse.ArgumentParser(prog='hvs-video', description=__doc__.split('\n')[1])
    parser.add_argument('bag', type=Path, help='rosbag2 directory (MCAP or sqlite3) or .mcap')
    parser.add_argument('--out', type=Path, default=Path('run.mp4'), help='video file (.mp4)')
    parser.add_argument('--size', type=int, default=480, help='top view size in pixels')
    parser.add_argument('--codec', default='mp4v', help="OpenCV fourcc (default 'mp4v')")
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    try:
        res = make_video(args.bag, args.out, args.size, args.codec, not args.quiet)
    except (ValueError, OSError) as exc:
        print(f'hvs-video: {exc}', file=sys.stderr)
        return 2
    print(f'{res["path"]}: {res["frames"]} frames at {res["fps"]:g} fps ({res["source"]} and '
          f'the top view of /vs/scene)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
