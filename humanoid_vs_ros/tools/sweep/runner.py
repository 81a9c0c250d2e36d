"""
Run the samples of a sweep: each an ordinary ``hvs-experiment`` run, N at a time, resumable.

Layout of the output directory ``DIR``: ``DIR/sweep.yaml`` (the sweep file as given),
``DIR/runs/<id>/`` (one experiment output each: ``bag``, ``metrics.json``, ``params``, ``logs``,
plus ``sample.json``, the run's overrides, ``hvs-experiment.log`` and ``done.json``, the exit code
and wall time, written last), then ``DIR/sweep.json``, ``DIR/sweep.md`` and ``DIR/figures/``
(:mod:`humanoid_vs_ros.tools.sweep.report`).

Decisions:

* a run is a subprocess ``python -m humanoid_vs_ros.tools.experiment BASE --out DIR/runs/<id>
  --set ...`` (its own ROS domain, reserved by the orchestrator); it dies with the sweep
  (``PR_SET_PDEATHSIG``), so a killed sweep leaves no run behind;
* resume: a run is reused when it has ``done.json``, was not killed (a run killed at its
  timeout, exit code < 0, is run again; a failed run is a result and is kept) and has the same
  key: a hash of its effective configuration (settings, geometry, the scene's values, every
  node's parameter file as ``hvs-experiment`` writes it), of the package version and of the
  code (:func:`code_digest`)
  (:func:`run_keys`). Any other run directory is removed and run again (a directory of another
  sweep's sample, other overrides, is an error, not overwritten); an interrupted run (exit 130)
  gets no ``done.json``;
* a run whose task fails (raises, or its Ray worker dies) stops the sweep: the runs in flight
  are cancelled (Ctrl-C locally, ``ray.cancel`` on Ray), the queued ones not started, and
  :class:`SweepAborted` names them; the report is written with what finished;
* display topics: unless ``keep_images``, every run gets ``experiment.record_images=false`` and
  ``experiment.record_scene=false`` (images are ~95 % of a bag; with no reader the tracker draws
  no overlay and no node builds the 3-D scene markers, so a run costs less CPU);
* processes: every run gets ``experiment.processes=single`` unless its sample sets it (every
  node in one process and one executor: the same bag as one process per node, for less CPU, and
  a run per core with ``workers`` = cores: docs/decisions.md);
* backends: ``local`` (a thread per worker, each waiting on its subprocess) and ``ray`` (each
  run a Ray task on a local Ray instance or the cluster at ``address``: the task runs the
  experiment in a temporary directory of its node and returns it as a gzipped tar that is
  unpacked into ``DIR/runs/<id>``; at most ``workers`` tasks in flight). No scheduler of our own:
  Ray places the tasks.
"""

from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
import hashlib
import io
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import threading
import time

from humanoid_vs_ros.analysis.sweep import judge
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment import spec as experiment_spec
from humanoid_vs_ros.tools.lifetime import die_with_parent
from humanoid_vs_ros.tools.sweep.report import DONE_FILE, LOG_FILE, RUNS, SAMPLE_FILE
from humanoid_vs_ros.tools.sweep.spec import SweepSpec

#: wall seconds a run may exceed its experiment's ``wall_timeout`` before it is killed
KILL_MARGIN_S = 300.0
EXIT_INTERRUPTED = 130
#: the runs in flight (their subprocesses start their own session: Ctrl-C reaches only the sweep,
#: which passes it on, so every run ends as an interrupted experiment)
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()


def run_overrides(overrides: dict, keep_images: bool) -> dict:
    """
    Return a run's overrides: the sample's, no display topics unless ``keep_images``, single.

    Every node runs in the run's one process (``experiment.processes: single``) unless the
    sample says otherwise: a run is the same bag either way, for less CPU (no message crosses a
    process), and two workers keep two cores busy.
    """
    out = dict(overrides)
    for key in ('experiment.record_images', 'experiment.record_scene'):
        if keep_images:
            out[key] = True
        else:
            out.setdefault(key, False)
    out.setdefault('experiment.processes', 'single')
    return out


class SweepAborted(RuntimeError):
    """A run's task failed: the sweep stopped and cancelled the rest (the message says which)."""


def validate_samples(spec: SweepSpec, keep_images: bool = False) -> None:
    """
    Validate every sample as its run would be (node parameters against the node specs).

    Uses the orchestrator's own :func:`~humanoid_vs_ros.tools.experiment.orchestrator.prepare`
    in a temporary directory; raises InvalidParameterError naming the sample and the key.
    """
    run_keys(spec, keep_images)


def code_digest(package: Path | None = None, config: Path | None = None) -> str:
    """
    Return a SHA-256 of the code and data a run executes: the package's modules and config/.

    ``package`` / ``config``: the directories (default: this package, the config locator's).
    Decision: the files themselves, not the version string (which does not change with every
    edit): a resumed sweep redoes its runs after any change of the code or of a config file.
    """
    from humanoid_vs_ros.config import find_config
    package = package or Path(__file__).resolve().parents[2]
    roots = [(Path(package), '*.py')]
    try:
        roots.append((Path(config) if config else find_config('.'), '*.yaml'))
    except FileNotFoundError:
        pass
    digest = hashlib.sha256()
    for root, pattern in roots:
        for path in sorted(root.rglob(pattern)):
            digest.update(str(path.relative_to(root)).encode('utf-8') + b'\0')
            digest.update(path.read_bytes() + b'\0')
    return digest.hexdigest()


def run_keys(spec: SweepSpec, keep_images: bool = False) -> dict[str, str]:
    """
    Validate every sample (:func:`validate_samples`) and return ``{sample id: run key}``.

    The key (16 hex digits of a SHA-256) covers what decides a run: the package version and
    :func:`code_digest`, the experiment's settings and geometry after the overrides, the
    scene's values and the text of every node's parameter file written by
    :func:`~humanoid_vs_ros.tools.experiment.orchestrator.prepare` (paths into the run's own
    directory written as ``<run>``). An edit of the experiment or scene file, or another
    version, or any edit of the code, changes it; where the sweep's output lives does not.
    """
    from humanoid_vs_ros import __version__
    from humanoid_vs_ros.sim import scene as scene_mod
    from humanoid_vs_ros.tools.experiment.orchestrator import prepare
    keys = {}
    code = code_digest()
    with tempfile.TemporaryDirectory(prefix='hvs-sweep-check-') as tmp:
        for s in spec.samples():
            run_dir = Path(tmp) / s.sample_id
            try:
                exp = experiment_spec.load_experiment(
                    spec.experiment_path, run_overrides(s.overrides, keep_images))
                prepare(exp, run_dir)
            except InvalidParameterError as exc:
                raise InvalidParameterError(f'sample {s.sample_id} ({s.axes}): {exc}') from None
            scene = exp.scene_params
            if scene is None and exp.geometry.get('scene'):
                scene = scene_mod.load_scene_params(exp.geometry['scene'])[0]
            material = {
                'version': __version__, 'code': code, 'settings': exp.settings, 'scene': scene,
                'geometry': {k: v for k, v in exp.geometry.items() if k != 'scene'},
                'params': {p.name: p.read_text(encoding='utf-8').replace(
                    str(run_dir.resolve()), '<run>').replace(str(run_dir), '<run>')
                    for p in sorted((run_dir / 'params').glob('*.yaml'))}}
            text = json.dumps(material, sort_keys=True, default=str)
            keys[s.sample_id] = hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]
    return keys


def experiment_command(experiment: Path, out: Path, overrides: dict) -> list[str]:
    """Return the command line of one run."""
    cmd = [sys.executable, '-m', 'humanoid_vs_ros.tools.experiment', str(experiment),
           '--out', str(out)]
    items = experiment_spec.format_overrides(overrides)
    return cmd + (['--set', *items] if items else [])


def run_sample(experiment: Path, out: Path, overrides: dict, timeout: float) -> dict:
    """
    Run one experiment into ``out`` (log in ``out/hvs-experiment.log``); return its result.

    ``{'exit_code', 'wall_time_s'}``; a run past ``timeout`` wall seconds is killed (exit code
    -9). Raises KeyboardInterrupt after stopping the run when interrupted.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    with open(out / LOG_FILE, 'wb') as log:
        proc = subprocess.Popen(experiment_command(experiment, out, overrides), stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=die_with_parent('hvs-sweep'),
                                start_new_session=True)
        with _LIVE_LOCK:
            _LIVE.add(proc)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
        except BaseException:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
            raise
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(proc)
    return {'exit_code': code, 'wall_time_s': round(time.monotonic() - wall0, 2)}


def run_packed(experiment_name: str, experiment_text: str, overrides: dict,
               timeout: float) -> tuple:
    """
    Run one experiment in a temporary directory; return (result, gzipped tar of its output).

    The Ray task body: the experiment travels as its file text (named as the base, so the run
    has the same name), so a cluster node needs only the installed package.
    """
    tmp = Path(tempfile.mkdtemp(prefix='hvs-sweep-'))
    try:
        exp = tmp / f'{experiment_name}.yaml'
        exp.write_text(experiment_text, encoding='utf-8')
        out = tmp / 'run'
        result = run_sample(exp, out, overrides, timeout)
        result['node'] = os.uname().nodename
        result['tmp_dir'] = str(out)
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode='w:gz') as tar:
            tar.add(out, arcname='.')
        return result, buf.getvalue()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def unpack(blob: bytes, dest: Path, old_dir: str | None = None) -> None:
    """Unpack a run's tar into ``dest``; text files naming ``old_dir`` get ``dest`` instead."""
    dest.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(blob), mode='r:gz') as tar:
        if hasattr(tarfile, 'data_filter'):
            tar.extractall(dest, filter='data')
        else:  # Python without extraction filters: our own task's archive
            tar.extractall(dest)  # noqa: S202
    if not old_dir:
        return
    for path in [*dest.glob('params/*.yaml'), dest / 'graph.json',
                 dest / experiment_spec.SCENE_FILE]:
        if path.is_file():
            text = path.read_text(encoding='utf-8')
            if old_dir in text:
                path.write_text(text.replace(old_dir, str(dest.resolve())), encoding='utf-8')


class Progress:
    """A one-line progress bar with ETA on a terminal (a line per run elsewhere)."""

    def __init__(self, total: int, reused: int, stream=None, width: int = 24) -> None:
        """``total`` runs of which ``reused`` were finished already."""
        self.total, self.reused, self.done, self.ok = total, reused, reused, 0
        self.stream = stream or sys.stderr
        self.width = width
        self.t0 = time.monotonic()
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()

    @staticmethod
    def _hms(s: float) -> str:
        s = int(round(s))
        return f'{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}'

    def line(self) -> str:
        """Return the bar text."""
        fresh = self.done - self.reused
        elapsed = time.monotonic() - self.t0
        left = self.total - self.done
        eta = self._hms(elapsed / fresh * left) if fresh else '?'
        n = int(self.width * self.done / self.total) if self.total else self.width
        return (f'[{"#" * n}{"." * (self.width - n)}] {self.done}/{self.total} runs '
                f'({self.reused} reused, {self.ok} ok) elapsed {self._hms(elapsed)} ETA {eta}')

    def say(self, text: str) -> None:
        """Print a message line above the bar."""
        self.stream.write(('\r\033[K' if self.tty else '') + text + '\n')
        self.draw()

    def draw(self) -> None:
        """Redraw the bar."""
        self.stream.write(('\r\033[K' + self.line()) if self.tty else self.line() + '\n')
        self.stream.flush()

    def step(self, ok: bool) -> None:
        """Count one finished run."""
        self.done += 1
        self.ok += bool(ok)


def _jsonable(x):
    return json.loads(json.dumps(x))


def _write_json(path: Path, data) -> None:
    tmp = path.with_suffix('.tmp')
    tmp.write_text(json.dumps(data, indent=1, default=str), encoding='utf-8')
    os.replace(tmp, path)


def plan(spec: SweepSpec, out: Path, keys: dict[str, str] | None = None,
         say=None) -> tuple[list, list]:
    """
    Return (samples to run, samples reused) for ``out``; clear run directories to redo.

    ``keys``: :func:`run_keys` of the samples (computed when None). A finished run is reused
    only if it was not killed and has the same key (module docstring); ``say(text)`` hears why
    a finished run is redone. Raises InvalidParameterError when ``out/runs/<id>`` holds a run
    of other overrides.
    """
    keys = run_keys(spec) if keys is None else keys
    todo, reused = [], []
    for s in spec.samples():
        d = out / RUNS / s.sample_id
        if not d.exists():
            todo.append(s)
            continue
        try:
            old = json.loads((d / SAMPLE_FILE).read_text(encoding='utf-8'))
        except (OSError, ValueError):
            old = None
        if old is not None and old.get('overrides') != _jsonable(s.overrides):
            raise InvalidParameterError(
                f'{d} holds a run with other overrides ({old.get("overrides")}, this sweep: '
                f'{_jsonable(s.overrides)}); use another --out')
        done = _read_done(d)
        if old is not None and done is not None and (d / 'metrics.json').is_file():
            why = ''
            if done.get('killed') or (done.get('exit_code') or 0) < 0:
                why = f'it was killed (exit code {done.get("exit_code")})'
            elif old.get('key') != keys[s.sample_id]:
                why = 'the configuration or the package version changed'
            if not why:
                reused.append(s)
                continue
            if say is not None:
                say(f'[hvs-sweep] {s.sample_id}: run again, {why}')
        shutil.rmtree(d)
        todo.append(s)
    return todo, reused


def _read_done(d: Path) -> dict | None:
    try:
        return json.loads((d / DONE_FILE).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None


def _finish(out: Path, s, result: dict, progress: Progress, criteria: dict) -> None:
    d = out / RUNS / s.sample_id
    if result['exit_code'] == EXIT_INTERRUPTED:
        raise KeyboardInterrupt
    result['killed'] = result['exit_code'] < 0     # by a signal: run again on resume
    _write_json(d / DONE_FILE, result)
    try:
        m = json.loads((d / 'metrics.json').read_text(encoding='utf-8'))
    except (OSError, ValueError):
        m = {}
    ok, why = judge(m or {'status': 'missing'}, criteria)
    progress.step(ok)
    err = m.get('final_position_error_m')
    progress.say(f'[hvs-sweep] {s.sample_id}: exit {result["exit_code"]}, final error '
                 f'{"-" if err is None else f"{err:.4f} m"}, {result["wall_time_s"]:.0f} s wall, '
                 + ('success' if ok else 'failed: ' + '; '.join(why))
                 + ('; killed: run again on resume' if result['killed'] else ''))


def _start(out: Path, s, overrides: dict, key: str) -> Path:
    d = out / RUNS / s.sample_id
    d.mkdir(parents=True, exist_ok=True)
    _write_json(d / SAMPLE_FILE, {'id': s.sample_id, 'overrides': _jsonable(s.overrides),
                                  'axes': _jsonable(s.axes), 'run_overrides': _jsonable(
                                      overrides), 'key': key})
    return d


def _aborted(failed, exc: BaseException, cancelled: list, queued: list) -> SweepAborted:
    """Return the SweepAborted of sample ``failed``'s task failure ``exc``."""
    first = (str(exc).strip().splitlines() or [''])[-1][:300]
    names = ', '.join(s.sample_id for s in cancelled) or 'none'
    return SweepAborted(
        f'run {failed.sample_id} failed in its task ({type(exc).__name__}: {first}); '
        f'cancelled the runs in flight ({names}) and did not start {len(queued)} queued; '
        'run the same command again to redo them')


def run_local(spec, out, todo, workers, keep_images, timeout, progress, keys) -> None:
    """Run ``todo`` with ``workers`` runs at a time on this machine."""
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {}
        queue = list(todo)
        try:
            while queue or futures:
                while queue and len(futures) < workers:
                    s = queue.pop(0)
                    ov = run_overrides(s.overrides, keep_images)
                    d = _start(out, s, ov, keys[s.sample_id])
                    futures[pool.submit(run_sample, spec.experiment_path, d, ov, timeout)] = s
                done, _ = wait(list(futures), return_when=FIRST_COMPLETED)
                for f in done:
                    s = futures.pop(f)
                    try:
                        result = f.result()
                    except Exception as exc:  # noqa: B902 - any failure of the task
                        cancelled = list(futures.values())
                        for g in futures:
                            g.cancel()
                        interrupt_runs()
                        raise _aborted(s, exc, cancelled, queue) from exc
                    _finish(out, s, result, progress, spec.criteria)
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            interrupt_runs()
            raise


def interrupt_runs() -> None:
    """Send SIGINT to every run in flight (each stops, writes its metrics and exits 130)."""
    with _LIVE_LOCK:
        procs = list(_LIVE)
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)


def run_ray(spec, out, todo, workers, keep_images, timeout, progress, keys, address=None,
            cpus_per_run: float = 1.0) -> None:
    """Run ``todo`` as Ray tasks (module docstring), at most ``workers`` in flight."""
    try:
        import ray
    except ImportError:
        raise InvalidParameterError(
            '--backend ray needs Ray: install the optional extra "cluster" '
            '(pip install -e ".[cluster]")') from None
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, int(round(workers * cpus_per_run))),
                     include_dashboard=False, log_to_driver=False)
    text = spec.experiment_path.read_text(encoding='utf-8')
    name = spec.experiment_path.stem
    task = ray.remote(num_cpus=cpus_per_run, max_retries=0)(run_packed)
    pending = {}
    queue = list(todo)
    try:
        while queue or pending:
            while queue and len(pending) < workers:
                s = queue.pop(0)
                ov = run_overrides(s.overrides, keep_images)
                _start(out, s, ov, keys[s.sample_id])
                pending[task.remote(name, text, ov, timeout)] = s
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                s = pending.pop(ref)
                try:
                    result, blob = ray.get(ref)
                except Exception as exc:  # noqa: B902 - RayTaskError, WorkerCrashedError, ...
                    cancelled = list(pending.values())
                    _cancel(ray, list(pending))
                    raise _aborted(s, exc, cancelled, queue) from exc
                unpack(blob, out / RUNS / s.sample_id, result.pop('tmp_dir', None))
                _finish(out, s, result, progress, spec.criteria)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


#: wall seconds the cancelled Ray tasks get to stop their runs (Ctrl-C) before they are killed
CANCEL_GRACE_S = 60.0


def _cancel(ray, refs: list) -> None:
    """
    Cancel Ray tasks: a KeyboardInterrupt first, then, after CANCEL_GRACE_S, kill the worker.

    The interrupt stops the run as Ctrl-C does, and its task removes its temporary directory.
    """
    if not refs:
        return
    for ref in refs:
        ray.cancel(ref, force=False)
    ray.wait(refs, num_returns=len(refs), timeout=CANCEL_GRACE_S)
    for ref in refs:
        ray.cancel(ref, force=True)


def run_sweep(spec: SweepSpec, out: Path, workers: int = 1, backend: str = 'local',
              address: str | None = None, keep_images: bool = False,
              cpus_per_run: float = 1.0, stream=None) -> dict:
    """
    Run (or resume) the sweep into ``out`` and write its results; return ``sweep.json``'s data.

    Raises InvalidParameterError before any run when a sample is invalid or ``out`` belongs to
    another sweep.
    """
    from humanoid_vs_ros.tools.sweep import report
    if backend not in ('local', 'ray'):
        raise InvalidParameterError(f'--backend {backend!r}: expected local or ray')
    if workers < 1:
        raise InvalidParameterError(f'--workers {workers}: expected at least 1')
    keys = run_keys(spec, keep_images)
    out = Path(out)
    (out / RUNS).mkdir(parents=True, exist_ok=True)
    redo = []
    todo, reused = plan(spec, out, keys, say=redo.append)
    shutil.copyfile(spec.path, out / 'sweep.yaml')
    base = experiment_spec.load_experiment(spec.experiment_path)
    timeout = float(base.settings['wall_timeout']) + KILL_MARGIN_S
    progress = Progress(len(todo) + len(reused), len(reused), stream)
    for line in redo:
        progress.say(line)
    progress.ok = sum(judge(report.read_json(out / RUNS / s.sample_id / 'metrics.json'),
                            spec.criteria)[0] for s in reused)
    progress.say(f'[hvs-sweep] {spec.name}: {len(todo) + len(reused)} runs of '
                 f'{spec.experiment} ({len(reused)} reused), {workers} at a time, {backend}')
    if todo:
        try:
            if backend == 'local':
                run_local(spec, out, todo, workers, keep_images, timeout, progress, keys)
            else:
                run_ray(spec, out, todo, workers, keep_images, timeout, progress, keys,
                        address, cpus_per_run)
        except SweepAborted:
            report.write_report(spec, out)
            raise
    if progress.tty:
        progress.stream.write('\n')
    return report.write_report(spec, out)
