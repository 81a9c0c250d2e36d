"""``hvs-figures BAG [BAG ...] [--out DIR]``: the paper's figures and the metrics of any bag(s)."""

import argparse
import json
from pathlib import Path
import sys

from humanoid_vs_ros.analysis.figures import comparison_figures, run_figures
from humanoid_vs_ros.analysis.metrics import compute_metrics
from humanoid_vs_ros.bags.reader import load_bag


def main(argv=None) -> int:
    """Run ``hvs-figures BAG [BAG ...] [--out DIR]``: figures and metrics from any bag(s)."""
    parser = argparse.ArgumentParser(prog='hvs-figures', description=main.__doc__)
    parser.add_argument('bags', nargs='+', type=Path, help='rosbag2 directories')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: beside the first bag)')
    args = parser.parse_args(argv)
    out = args.out or args.bags[0].parent
    runs = []
    for bag in args.bags:
        if not (bag / 'metadata.yaml').exists():
            print(f'hvs-figures: {bag} is not a rosbag2 directory (no metadata.yaml)',
                  file=sys.stderr)
            return 2
        rec = load_bag(bag)
        prefix = f'{bag.name}_' if len(args.bags) > 1 else ''
        for path in run_figures(rec, out, prefix=prefix):
            print(path)
        print(json.dumps({bag.name: compute_metrics(rec)}, indent=2))
        runs.append((bag.name, rec))
    if len(runs) > 1:
        for path in comparison_figures(runs, out):
            print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
