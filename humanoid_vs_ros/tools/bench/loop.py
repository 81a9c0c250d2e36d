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
  header), on image ticks only: tracker + servo controller + arbiter + two transport hops. The
  observer runs in real-time mode (``--mode realtime``) or with ``--observe``: it receives every
  camera image, and its CPU would count as the orchestrator's;
* the CPU seconds each process used per simulated second (from the first tick to the end,
  ``/proc`` accounting: unlike the wall time it hardly depends on other work on the machine),
  the messages per simulated second of every recorded topic, and the load average.

``--runs N`` repeats the run and reports the median real-time factor; ``--set KEY=VALUE ...``
overrides the experiment as ``hvs-experiment --set`` does (e.g.
``experiment.perception_latency=1``, ``tracker.overlay=false``). ``--sweep`` runs what
``hvs-sweep`` runs by default (no camera images, overlay or scene recorded, hence none drawn;
every node in one process, ``experiment.processes: single``).
``--account`` turns on every node's CPU account (:mod:`humanoid_vs_ros.ros.cpu_account`) and
reports, per process, the CPU milliseconds per simulated second of each callback and lockstep
step, of the executor around them and of the DDS and renderer threads (:func:`account_table`).

Default experiment: the short closed loop ``s51_ibvs_eye_in_hand_short`` (all six nodes).
"""

import argparse
import copy
import json
import os
from pathlib import Path
import struct
import sys
import tempfile
import threading
import time

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import cpu_account
from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_INVALID, EXIT_OK, Orchestrator
from humanoid_vs_ros.tools.experiment.spec import load_experiment, parse_overrides, resolve
from humanoid_vs_ros.tools.sweep.runner import run_overrides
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


def topic_rates(bag: Path, sim_time_s: float) -> dict[str, float]:
    """Return the messages per simulated second of every topic of ``bag`` (raw, no decoding)."""
    from humanoid_vs_ros.bags.reader import messages
    counts: dict[str, int] = {}
    for m in messages(bag, deserialize=False):
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return {t: n / sim_time_s for t, n in sorted(counts.items(), key=lambda kv: -kv[1])}


def read_accounts(logs: Path) -> dict[str, dict]:
    """Return {node: CPU account} from the ``cpu account:`` lines of a run's node logs."""
    out = {}
    for log in sorted(logs.glob('*.log')):
        for line in log.read_text(errors='replace').splitlines():
            if line.startswith(cpu_account.PREFIX):
                out[log.stem] = json.loads(line[len(cpu_account.PREFIX):])
    return out


def account_table(accounts: dict[str, dict], sim_s: float) -> dict[str, dict[str, float]]:
    """
    Return {node: {item: CPU ms per simulated second}} of the accounts of one run.

    Items: ``main thread`` (all of it), each callback (``sub``/``timer``, inclusive of the steps
    inside it) and step (indented with ``.``), ``executor`` (the main thread outside the
    callbacks: waiting, taking and deserializing messages), and each kind of other thread.
    """
    table = {}
    for node, acc in accounts.items():
        k = 1e3 / sim_s
        rows = {'main thread': acc['main_s'] * k}
        by_cpu = sorted(acc['callbacks'].items(), key=lambda kv: -kv[1])
        rows.update({name: v * k for name, v in by_cpu})
        by_cpu = sorted(acc['steps'].items(), key=lambda kv: -kv[1])
        rows.update({'. ' + name: v * k for name, v in by_cpu})
        rows['executor'] = (acc['main_s'] - sum(acc['callbacks'].values())) * k
        rows.update({f'{kind} threads': v * k for kind, v in sorted(acc['threads_s'].items())})
        table[node] = rows
    return table


def run_once(spec, in_process: bool, keep: Path | None = None, account: bool = False,
             observe: bool = True) -> dict:
    """Run ``spec`` once (in ``keep`` or a temporary directory); return its numbers."""
    if account:
        os.environ[cpu_account.ENV] = '1'          # inherited by every node process
    with tempfile.TemporaryDirectory(prefix='hvs_bench_loop_') as tmp:
        out = keep if keep is not None else Path(tmp) / 'run'
        observer = _Observer(out)
        if observe:
            observer.start()
        else:
            observer.stop.set()
        try:
            code = Orchestrator(spec, out, in_process=in_process, quiet=True).run()
        finally:
            observer.stop.set()
            if observer.is_alive():
                observer.join(timeout=10.0)
        metrics = json.loads((out / 'metrics.json').read_text())
        sim = metrics.get('sim_time_s') or 0.0
        rates = topic_rates(out / 'bag', sim) if sim > 0 else {}
        accounts = read_accounts(out / 'logs') if account and sim > 0 else {}
    os.environ.pop(cpu_account.ENV, None)
    tick = metrics.get('tick_to_command_latency_ms') or {}
    image = _stats(observer.latencies)
    return {'exit_code': code, 'sim_time_s': metrics.get('sim_time_s'),
            'wall_time_s': metrics.get('wall_time_s'),
            'real_time_factor': metrics.get('real_time_factor'),
            'latency_median_ms': tick.get('median'), 'latency_p95_ms': tick.get('p95'),
            'image_to_cmd_median_ms': image['median'], 'image_to_cmd_p95_ms': image['p95'],
            'image_to_cmd_samples': image['samples'], 'observer_error': observer.error,
            'status': metrics.get('status'), 'lockstep': metrics.get('lockstep'),
            'load_average': metrics.get('load_average'),
            'cpu_s_per_sim_s': metrics.get('cpu_s_per_sim_s') or {},
            'messages_per_sim_s': rates, 'messages_per_sim_s_total': sum(rates.values()),
            'cpu_ms_per_sim_s_by_step': account_table(accounts, sim) if accounts else {}}


def _print(result: dict) -> None:
    for k, v in result.items():
        if k == 'cpu_ms_per_sim_s_by_step':
            for node, rows in v.items():
                print(f'cpu ms per sim s, {node}:')
                for item, ms in rows.items():
                    if ms >= 0.05:
                        print(f'  {item:44s} {ms:8.2f}')
            continue
        if isinstance(v, dict):
            print(f'{k}:')
            for kk, vv in v.items():
                print(f'  {kk:30s} {vv:.3f}' if isinstance(vv, float) else f'  {kk:30s} {vv}')
        elif isinstance(v, float):
            print(f'{k:26s} {v:.3f}')
        else:
            print(f'{k:26s} {v}')


def main(argv=None) -> int:
    """Run the benchmark; print a table; ``--json FILE`` writes the numbers."""
    parser = argparse.ArgumentParser(prog='hvs-bench loop', description=__doc__.split('\n')[1])
    parser.add_argument('--experiment', default='s51_ibvs_eye_in_hand_short')
    parser.add_argument('--duration', type=float, default=None, help='override (sim s)')
    parser.add_argument('--in-process', action='store_true')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default=None,
                        help='override the clock mode')
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--runs', type=int, default=1, help='repeat; report the median RTF')
    parser.add_argument('--set', nargs='+', action='append', default=[], metavar='KEY=VALUE',
                        help='override a value of the experiment (as hvs-experiment --set)')
    parser.add_argument('--keep', type=Path, default=None,
                        help='keep the run directories under this directory')
    parser.add_argument('--sweep', action='store_true',
                        help='what hvs-sweep runs: no camera images, overlay or scene recorded')
    parser.add_argument('--observe', action='store_true',
                        help='measure the image -> command latency also in lockstep mode')
    parser.add_argument('--account', action='store_true',
                        help='CPU per callback and lockstep step of every node process')
    args = parser.parse_args(argv)
    try:
        overrides = parse_overrides([item for group in args.set for item in group])
        if args.sweep:
            overrides = run_overrides(overrides, keep_images=False)
        spec = load_experiment(resolve(args.experiment), overrides)
    except InvalidParameterError as exc:
        print(f'hvs-bench loop: {exc}', file=sys.stderr)
        return EXIT_INVALID
    if args.duration:
        spec.settings['duration'] = args.duration
    if args.mode:
        spec.settings['mode'] = args.mode
    if args.account and (args.in_process or spec.settings['processes'] == 'single'):
        # the account is written by each node process's runner; one process has none
        print('hvs-bench loop: --account needs a process per node or the shared layout; '
              'add --set experiment.processes=per_node (or shared)', file=sys.stderr)
        return EXIT_INVALID
    runs = []
    for i in range(max(1, args.runs)):
        keep = None if args.keep is None else args.keep / f'run{i}'
        try:   # the orchestrator validates the node parameters before it starts anything
            observe = args.observe or spec.settings['mode'] == 'realtime'
            runs.append(run_once(copy.deepcopy(spec), args.in_process, keep, args.account,
                                 observe))
        except InvalidParameterError as exc:
            print(f'hvs-bench loop: {exc}', file=sys.stderr)
            return EXIT_INVALID
        if args.runs > 1:
            print(f'run {i}: RTF {runs[-1]["real_time_factor"]}, load '
                  f'{runs[-1]["load_average"]}', flush=True)
    rtfs = [r['real_time_factor'] for r in runs if r['real_time_factor']]
    by_rtf = sorted(runs, key=lambda r: r['real_time_factor'] or 0.0)
    result = {'experiment': args.experiment, 'overrides': overrides,
              'processes': 'single' if args.in_process else spec.settings['processes'],
              'nodes': len(spec.nodes) + 1, 'mode': spec.settings['mode'], 'runs': len(runs),
              'real_time_factor_median': float(np.median(rtfs)) if rtfs else None,
              'real_time_factors': rtfs, **by_rtf[len(runs) // 2]}
    _print(result)
    if args.json:
        args.json.write_text(json.dumps({**result, 'all_runs': runs}, indent=1))
    codes = [r['exit_code'] for r in runs]
    return next((c for c in codes if c != EXIT_OK), EXIT_OK)


if __name__ == '__main__':
    sys.exit(main())
