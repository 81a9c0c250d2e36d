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

Overrides (``hvs-experiment NAME --set KEY=VALUE``, sweeps): VALUE is YAML, KEY is dotted
(:func:`override_target` decides where it goes, in this order):

* ``experiment.<setting>``: a run setting (:data:`EXPERIMENT_SPECS`);
* ``geometry.<key>`` or the bare ``<key>`` for :data:`GEOMETRY_SPEC_KEYS` and ``obstacles``;
* ``<node>.<param>``: a parameter of a node of the experiment (its ``params``);
* scene-file values ``poster.<field>``, ``pattern.<field>``, ``fixed_camera.<field>``,
  ``obstacles.<name>.<field>`` and ``floor_texture``: the experiment's ``geometry.scene`` file with
  these values, written into the run's output directory as ``scene.yaml`` (the bridge and the
  walking generator load a scene by name or path); ``obstacles.<name>.x``/``y``/``size`` also move
  the ground-truth footprint of that name in ``geometry.obstacles``.

Decisions: overrides are applied to the file's data before it is validated, so an override is
checked exactly like the same value in the file (same error, naming key and range); a value
such as ``1e-3`` is a number (YAML 1.2; PyYAML's 1.1 would read a string).
"""

import copy
from dataclasses import dataclass, field
import os
from pathlib import Path
import re

from humanoid_vs_ros.bags.files import STORAGES
from humanoid_vs_ros.config import find_config, load_yaml, ParamSpec, validate_params
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import ROBOT_SPEC
from humanoid_vs_ros.sim import scene as scene_mod
import yaml

#: Geometry keys a node may take from the experiment's ``geometry`` section.
GEOMETRY_KEYS = ('robot', 'scene', 'start_pose', 'goal_pose')
#: entry name -> (module, role, geometry keys it takes). Roles: :data:`ROLES`.
REGISTRY = {
    'clock': ('humanoid_vs_ros.nodes.clock', 'clock_master', ()),
    'sim_bridge': ('humanoid_vs_ros.nodes.sim_bridge', 'clock_master', GEOMETRY_KEYS),
    'walking_generator': ('humanoid_vs_ros.nodes.walking_generator', 'participant',
                          ('robot', 'scene', 'start_pose', 'wpg_config')),
    'tracker': ('humanoid_vs_ros.nodes.tracker', 'participant', ()),
    'obstacle_detector': ('humanoid_vs_ros.nodes.obstacle_detector', 'participant', ()),
    'servo_controller': ('humanoid_vs_ros.nodes.servo_controller', 'participant', ()),
    'arbiter': ('humanoid_vs_ros.nodes.arbiter', 'participant', ('robot', 'wpg_config')),
    'twist_source': ('humanoid_vs_ros.nodes.twist_source', 'participant', ()),
    'fault_injector': ('humanoid_vs_ros.nodes.fault_injector', 'participant', ()),
    'recorder': ('humanoid_vs_ros.nodes.recorder', 'recorder', ()),
}
ROLES = ('clock_master', 'participant', 'passive', 'recorder')
#: node modules that keep a process of their own with ``processes: shared``: the clock master
#: renders, the others process images, each beside the rest on the other core
OWN_PROCESS_MODULES = ('humanoid_vs_ros.nodes.sim_bridge', 'humanoid_vs_ros.nodes.clock',
                       'humanoid_vs_ros.nodes.tracker', 'humanoid_vs_ros.nodes.obstacle_detector',
                       'humanoid_vs_ros.nodes.fault_injector')
#: the process of every other node with ``processes: shared``
SHARED_PROCESS = 'control'
#: ``processes`` values; ``single`` is what ``hvs-experiment --in-process`` runs
PROCESS_LAYOUTS = ('per_node', 'shared', 'single')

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
              'node sets it; 0: the zero-latency pipeline of the paper runs)', '-', low=0,
              high=10, default=0),
    ParamSpec('processes', 'str', 'per_node: every node in its own process | shared: the clock '
              'master and the image-processing nodes each in their own, all others in one '
              '(control) process | single: every node in the process of hvs-experiment, one '
              'executor (hvs-experiment --in-process; a node that raises ends the run, no '
              'restart)', choices=PROCESS_LAYOUTS, default='per_node'),
    ParamSpec('stall_timeout', 'float', 'wall time without a new tick after which the run '
              'fails (status stalled)', 's', low=0.0, high=1e5, low_open=True, default=300.0),
    ParamSpec('convergence_ratio', 'float', 'convergence threshold on ||e||/||e0||', '-',
              low=0.0, high=1.0, low_open=True, default=0.02),
    ParamSpec('convergence_hold', 'float', 'time below the threshold to stop early, 0 = never',
              's', low=0.0, high=1e5, default=0.0),
    ParamSpec('record', 'str_list', 'extra "/topic:pkg/msg/Type" to record', default=[]),
    ParamSpec('storage', 'str', 'rosbag2 storage of DIR/bag', choices=STORAGES, default='mcap'),
    ParamSpec('record_images', 'bool', 'record the camera images (about 95 % of a bag)',
              default=True),
    ParamSpec('record_scene', 'bool', 'record /vs/scene, the 3-D markers (drawn only while '
              'someone subscribes)', default=True),
)
GEOMETRY_SPECS = (
    ROBOT_SPEC,
    ParamSpec('scene', 'str', 'scene name in config/scenes (or a YAML path)'),
    ParamSpec('start_pose', 'float_list', 'initial base pose x, y, yaw in the world',
              'm, m, rad', low=-100.0, high=100.0, length=3),
    ParamSpec('goal_pose', 'float_list', 'desired base pose x, y, yaw in the world',
              'm, m, rad', low=-100.0, high=100.0, length=3),
    ParamSpec('depth_hfov', 'float', 'depth camera horizontal field of view (figures)', 'rad',
              low=0.0, high=3.2, low_open=True),
    ParamSpec('wpg_config', 'str', "the walker's model: the walking generator's parameter file, "
              "also the arbiter's walking limits (empty: config/wpg.yaml)"),
)
#: geometry keys that are not parameters: ground-truth obstacle footprints for metrics/figures
GEOMETRY_DATA = ('obstacles',)
GEOMETRY_SPEC_KEYS = tuple(s.name for s in GEOMETRY_SPECS)
#: top-level scene-file keys an override may set (nested ones below them: ``poster.seed``)
SCENE_SECTIONS = ('poster', 'pattern', 'fixed_camera', 'obstacles')
SCENE_VALUES = ('floor_texture',)
#: name of the derived scene file written into a run's output directory
SCENE_FILE = 'scene.yaml'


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
    """
    A parsed and validated experiment file.

    ``overrides``: the ``--set`` values applied (key -> value); ``scene_params``: the derived
    scene's ``ros__parameters`` when an override changed a scene-file value (written by
    :func:`write_scene` into the run's directory), else None.
    """

    name: str
    settings: dict
    nodes: list
    geometry: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)
    scene_params: dict | None = None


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


def load_experiment(path: Path, overrides: dict | None = None) -> ExperimentSpec:
    """
    Parse (``yaml.safe_load``, data only) and validate an experiment file.

    ``overrides``: dotted key -> value (module docstring), applied before validation.
    Raises InvalidParameterError naming the experiment key or node parameter that is wrong.
    """
    data = load_yaml(path, 'experiment file') or {}
    overrides = dict(overrides or {})
    scene_params = None
    if overrides:
        data, scene_params = apply_overrides(path, data, overrides)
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
                          geometry=geometry, overrides=overrides, scene_params=scene_params)


# --- overrides ----------------------------------------------------------------------------

class _Yaml12Loader(yaml.SafeLoader):
    """safe_load with YAML 1.2 floats: ``1e-3`` and ``-2E5`` are numbers."""


_Yaml12Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def parse_value(text: str):
    """Return the YAML value of an override's VALUE text (data only)."""
    try:
        return yaml.load(text, Loader=_Yaml12Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise InvalidParameterError(f'override value {text!r} is not valid YAML: {exc}') \
            from None


def parse_overrides(items) -> dict:
    """
    Return ``{key: value}`` of ``KEY=VALUE`` strings (VALUE is YAML; a later key wins).

    Raises InvalidParameterError on an item without ``=`` or with an empty or malformed key.
    """
    out = {}
    for item in items or ():
        key, sep, text = str(item).partition('=')
        key = key.strip()
        if not sep or not re.fullmatch(r'[A-Za-z_][\w-]*(\.[A-Za-z_][\w-]*)*', key):
            raise InvalidParameterError(
                f'override {item!r}: expected KEY=VALUE with a dotted KEY such as '
                f'arbiter.tbg_duration=30, start_pose=[0.1,-0.2,0.1] or obstacles.tube.x=0.8')
        out[key] = parse_value(text)
    return out


def format_overrides(overrides: dict) -> list[str]:
    """Return the ``KEY=VALUE`` texts of ``overrides`` (YAML flow values, as parse_overrides)."""
    out = []
    for k, v in overrides.items():
        text = yaml.safe_dump(v, default_flow_style=True, width=100000).strip()
        if text.endswith('\n...') or text.endswith(' ...') or text == '...':
            text = text[:-3].strip()
        out.append(f'{k}={text}')
    return out


def override_target(key: str, node_names) -> tuple:
    """
    Return where override ``key`` goes: ``(section, path)`` (module docstring, in order).

    ``section`` is ``'experiment'``, ``'geometry'``, ``'node'`` (path ``(node, param)``) or
    ``'scene'`` (path: the nested keys in the scene file). Raises InvalidParameterError naming
    the key and the grammar when it fits none.
    """
    parts = key.split('.')
    head = parts[0]
    if head == 'experiment' and len(parts) == 2:
        return 'experiment', (parts[1],)
    if head == 'geometry' and len(parts) == 2:
        return 'geometry', (parts[1],)
    if len(parts) == 1 and head in GEOMETRY_SPEC_KEYS + GEOMETRY_DATA:
        return 'geometry', (head,)
    if head in node_names and len(parts) == 2:
        return 'node', (head, parts[1])
    if len(parts) == 1 and head in SCENE_VALUES:
        return 'scene', (head,)
    if head in SCENE_SECTIONS and len(parts) == (3 if head == 'obstacles' else 2):
        return 'scene', tuple(parts)
    if head in REGISTRY and head not in node_names:
        raise InvalidParameterError(
            f'override {key!r}: node {head!r} is not in this experiment; its nodes: '
            f'{sorted(node_names)}')
    raise InvalidParameterError(
        f'override {key!r}: unknown key; use experiment.<setting>, geometry.<key> (or '
        f'{"/".join(GEOMETRY_SPEC_KEYS)}), <node>.<param> for a node of the experiment '
        f'({sorted(node_names)}), or a scene-file value: poster.<field>, pattern.<field>, '
        'fixed_camera.<field>, obstacles.<name>.<field>, floor_texture')


def apply_overrides(path, data, overrides: dict) -> tuple:
    """
    Return (experiment data with ``overrides`` applied, derived scene parameters or None).

    ``data`` (an experiment file's data) is not modified. Scene-file values are applied to the
    ``ros__parameters`` of the experiment's ``geometry.scene`` (after a ``scene`` override) and
    checked by building the scene (:func:`~humanoid_vs_ros.sim.scene.scene_from_dict`).
    """
    data = copy.deepcopy(data) if isinstance(data, dict) else {}
    nodes = data.get('nodes') if isinstance(data.get('nodes'), dict) else {}
    targets = {k: override_target(k, list(nodes)) for k in overrides}
    scene_keys = {}
    for key, value in overrides.items():
        section, where = targets[key]
        if section == 'experiment':
            sub = data.get('experiment')
            data['experiment'] = sub = dict(sub) if isinstance(sub, dict) else {}
            sub[where[0]] = copy.deepcopy(value)
        elif section == 'geometry':
            sub = data.get('geometry')
            data['geometry'] = sub = dict(sub) if isinstance(sub, dict) else {}
            sub[where[0]] = copy.deepcopy(value)
        elif section == 'node':
            entry = nodes.get(where[0])
            nodes[where[0]] = entry = dict(entry) if isinstance(entry, dict) else {}
            params = entry.get('params')
            entry['params'] = params = dict(params) if isinstance(params, dict) else {}
            params[where[1]] = copy.deepcopy(value)
        else:
            scene_keys[where] = value
    if not scene_keys:
        return data, None
    geometry = data.get('geometry') if isinstance(data.get('geometry'), dict) else {}
    base = geometry.get('scene')
    if not isinstance(base, str):
        raise InvalidParameterError(
            f'{path}: override(s) {[".".join(k) for k in scene_keys]} change the scene file, '
            'but the experiment has no geometry.scene')
    params, scene_file = scene_mod.load_scene_params(base)
    params = copy.deepcopy(params)
    for where, value in scene_keys.items():
        if where[0] == 'obstacles' and where[1] not in (params.get('obstacle_names') or []):
            raise InvalidParameterError(
                f'override {".".join(where)!r}: scene {base!r} has no obstacle {where[1]!r}; '
                f'its obstacles: {list(params.get("obstacle_names") or [])}')
        if where[-1] == 'image' and where[0] == 'poster' and isinstance(value, str) \
                and value and not os.path.isabs(value):
            value = os.path.abspath(value)  # a command-line path: relative to the cwd
        d = params
        for k in where[:-1]:
            sub = d.get(k)
            d[k] = sub = dict(sub) if isinstance(sub, dict) else {}
            d = sub
        d[where[-1]] = copy.deepcopy(value)
    scene = scene_mod.scene_from_dict(params, Path(scene_file).stem,
                                      base_dir=os.path.dirname(os.path.abspath(scene_file)))
    if scene.poster is not None and scene.poster.image:
        params['poster']['image'] = os.path.abspath(scene.poster.image)
    explicit = ('geometry', ('obstacles',)) in targets.values()
    if not explicit and isinstance(geometry.get('obstacles'), list):
        moved = {o.name: o for o in scene.obstacles}
        footprints = []
        for fp in geometry['obstacles']:
            o = moved.get(fp.get('name')) if isinstance(fp, dict) else None
            if o is not None:
                fp = dict(fp, position=[o.x, o.y])
                if o.shape == 'cylinder':
                    fp['radius'] = float(o.size[0])
            footprints.append(fp)
        data['geometry'] = dict(geometry, obstacles=footprints)
    return data, params


def write_scene(spec: ExperimentSpec, out: Path) -> None:
    """
    Write the derived scene of ``spec`` to ``out/scene.yaml`` and point the spec at it.

    No-op without a derived scene. The nodes that received ``geometry.scene`` get the path.
    """
    if spec.scene_params is None:
        return
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = str((out / SCENE_FILE).resolve())
    old = spec.geometry.get('scene')
    changed = {k: v for k, v in spec.overrides.items()
               if override_target(k, [n.name for n in spec.nodes])[0] == 'scene'}
    scene_mod.write_scene(spec.scene_params, path,
                          f'scene {old!r} with the overrides {changed} (written by '
                          f'hvs-experiment for experiment {spec.name!r})')
    spec.geometry['scene'] = path
    for n in spec.nodes:
        if n.params.get('scene') == old:
            n.params['scene'] = path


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
