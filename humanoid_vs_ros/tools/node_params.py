"""
``python -m humanoid_vs_ros.tools.node_params [--check]``: write ``config/<node>.yaml`` from specs.

Each node's parameters are declared once, by its module's ``SPECS``
(:class:`humanoid_vs_ros.config.ParamSpec`: type, range, unit, default). The node parameter files
of ``config/`` are generated from them (:func:`humanoid_vs_ros.config.params_yaml`), so they
never disagree with the code: edit the specs and run this. ``--check`` writes nothing and exits
1 when a file is out of date.
"""

import argparse
import importlib
from pathlib import Path
import sys

from humanoid_vs_ros.config import params_yaml
from humanoid_vs_ros.tools.experiment.spec import REGISTRY

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def node_files() -> dict[str, str]:
    """Return ``{file name: text}`` of every node parameter file of ``config/``."""
    out = {}
    for entry, (module_name, role, _) in REGISTRY.items():
        module = importlib.import_module(module_name)
        title = (module.__doc__ or entry).strip().splitlines()[0].rstrip('.')
        out[f'{entry}.yaml'] = params_yaml(entry, module.SPECS, f'{module_name}: {title}.',
                                           use_sim_time=role != 'clock_master')
    return out


def main(argv=None) -> int:
    """Write (or with ``--check`` compare) the node parameter files; return 0, or 1 if stale."""
    parser = argparse.ArgumentParser(prog='python -m humanoid_vs_ros.tools.node_params',
                                     description='write config/<node>.yaml from the specs')
    parser.add_argument('--check', action='store_true', help='compare only; exit 1 if stale')
    parser.add_argument('--config', type=Path, default=CONFIG, help='config directory')
    args = parser.parse_args(argv)
    stale = []
    for name, text in node_files().items():
        path = args.config / name
        if path.exists() and path.read_text(encoding='utf-8') == text:
            continue
        stale.append(name)
        if not args.check:
            path.write_text(text, encoding='utf-8')
    for name in stale:
        print(('stale: ' if args.check else 'wrote: ') + str(args.config / name))
    return 1 if args.check and stale else 0


if __name__ == '__main__':
    sys.exit(main())
