"""
Several nodes of an experiment in one process (``experiment.processes: shared``).

``python -m humanoid_vs_ros.tools.experiment.container NODES`` where ``NODES`` is a JSON list of
``[module, name, ros_args]``: each node is built as the node module's ``NODE(name=name,
cli_args=ros_args)`` and all of them spin in one executor
(:func:`humanoid_vs_ros.ros.runner.run_nodes`), like a ROS 2 component container. The nodes
are still separate rclpy nodes exchanging the same messages; between nodes of one process Fast
DDS delivers them in the process (no shared-memory transport, no listener-thread hand-off).
Exit codes as :func:`~humanoid_vs_ros.ros.runner.run_node`.
"""

import importlib
import json
import sys

from humanoid_vs_ros.ros.runner import EXIT_INVALID_PARAMETER, run_nodes


def _factory(module: str, name: str, args: list[str]):
    node_class = importlib.import_module(module).NODE
    return lambda: node_class(name=name, cli_args=args)


def main(argv=None) -> int:
    """Run the nodes of ``argv[1]`` (module docstring)."""
    argv = list(sys.argv if argv is None else argv)
    try:
        nodes = json.loads(argv[1])
        factories = [_factory(m, n, list(a)) for m, n, a in nodes]
    except (IndexError, ValueError, TypeError, ImportError, AttributeError) as exc:
        print(f'[FATAL] invalid parameter: container nodes {argv[1:]!r}: {exc}',
              file=sys.stderr, flush=True)
        return EXIT_INVALID_PARAMETER
    return run_nodes(factories, argv[:1])


if __name__ == '__main__':
    raise SystemExit(main())
