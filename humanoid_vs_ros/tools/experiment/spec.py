"""
Experiment files: parse and validate ``config/experiments/<name>.yaml`` (ROS-free).

An experiment has three sections (``open_loop_walk.yaml`` documents the format):

* ``experiment``: run settings (:data:`EXPERIMENT_SPECS`: clock mode, tick, duration, limits,
  convergence, extra recorded topics);
* ``geometry`` (optional): the scene and the poses, stated once (:data:`GEOMETRY_SPECS`).
  Decision: each node entry of :data:`REGISTRY` that takes one of :data:`GEOMETRY_KEYS` receives
  it from here, and a node that states it again is an error (two copies could disagree);
* ``nodes``: one entry per ROS node (the key is its name): ``entry``, ``params``, ``required``,
  ``restart``, ``restart_delay``, ``remap``.

Node parameters are validated against the node module's ``SPECS`` by the orchestrator
(:func:`humanoid_vs_ros.tools.experiment.orchestrator.prepare`) before anything starts.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path

from humanoid_vs_ros.config import find_config, load_yaml, ParamSpec, validate_params
from humanoid_vs_ros.errors import InvalidParameterError

#: Geometry keys a node may take from the experiment's ``geometry`` section.
GEOMETRY_KEYS = ('scene', 'start_pose', 'goal_pose')
#: entry name -> (module, role, geometry keys it takes). Roles: :data:`ROLES`.
REGISTRY = {
    'clock': ('humanoid_vs_ros.nodes.clock', 'clock_master', ()),
    'sim_bridge': ('humanoid_vs_ros.nodes.sim_bridge', 'clock_master', GEOMETRY_KEYS),
    'walking_generator': ('humanoid_vs_ros.nodes.walking_generator', 'participant',
                          ('scene', 'start_pose')),
    'tracker': ('humanoid_vs_ros.nodes.tracker', 'participant', ()),
    'obstacle_detector': ('humanoid_vs_ros.nodes.obstacle_detector', 'participant', ()),
    'servo_controller': ('humanoid_vs_ros.nodes.servo_controller', 'participant', ()),
    'arbiter': ('humanoid_vs_ros.nodes.arbiter', 'participant', ()),
    'twist_source': ('humanoid_vs_ros.nodes.twist_source', 'participant', ()),
    'fault_injector': ('humanoid_vs_ros.nodes.fault_injector', 'participant', ()),
    'recorder': ('humanoid_vs_ros.nodes.recorder', 'recorder', ()),
}
ROLES = ('clock_master', 'participant', 'passive', 'recorder')

EXPERIMENT_SPECS = (
    ParamSpec('description', 'str', 'one-line description', default=''),
    ParamSpec('mode', 'str', 'clock mode', choices=('lockstep', 'realtime'), default='lockstep'),
    ParamSpec('tick_period', 'float', 'simulation tick', 's', low=0.0, high=1.0, low_open=True,
              default=0.01),
    ParamSpec('duration', 'float', 'simulation-time limit', 's', low=0.0, high=1e5,
              low_open=True, default=10.0),
    ParamSpec('wall_timeout', 'float', 'wall-time limit', 's', low=0.0, high=1e5, low_open=True,
              default=600.0),
    ParamSpec('ack_timeout', 'float', 'lockstep: wall time between two log lines of a wait '
              '(waits never give up)', 's', low=0.0, high=60.0, low_open=True, default=1.0),
    ParamSpec('timing', 'str', 'lockstep timing: multirate (each node at its own instants, '
              'trajectory chunks) | every_tick (every node at every tick, as one rate)',
              choices=('multirate', 'every_tick'), default='multirate'),
    ParamSpec('perception_latency', 'int', 'lockstep: camera frames between an image and the '
              'tick that uses its result (tracker, obstacle detector latency_frames, unless a '
              'node sets it)', '-', low=0, high=10, default=1),
    ParamSpec('stall_timeout', 'float', 'wall time without a new tick after which the run '
              'fails (status stalled)', 's', low=0.0, high=1e5, low_open=True, default=300.0),
    ParamSpec('convergence_ratio', 'float', 'convergence threshold on ||e||/||e0||', '-',
              low=0.0, high=1.0, low_open=True, default=0.02),
    ParamSpec('convergence_hold', 'float', 'time below the threshold to stop early, 0 = never',
              's', low=0.0, high=1e5, default=0.0),
    ParamSpec('record', 'str_list', 'extra "/topic:pkg/msg/Type" to record', default=[]),
)
GEOMETRY_SPECS = (
    ParamSpec('scene', 'str', 'scene name in config/scenes (or a YAML path)'),
    ParamSpec('start_pose', 'float_list', 'initial base pose x, y, yaw in the world',
              'm, m, rad', low=-100.0, high=100.0, length=3),
    ParamSpec('goal_pose', 'float_list', 'desired base pose x, y, yaw in the world',
              'm, m, rad', low=-100.0, high=100.0, length=3),
    ParamSpec('depth_hfov', 'float', 'depth camera horizontal field of view (figures)', 'rad',
              low=0.0, high=3.2, low_open=True),
)
#: geometry keys that are not parameters: ground-truth obstacle footprints for metrics/figures
GEOMETRY_DATA = ('obstacles',)


@dataclass
class NodeSpec:
    """One node of an experiment."""

    name: str
    module: str
    role: str
    params: dict = field(default_factory=dict)
    required: bool = True
    restart: int = 0
    #: wall seconds between a death and the restart (launch's ``respawn_delay``)
    restart_delay: float = 0.0
    remap: dict = field(default_factory=dict)

    def remap_args(self) -> list[str]:
        """Return the ``-r from:=to`` ROS arguments of the ``remap:`` mapping."""
        out = []
        for src, dst in self.remap.items():
            out += ['-r', f'{src}:={dst}']
        return out


@dataclass
class ExperimentSpec:
    """A parsed and validated experiment file."""

    name: str
    settings: dict
    nodes: list
    geometry: dict = field(default_factory=dict)


def experiments_dir() -> Path:
    """Return the directory of the packaged experiment files."""
    return find_config('experiments')


def resolve(name: str) -> Path:
    """Return the YAML path of experiment ``name`` (a name in config/experiments or a path)."""
    if name.endswith(('.yaml', '.yml')) or os.sep in name:
        return Path(name)
    return experiments_dir() / f'{name}.yaml'


def _geometry(path, data) -> dict:
    geometry = data.get('geometry') or {}
    if not isinstance(geometry, dict):
        raise InvalidParameterError(f'{path}: geometry must be a mapping')
    values = {k: v for k, v in geometry.items() if k not in GEOMETRY_DATA}
    out = validate_params(GEOMETRY_SPECS, values, 'geometry', require_all=False)
    obstacles = geometry.get('obstacles', [])
    if not isinstance(obstacles, list) or not all(
            isinstance(o, dict) and 'position' in o for o in obstacles):
        raise InvalidParameterError(f'{path}: geometry.obstacles must be a list of '
                                    '{name, position: [x, y], radius} mappings')
    if 'obstacles' in geometry:
        out['obstacles'] = obstacles
    return out


def _node(path, name: str, entry, geometry: dict) -> NodeSpec:
    entry = entry or {}
    if not isinstance(entry, dict):
        raise InvalidParameterError(f'{path}: node {name!r} must be a mapping')
    key = entry.get('entry', name)
    module, role, takes = REGISTRY.get(key, (entry.get('module'),
                                             entry.get('role', 'participant'), ()))
    module = entry.get('module', module)
    role = entry.get('role', role)
    if module is None:
        raise InvalidParameterError(
            f'node {name!r}: unknown entry {key!r}; known: {sorted(REGISTRY)} '
            f'(or give "module:" and "role:")')
    if role not in ROLES:
        raise InvalidParameterError(f'node {name!r}: role {role!r} not in {list(ROLES)}')
    remap = entry.get('remap') or {}
    if not isinstance(remap, dict) or not all(
            isinstance(k, str) and isinstance(v, str) and k and v and ':=' not in k + v
            for k, v in remap.items()):
        raise InvalidParameterError(f'node {name!r}: remap must map topic names to topic '
                                    f'names, got {remap!r}')
    restart, delay = entry.get('restart', 0), entry.get('restart_delay', 0.0)
    if isinstance(restart, bool) or not isinstance(restart, int) or restart < 0:
        raise InvalidParameterError(f'node {name!r}: restart must be an integer >= 0 '
                                    f'(restarts allowed), got {restart!r}')
    if (isinstance(delay, bool) or not isinstance(delay, (int, float))
            or not 0.0 <= delay <= 600.0):
        raise InvalidParameterError(f'node {name!r}: restart_delay must be in [0, 600] s '
                                    f'(wall time before a restart), got {delay!r}')
    params = dict(entry.get('params') or {})
    for k in takes:
        if k not in geometry:
            continue
        if k in params:
            raise InvalidParameterError(
                f'{path}: node {name!r} states {k!r}, which the geometry section gives every '
                f'node; remove it from nodes.{name}.params')
        params[k] = geometry[k]
    return NodeSpec(name=name, module=module, role=role, params=params,
                    required=bool(entry.get('required', True)), restart=restart,
                    restart_delay=float(delay), remap=dict(remap))


def load_experiment(path: Path) -> ExperimentSpec:
    """
    Parse (``yaml.safe_load``, data only) and validate an experiment file.

    Raises InvalidParameterError naming the experiment key or node parameter that is wrong.
    """
    data = load_yaml(path, 'experiment file') or {}
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), dict):
        raise InvalidParameterError(f'{path}: needs a "nodes" mapping (and optional '
                                    f'"experiment" settings and "geometry")')
    unknown = sorted(set(data) - {'experiment', 'geometry', 'nodes'})
    if unknown:
        raise InvalidParameterError(f'{path}: unknown section(s) {unknown}; known: '
                                    "['experiment', 'geometry', 'nodes']")
    settings = {s.name: s.default_value() for s in EXPERIMENT_SPECS}
    settings.update(data.get('experiment') or {})
    settings = validate_params(EXPERIMENT_SPECS, settings, 'experiment')
    geometry = _geometry(path, data)
    nodes = [_node(path, name, entry, geometry) for name, entry in data['nodes'].items()]
    masters = [n.name for n in nodes if n.role == 'clock_master']
    if len(masters) != 1:
        raise InvalidParameterError(f'{path}: exactly one clock master (clock or sim_bridge) is '
                                    f'needed, got {masters}')
    if any(n.role == 'recorder' for n in nodes):
        raise InvalidParameterError(f'{path}: the recorder is added by hvs-experiment itself')
    return ExperimentSpec(name=Path(path).stem, settings=settings, nodes=nodes,
                          geometry=geometry)


def list_experiments() -> list[tuple[str, str]]:
    """Return (name, description) of every packaged experiment."""
    out = []
    for path in sorted(experiments_dir().glob('*.yaml')):
        try:
            desc = ((load_yaml(path) or {}).get('experiment') or {}).get('description', '')
        except InvalidParameterError:
            desc = '(invalid YAML)'
        out.append((path.stem, desc))
    return out
