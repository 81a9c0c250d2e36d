"""
``hvs-bench``: benchmarks of the hot paths (timings live here, never in tests).

Each sub-command is a module ``humanoid_vs_ros.tools.bench.<name>`` exposing ``main(argv) -> int``.
"""

import argparse
import importlib
import os
import sys

SUBCOMMANDS = {
    'wpg': 'walking pattern generator QP solvers',
    'sim': 'MuJoCo physics and rendering real-time factors',
    'vision': 'feature tracking, re-initialisation and obstacle detection per frame',
    'loop': 'full closed loop: real-time factor and image -> /cmd_vel latency',
}
#: sub-commands that measure one core
SINGLE_THREAD = ('vision',)


def main(argv=None) -> int:
    """Dispatch ``hvs-bench NAME [options]`` to ``humanoid_vs_ros.tools.bench.NAME.main``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog='hvs-bench', description=__doc__)
    parser.add_argument('name', choices=sorted(SUBCOMMANDS),
                        help='; '.join(f'{k}: {v}' for k, v in sorted(SUBCOMMANDS.items())))
    args, rest = parser.parse_known_args(argv[:1])
    if args.name in SINGLE_THREAD:
        # one core measured: BLAS threads set before numpy first loads (a no-op once loaded)
        for var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
            os.environ.setdefault(var, '1')
    try:
        module = importlib.import_module(f'humanoid_vs_ros.tools.bench.{args.name}')
    except ModuleNotFoundError as exc:
        if exc.name != f'humanoid_vs_ros.tools.bench.{args.name}':
            raise
        print(f'hvs-bench: benchmark {args.name!r} is not available in this build',
              file=sys.stderr)
        return 2
    return int(module.main(argv[1:]) or 0)


if __name__ == '__main__':
    sys.exit(main())
