"""
``hvs-bench loop``: real-time factor and tick -> command latency of a whole experiment.

Runs an experiment with :mod:`humanoid_vs_ros.experiment` (each node in its own process, or
``--in-process``) and reports the real-time factor (simulation time over wall time from the first
tick) and the latency from a ``/clock`` tick to the arbiter's ``/vs/camera_twist`` stamped with
that tick (median, p95), measured by the orchestrator's monitor. With the sim bridge and the
tracker in the graph (same-tick pipeline, ``upstream`` set), the bridge publishes the image of
tick t_k with /clock t_k, so this is the image -> command latency of issue 6.
"""

import argparse
import json
from pathlib import Path
import sys
import tempfile

from humanoid_vs_ros import experiment as hx


def main(argv=None) -> int:
    """Run the benchmark; print a table; ``--json FILE`` writes the numbers."""
    parser = argparse.ArgumentParser(prog='hvs-bench loop', description=__doc__.split('\n')[1])
    parser.add_argument('--experiment', default='open_loop_walk')
    parser.add_argument('--duration', type=float, default=None, help='override (sim s)')
    parser.add_argument('--in-process', action='store_true')
    parser.add_argument('--json', type=Path, default=None)
    args = parser.parse_args(argv)
    spec = hx.load_experiment(hx.resolve(args.experiment))
    if args.duration:
        spec.settings['duration'] = args.duration
    with tempfile.TemporaryDirectory(prefix='hvs_bench_loop_') as tmp:
        code = hx.Orchestrator(spec, Path(tmp) / 'run', in_process=args.in_process,
                               quiet=True).run()
        metrics = json.loads((Path(tmp) / 'run' / 'metrics.json').read_text())
    lat = metrics.get('tick_to_command_latency_ms') or {}
    result = {'experiment': args.experiment, 'in_process': args.in_process,
              'nodes': len(spec.nodes) + 1, 'mode': spec.settings['mode'],
              'sim_time_s': metrics.get('sim_time_s'),
              'real_time_factor': metrics.get('real_time_factor'),
              'latency_median_ms': lat.get('median'), 'latency_p95_ms': lat.get('p95'),
              'status': metrics.get('status')}
    for k, v in result.items():
        print(f'{k:20s} {v:.3f}' if isinstance(v, float) else f'{k:20s} {v}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0 if code == hx.EXIT_OK else code


if __name__ == '__main__':
    sys.exit(main())
