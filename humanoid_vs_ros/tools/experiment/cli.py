"""
``hvs-experiment NAME [--out DIR] [--in-process] [--set KEY=VALUE ...] [--list]``: one run.

``--set`` overrides a value of the experiment file (KEY dotted, VALUE YAML; the grammar is in
:mod:`humanoid_vs_ros.tools.experiment.spec`), validated exactly like the file.
"""

import argparse
from pathlib import Path
import sys
import time

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_INVALID, EXIT_OK, Orchestrator
from humanoid_vs_ros.tools.experiment.spec import (list_experiments, load_experiment,
                                                   parse_overrides, resolve)


def main(argv=None) -> int:
    """Console script ``hvs-experiment`` (see :mod:`.orchestrator` for what a run does)."""
    parser = argparse.ArgumentParser(prog='hvs-experiment',
                                     description='run one experiment of the node graph')
    parser.add_argument('name', nargs='?', help='experiment name (config/experiments) or path')
    parser.add_argument('--out', help='output directory (default runs/<name>_<time>)')
    parser.add_argument('--in-process', action='store_true', help='one executor, one process')
    parser.add_argument('--set', nargs='+', action='append', default=[], metavar='KEY=VALUE',
                        help='override a value of the experiment (YAML value), e.g. '
                             'arbiter.tbg_duration=30 start_pose=[0.1,-0.2,0.1] '
                             'obstacles.tube.x=0.8 poster.image=photo.jpg')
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
        overrides = parse_overrides([item for group in args.set for item in group])
        spec = load_experiment(resolve(args.name), overrides)
        orch = Orchestrator(spec, out, in_process=args.in_process)
    except InvalidParameterError as exc:
        print(f'hvs-experiment: {exc}', file=sys.stderr)
        return EXIT_INVALID
    return orch.run()


if __name__ == '__main__':
    sys.exit(main())
