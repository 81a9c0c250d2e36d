"""
Sweep files (``config/sweeps/<name>.yaml``): parse, validate and sample (ROS-free).

``config/sweeps/example.yaml`` documents the format.

A sweep is a base experiment, overrides for every run (``set``), success criteria
(:data:`humanoid_vs_ros.analysis.sweep.SUCCESS_SPECS`) and axes. An axis is a dotted override key
(the grammar of :mod:`humanoid_vs_ros.tools.experiment.spec`) with either ``uniform: [low,
high]`` (numbers, or equal-length lists for per-component bounds) or ``values: [...]``.
Decisions:

* samples: ``runs`` random draws of the uniform axes times the grid of every ``values`` axis
  (the first values axis varies slowest); without a uniform axis ``runs`` must be 1 (a lockstep
  run is deterministic, so a repeat would only repeat it);
* random draw ``i`` uses ``numpy.random.default_rng([seed, i])`` in axis order, so sample ``i``
  is the same whatever ``runs`` is (a sweep can be extended), rounded to
  :data:`ROUND_DECIMALS` decimals (0.1 mm, 0.1 mrad) so that its overrides read back exactly;
* ``keep_out`` (optional): discs ``{keys: [KEY_X, KEY_Y], centre: [x, y], radius: r}`` of two
  uniform axes; a draw inside one is drawn again from the same generator (rejection sampling:
  uniform over the box minus the discs, still a function of ``[seed, i]`` alone), at most
  :data:`MAX_REDRAWS` times;
* sample ids: ``<i>`` (4 digits), with ``-<grid index>`` (2 digits) when there is a grid;
* every sample is validated like an experiment file with its overrides
  (:func:`humanoid_vs_ros.tools.experiment.spec.load_experiment`) before any run starts.
"""

from dataclasses import dataclass, field, replace
import itertools
from pathlib import Path

from humanoid_vs_ros.analysis.sweep import success_criteria
from humanoid_vs_ros.config import find_config, load_yaml
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment import spec as experiment_spec
import numpy as np

KEYS = ('experiment', 'description', 'runs', 'seed', 'set', 'success', 'axes', 'keep_out')
AXIS_KINDS = ('uniform', 'values')
ROUND_DECIMALS = 4
MAX_SAMPLES = 100000
MAX_REDRAWS = 1000


@dataclass(frozen=True)
class Axis:
    """One axis: override ``key``, ``kind`` (uniform | values) and its bounds or values."""

    key: str
    kind: str
    low: object = None
    high: object = None
    values: tuple = ()


@dataclass(frozen=True)
class Sample:
    """One run of a sweep: ``sample_id``, the run's overrides and the axis values among them."""

    sample_id: str
    overrides: dict
    axes: dict


@dataclass
class SweepSpec:
    """A parsed sweep file."""

    name: str
    path: Path
    experiment: str
    experiment_path: Path
    runs: int
    seed: int
    criteria: dict
    axes: list
    fixed: dict = field(default_factory=dict)
    description: str = ''
    keep_out: tuple = ()

    def values_axes(self) -> dict:
        """Return ``{key: [values]}`` of the ``values`` axes."""
        return {a.key: list(a.values) for a in self.axes if a.kind == 'values'}

    def samples(self) -> list:
        """Return every :class:`Sample` (module docstring: order, ids, draws)."""
        uniform = [a for a in self.axes if a.kind == 'uniform']
        grid = list(itertools.product(*[a.values for a in self.axes if a.kind == 'values']))
        grid_axes = [a for a in self.axes if a.kind == 'values']
        out = []
        for i in range(self.runs):
            rng = np.random.default_rng([self.seed, i])
            for _ in range(MAX_REDRAWS):
                drawn = {}
                for a in uniform:
                    lo, hi = np.asarray(a.low, float), np.asarray(a.high, float)
                    x = np.round(lo + (hi - lo) * rng.random(lo.shape), ROUND_DECIMALS)
                    drawn[a.key] = x.tolist() if lo.shape else float(x)
                if not any(np.hypot(drawn[kx] - c[0], drawn[ky] - c[1]) < r
                           for (kx, ky), c, r in self.keep_out):
                    break
            else:
                raise InvalidParameterError(f'{self.path}: draw {i}: {MAX_REDRAWS} draws all '
                                            f'fell in a keep_out disc')
            for g, combo in enumerate(grid):
                axes = dict(drawn)
                axes.update({a.key: v for a, v in zip(grid_axes, combo)})
                ordered = {a.key: axes[a.key] for a in self.axes}
                sid = f'{i:04d}' + (f'-{g:02d}' if grid_axes else '')
                out.append(Sample(sample_id=sid, overrides={**self.fixed, **ordered},
                                  axes=ordered))
        return out


def sweeps_dir() -> Path:
    """Return the directory of the packaged sweep files."""
    return find_config('sweeps')


def resolve(name: str) -> Path:
    """Return the path of sweep ``name`` (a name in config/sweeps or a path)."""
    if name.endswith(('.yaml', '.yml')) or '/' in name:
        return Path(name)
    return sweeps_dir() / f'{name}.yaml'


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)


def _axis(path, key, body) -> Axis:
    where = f'{path}: axis {key!r}'
    if not isinstance(body, dict) or len(body) != 1 or next(iter(body)) not in AXIS_KINDS:
        raise InvalidParameterError(
            f'{where}: expected exactly one of {{uniform: [low, high]}} or {{values: [...]}}, '
            f'got {body!r}')
    kind, spec = next(iter(body.items()))
    if kind == 'values':
        if not isinstance(spec, list) or not spec:
            raise InvalidParameterError(f'{where}: values must be a non-empty list, got '
                                        f'{spec!r}')
        if any(a == b for a, b in itertools.combinations(spec, 2)):
            raise InvalidParameterError(f'{where}: values repeat an entry: {spec!r}')
        return Axis(key=key, kind=kind, values=tuple(spec))
    if not isinstance(spec, list) or len(spec) != 2:
        raise InvalidParameterError(f'{where}: uniform must be [low, high], got {spec!r}')
    lo, hi = spec
    if _number(lo) and _number(hi):
        pairs = [(lo, hi)]
    elif (isinstance(lo, list) and isinstance(hi, list) and lo and len(lo) == len(hi)
          and all(_number(v) for v in lo + hi)):
        pairs = list(zip(lo, hi))
    else:
        raise InvalidParameterError(
            f'{where}: uniform bounds must be two numbers or two equal-length lists of '
            f'numbers (per-component bounds), got {spec!r}')
    bad = [i for i, (a, b) in enumerate(pairs) if a > b]
    if bad:
        raise InvalidParameterError(f'{where}: uniform low > high at component(s) {bad}: '
                                    f'{spec!r}')
    return Axis(key=key, kind=kind, low=lo, high=hi)


def _keep_out(path, data, axes) -> tuple:
    """Return the validated keep_out discs ((key_x, key_y), (x, y), r) (module doc)."""
    scalar = {a.key for a in axes if a.kind == 'uniform' and _number(a.low)}
    if not isinstance(data, list):
        raise InvalidParameterError(f'{path}: keep_out must be a list of discs')
    out = []
    for k, d in enumerate(data):
        where = f'{path}: keep_out[{k}]'
        if not isinstance(d, dict) or set(d) != {'keys', 'centre', 'radius'}:
            raise InvalidParameterError(f'{where}: expected {{keys: [KEY_X, KEY_Y], centre: '
                                        f'[x, y], radius: r}}, got {d!r}')
        keys, centre, r = d['keys'], d['centre'], d['radius']
        if not (isinstance(keys, list) and len(keys) == 2 and all(x in scalar for x in keys)):
            raise InvalidParameterError(f'{where}: keys must name two scalar uniform axes of '
                                        f'{sorted(scalar)}, got {keys!r}')
        if not (isinstance(centre, list) and len(centre) == 2 and all(map(_number, centre))):
            raise InvalidParameterError(f'{where}: centre must be two numbers, got {centre!r}')
        if not (_number(r) and r > 0):
            raise InvalidParameterError(f'{where}: radius must be > 0, got {r!r}')
        out.append((tuple(keys), tuple(float(c) for c in centre), float(r)))
    return tuple(out)


def load_sweep(path) -> SweepSpec:
    """
    Parse a sweep file and validate it and every sample's overrides (ROS-free part).

    Raises InvalidParameterError naming the sweep key, the axis or the experiment key that is
    wrong; node parameters are checked against the node specs by
    :func:`humanoid_vs_ros.tools.sweep.runner.validate_samples`.
    """
    path = Path(path)
    data = load_yaml(path, 'sweep file')
    if not isinstance(data, dict):
        raise InvalidParameterError(f'{path}: a sweep file is a mapping with keys {list(KEYS)}')
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise InvalidParameterError(f'{path}: unknown key(s) {unknown}; known: {list(KEYS)}')
    exp = data.get('experiment')
    if not isinstance(exp, str) or not exp:
        raise InvalidParameterError(f'{path}: "experiment" must name the base experiment')
    exp_path = experiment_spec.resolve(exp)
    if not exp_path.is_file():
        names = [n for n, _ in experiment_spec.list_experiments()]
        raise InvalidParameterError(f'{path}: experiment {exp!r} not found; known: {names}')
    runs, seed = data.get('runs', 1), data.get('seed', 0)
    for name, v, lo in (('runs', runs, 1), ('seed', seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise InvalidParameterError(f'{path}: {name} must be an integer >= {lo}, got {v!r}')
    fixed = data.get('set') or {}
    axes_data = data.get('axes') or {}
    for name, v in (('set', fixed), ('axes', axes_data)):
        if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
            raise InvalidParameterError(f'{path}: {name} must map override keys to values')
    try:
        criteria = success_criteria(data.get('success'))
    except ValueError as exc:
        raise InvalidParameterError(f'{path}: {exc}') from None
    axes = [_axis(path, k, v) for k, v in axes_data.items()]
    both = sorted(set(fixed) & set(axes_data))
    if both:
        raise InvalidParameterError(f'{path}: key(s) {both} are both in "set" and "axes"')
    if runs > 1 and not any(a.kind == 'uniform' for a in axes):
        raise InvalidParameterError(
            f'{path}: runs = {runs} without a uniform axis would repeat identical (lockstep, '
            'deterministic) runs; use runs: 1 or add a uniform axis')
    spec = SweepSpec(name=path.stem, path=path, experiment=exp, experiment_path=exp_path,
                     runs=runs, seed=seed, criteria=criteria, axes=axes, fixed=dict(fixed),
                     description=str(data.get('description', '')),
                     keep_out=_keep_out(path, data.get('keep_out') or [], axes))
    n = runs * int(np.prod([len(a.values) for a in axes if a.kind == 'values'] or [1]))
    if n > MAX_SAMPLES:
        raise InvalidParameterError(f'{path}: {n} samples; at most {MAX_SAMPLES}')
    for a in axes:
        for label, bound in (('low', a.low), ('high', a.high)) if a.kind == 'uniform' else ():
            try:
                experiment_spec.load_experiment(exp_path, {**fixed, a.key: bound})
            except InvalidParameterError as exc:
                raise InvalidParameterError(f'{path}: axis {a.key!r}, uniform {label} bound '
                                            f'{bound!r}: {exc}') from None
    for s in spec.samples():
        try:
            experiment_spec.load_experiment(exp_path, s.overrides)
        except InvalidParameterError as exc:
            raise InvalidParameterError(
                f'{path}: sample {s.sample_id} ({s.axes}): {exc}') from None
    return spec


def with_runs(spec: SweepSpec, runs: int) -> SweepSpec:
    """Return ``spec`` with ``runs`` random samples (the first ``runs`` draws of its seed)."""
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise InvalidParameterError(f'runs must be an integer >= 1, got {runs!r}')
    if runs > 1 and not any(a.kind == 'uniform' for a in spec.axes):
        raise InvalidParameterError(f'runs = {runs} without a uniform axis would repeat '
                                    'identical (lockstep, deterministic) runs')
    return replace(spec, runs=runs)


def list_sweeps() -> list[tuple[str, str]]:
    """Return (name, description) of every packaged sweep."""
    out = []
    for p in sorted(sweeps_dir().glob('*.yaml')):
        try:
            desc = (load_yaml(p) or {}).get('description', '')
        except InvalidParameterError:
            desc = '(invalid YAML)'
        out.append((p.stem, desc))
    return out
