"""
``hvs-sweep SPEC --out DIR [--workers N] [--backend local|ray] [--address ADDR]``: run a sweep.

SPEC is a sweep file (a name in ``config/sweeps`` or a path; ``config/sweeps/example.yaml``
documents the format). Every sample runs as an ordinary ``hvs-experiment`` run into
``DIR/runs/<id>``; a second call with the same SPEC and DIR reuses the finished runs and redoes
the others; the results are ``DIR/sweep.json``, ``DIR/sweep.md`` and ``DIR/figures/``.
Exit codes: 0 every run succeeded, 1 some did not, 2 invalid sweep, 3 a run's task failed (the
sweep stopped and cancelled the rest: run it again to redo them), 130 Ctrl-C.
"""

import argparse
from pathlib import Path
import sys

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment.spec import format_overrides
from humanoid_vs_ros.tools.sweep import runner
from humanoid_vs_ros.tools.sweep.spec import list_sweeps, load_sweep, resolve, with_runs


def main(argv=None) -> int:
    """Console script ``hvs-sweep``."""
    parser = argparse.ArgumentParser(prog='hvs-sweep', description=__doc__.split('\n')[1])
    parser.add_argument('spec', nargs='?', help='sweep name (config/sweeps) or path')
    parser.add_argument('--out', help='output directory (required; reused to resume)')
    parser.add_argument('--workers', type=int, default=None,
                        help='runs at a time (default 1 locally; with ray the cluster CPUs '
                             'divided by --cpus-per-run)')
    parser.add_argument('--backend', choices=('local', 'ray'), default='local')
    parser.add_argument('--address', default=None,
                        help='address of an existing Ray cluster (default: a local instance)')
    parser.add_argument('--cpus-per-run', type=float, default=1.0,
                        help='CPUs Ray reserves for one run (default 1)')
    parser.add_argument('--runs', type=int, default=None,
                        help="random samples to run (default: the file's runs); sample i is "
                             'the same whatever this is, so a larger value extends a sweep')
    parser.add_argument('--keep-images', action='store_true',
                        help='keep the display topics in the bags: camera images, overlay and '
                             '3-D scene (~95 %% of a bag; without them no overlay or scene is '
                             'drawn)')
    parser.add_argument('--check', action='store_true',
                        help='validate the sweep, list its samples and exit')
    parser.add_argument('--list', action='store_true', help='list the sweep files and exit')
    args = parser.parse_args(argv)
    if args.list:
        for name, desc in list_sweeps():
            print(f'{name:32s} {desc}')
        return 0
    if not args.spec:
        parser.error('SPEC is required (or --list)')
    if args.address and args.backend != 'ray':
        parser.error('--address needs --backend ray')
    try:
        spec = load_sweep(resolve(args.spec))
        if args.runs is not None:
            spec = with_runs(spec, args.runs)
        if args.check:
            runner.validate_samples(spec, args.keep_images)
            for s in spec.samples():
                print(s.sample_id, ' '.join(format_overrides(s.overrides)))
            print(f'{len(spec.samples())} samples, valid')
            return 0
        if not args.out:
            parser.error('--out DIR is required')
        workers = args.workers
        if workers is None:
            workers = 1 if args.backend == 'local' else _ray_workers(args)
        data = runner.run_sweep(spec, Path(args.out), workers=workers, backend=args.backend,
                                address=args.address, keep_images=args.keep_images,
                                cpus_per_run=args.cpus_per_run)
    except InvalidParameterError as exc:
        print(f'hvs-sweep: {exc}', file=sys.stderr)
        return 2
    except runner.SweepAborted as exc:
        print(f'hvs-sweep: {exc}', file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print('\nhvs-sweep: interrupted; run the same command again to resume',
              file=sys.stderr)
        return 130
    s = data['summary']
    lo, hi = s['wilson95'] or (float('nan'), float('nan'))
    print(f'hvs-sweep: {s["successes"]}/{s["n"]} runs succeeded ({100 * lo:.0f}-'
          f'{100 * hi:.0f} % Wilson 95 %); {Path(args.out) / "sweep.md"}')
    return 0 if s['successes'] == s['n'] else 1


def _ray_workers(args) -> int:
    """Return the cluster's CPUs divided by --cpus-per-run (at least 1)."""
    try:
        import ray
    except ImportError:
        raise InvalidParameterError('--backend ray needs Ray: install the optional extra '
                                    '"cluster" (pip install -e ".[cluster]")') from None
    if args.address:
        ray.init(address=args.address, log_to_driver=False)
        cpus = ray.cluster_resources().get('CPU', 1.0)
    else:
        import os
        cpus = os.cpu_count() or 1
    return max(1, int(cpus // args.cpus_per_run))


if __name__ == '__main__':
    sys.exit(main())
