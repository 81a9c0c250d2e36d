"""``hvs-experiment NAME [--out DIR] [--in-process] [--list]``: run one experiment of the graph."""

import argparse
from pathlib import Path
import sys
import time

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_INVALID, EXIT_OK, Orchestrator
from humanoid_vs_ros.tools.experiment.spec import list_experiments, load_experiment, resolve


def main(argv=None) -> int:
    """Console script ``hvs-experiment`` (see :mod:`.orchestrator` for what a run does)."""
    parser = argparse.ArgumentParser(prog='hvs-experiment',
                                     description='run one experiment of the node graph')
    parser.add_argument('name', nargs='?', help='experiment name (config/experiments) or path')
    parser.add_argument('--out', help='output directory (default runs/<name>_<time>)')
    parser.add_argument('--in-process', action='store_true', help='one executor, one process')
    parser.add_argument('--list', action='store_true', help='list the experiments and exit')
    args = parser.parse_args(argv)
    if args.list:
        for name, desc in list_experiments():
            print(f'{name:24s} {desc}')
        return EXIT_OK
    if not args.name:
        parser.error('NAME is required (or --list)')
    out = Path(args.out or f'runs/{Path(args.name).stem}_{time.strftime("%Y%m%d_%H%M%S")}')
    try:
        spec = load_experiment(resolve(args.name))
        orch = Orchestrator(spec, out, in_process=args.in_process)
    except InvalidParameterError as exc:
        print(f'hvs-experiment: {exc}', file=sys.stderr)
        return EXIT_INVALID
    return orch.run()


if __name__ == '__main__':
    sys.exit(main())
