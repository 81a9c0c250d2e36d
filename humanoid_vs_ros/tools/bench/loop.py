"""
``hvs-bench loop``: real-time factor and image -> command latency of a whole experiment.

Runs an experiment with :mod:`humanoid_vs_ros.tools.experiment.orchestrator` (each node in its own
process, or ``--in-process``) and reports

* the real-time factor: simulation time over wall time from the first tick;
* the tick -> command latency measured by the orchestrator's monitor: wall time from a ``/clock``
  tick to the arbiter's ``/vs/camera_twist`` stamped with that tick (every tick, median, p95);
* the image -> command latency, measured by an observer node of this benchmark in the run's
  domain: wall time from the arrival of a head-camera image stamped t_k to the arrival of the
  arbiter's ``/vs/camera_twist`` stamped t_k (published together with ``/cmd_vel``, which has no
  header), on image ticks only: tracker + servo controller + arbiter + two transport hops.

Default experiment: the short closed loop ``s51_ibvs_eye_in_hand_short`` (all six nodes).
"""

import argparse
import json
from pathlib import Path
import struct
import sys
import tempfile
import threading
import time

from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_OK, Orchestrator
from humanoid_vs_ros.tools.experiment.spec import load_experiment, resolve
import numpy as np


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def cdr_header_stamp_ns(data: bytes) -> int:
    """
    Return the header stamp (ns) of a serialized message that starts with a std_msgs/Header.

    CDR: a 4-byte encapsulation (byte 1: 0 big endian, 1 little endian), then the Header's
    ``stamp`` (int32 sec, uint32 nanosec). The observer subscribes to the 0.9 MB images raw, so
    timing them costs no deserialization (and does not slow the image hop it measures).
    """
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


class _Observer(threading.Thread):
    """Joins the run's domain (read from ``graph.json``) and times images -> camera twists."""

    def __init__(self, out: Path) -> None:
        super().__init__(daemon=True)
        self.out = out
        self.stop = threading.Event()
        self.latencies: list[float] = []
        self.images = 0
        self.error = ''

    def run(self) -> None:
        try:
            self._run()
        except Exception as exc:  # noqa: B902 - a benchmark side channel must not kill the run
            self.error = repr(exc)

    def _run(self) -> None:
        graph = self.out / 'graph.json'
        while not graph.exists() and not self.stop.is_set():
            time.sleep(0.05)
        if self.stop.is_set():
            return
        domain = json.loads(graph.read_text())['domain_id']
        from geometry_msgs.msg import TwistStamped
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        import rclpy.signals
        import rclpy.utilities
        from sensor_msgs.msg import Image
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = rclpy.create_node('hvs_bench_observer', context=ctx)
        seen: dict[int, float] = {}

        def on_image(data: bytes) -> None:
            self.images += 1
            seen[cdr_header_stamp_ns(data)] = time.monotonic()

        def on_twist(msg) -> None:
            t0 = seen.pop(_stamp_ns(msg.header.stamp), None)
            if t0 is not None:
                self.latencies.append(time.monotonic() - t0)

        node.create_subscription(Image, '/camera/front/image_raw', on_image, 5, raw=True)
        node.create_subscription(TwistStamped, '/vs/camera_twist', on_twist, 100)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            while not self.stop.is_set():
                ex.spin_once(timeout_sec=0.05)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.utilities.try_shutdown(context=ctx)


def _stats(values_s: list[float]) -> dict:
    if not values_s:
        return {'median': None, 'p95': None, 'samples': 0}
    a = 1e3 * np.asarray(values_s)
    return {'median': float(np.median(a)), 'p95': float(np.percentile(a, 95)),
            'samples': int(len(a))}


def main(argv=None) -> int:
    """Run the benchmark; print a table; ``--json FILE`` writes the numbers."""
    parser = argparse.ArgumentParser(prog='hvs-bench loop', description=__doc__.split('\n')[1])
    parser.add_argument('--experiment', default='s51_ibvs_eye_in_hand_short')
    parser.add_argument('--duration', type=float, default=None, help='override (sim s)')
    parser.add_argument('--in-process', action='store_true')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default=None,
                        help='override the clock mode')
    parser.add_argument('--json', type=Path, default=None)
    args = parser.parse_args(argv)
    spec = load_experiment(resolve(args.experiment))
    if args.duration:
        spec.settings['duration'] = args.duration
    if args.mode:
        spec.settings['mode'] = args.mode
    with tempfile.TemporaryDirectory(prefix='hvs_bench_loop_') as tmp:
        out = Path(tmp) / 'run'
        observer = _Observer(out)
        observer.start()
        try:
            code = Orchestrator(spec, out, in_process=args.in_process, quiet=True).run()
        finally:
            observer.stop.set()
            observer.join(timeout=10.0)
        metrics = json.loads((out / 'metrics.json').read_text())
    tick = metrics.get('tick_to_command_latency_ms') or {}
    image = _stats(observer.latencies)
    result = {'experiment': args.experiment, 'in_process': args.in_process,
              'nodes': len(spec.nodes) + 1, 'mode': spec.settings['mode'],
              'sim_time_s': metrics.get('sim_time_s'),
              'real_time_factor': metrics.get('real_time_factor'),
              'latency_median_ms': tick.get('median'), 'latency_p95_ms': tick.get('p95'),
              'image_to_cmd_median_ms': image['median'], 'image_to_cmd_p95_ms': image['p95'],
              'image_to_cmd_samples': image['samples'], 'observer_error': observer.error,
              'status': metrics.get('status')}
    for k, v in result.items():
        print(f'{k:24s} {v:.3f}' if isinstance(v, float) else f'{k:24s} {v}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0 if code == EXIT_OK else code


if __name__ == '__main__':
    sys.exit(main())
