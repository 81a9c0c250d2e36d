"""
Where a node process's CPU goes: per callback and per lockstep step, for ``hvs-bench loop``.

With ``HVS_CPU_ACCOUNT=1`` in its environment (``hvs-bench loop --account`` sets it),
:func:`humanoid_vs_ros.ros.runner.run_node` wraps every subscription and timer callback of the
node in :meth:`CpuAccount.callbacks` and prints :meth:`CpuAccount.report` as one line
(:data:`PREFIX` + JSON) when the node stops. Measured with ``time.thread_time`` (the CPU of the
calling thread: it does not grow with other work on the machine) from the end of the node's
construction:

* ``callbacks``: CPU of each callback (``sub <topic>``, ``timer <function>``), inclusive;
* ``steps``: the lockstep steps inside them (``tick``, ``after_ack``, ``deliver``, ``ack``;
  the clock master's ``prepare``, ``publish_tick``, ``after_tick``; a node's own sections);
* ``main_s``: all of the main thread, so ``main_s`` minus the callbacks is the executor itself
  (waiting for, taking and deserializing messages);
* ``threads_s``: CPU of the other threads by kind (``dds`` the Fast DDS threads, ``render``
  Mesa's, ``other``);
* ``ticks``: the instants the node ran, ``sim_s`` the simulated time it saw (for per-frame and
  per-simulated-second figures).

Off (the default) every measuring call is a no-op.
"""

from contextlib import contextmanager
import json
import os
import threading
import time

#: environment variable that turns the account on
ENV = 'HVS_CPU_ACCOUNT'
#: start of the report line in a node's log
PREFIX = 'cpu account: '


def _threads_cpu() -> dict[int, tuple[str, float]]:
    """Return {tid: (name, CPU s)} of this process's threads (Linux /proc; empty elsewhere)."""
    out = {}
    tck = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100
    try:
        tids = os.listdir('/proc/self/task')
    except OSError:
        return out
    for tid in tids:
        try:
            with open(f'/proc/self/task/{tid}/stat', encoding='ascii', errors='replace') as f:
                st = f.read()
        except OSError:
            continue
        name = st[st.index('(') + 1:st.rindex(')')]
        fields = st[st.rindex(')') + 2:].split()
        out[int(tid)] = (name, (int(fields[11]) + int(fields[12])) / tck)
    return out


def _kind(name: str) -> str:
    if name.startswith('dds.'):
        return 'dds'
    if name.startswith(('llvmpipe', 'lp_')):
        return 'render'
    return 'other'


class CpuAccount:
    """CPU seconds per callback and per step of one process (module docstring)."""

    def __init__(self, enabled: bool) -> None:
        """Create an account; a disabled one measures nothing."""
        self.enabled = enabled
        self.callbacks: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.steps: dict[str, float] = {}
        self.ticks = 0
        self.sim_s = 0.0
        self._t0 = time.thread_time()
        self._main = threading.get_ident()
        self._threads0 = _threads_cpu() if enabled else {}

    def restart(self) -> None:
        """Forget everything measured so far (the node is built: start-up is not counted)."""
        self.__init__(self.enabled)

    @contextmanager
    def step(self, name: str):
        """Measure the CPU of the ``with`` block as step ``name`` (inclusive)."""
        if not self.enabled:
            yield
            return
        t0 = time.thread_time()
        try:
            yield
        finally:
            self.steps[name] = self.steps.get(name, 0.0) + time.thread_time() - t0

    def timed(self, name: str):
        """Return a decorator measuring a function as step ``name`` (off: the function itself)."""
        def decorate(fn):
            if not self.enabled:
                return fn

            def measured(*args, **kwargs):
                with self.step(name):
                    return fn(*args, **kwargs)
            return measured
        return decorate

    def wrap(self, name: str, fn):
        """Return ``fn`` measured as callback ``name``."""
        def measured(*args):
            t0 = time.thread_time()
            try:
                return fn(*args)
            finally:
                self.callbacks[name] = self.callbacks.get(name, 0.0) + time.thread_time() - t0
                self.calls[name] = self.calls.get(name, 0) + 1
        return measured

    def instrument(self, node) -> None:
        """Wrap every subscription and timer callback of ``node`` (no-op when disabled)."""
        if not self.enabled:
            return
        for sub in node.subscriptions:
            sub.callback = self.wrap(f'sub {sub.topic_name}', sub.callback)
        for timer in node.timers:
            fn = timer.callback
            label = getattr(getattr(fn, '__func__', fn), '__qualname__', repr(fn))
            timer.callback = self.wrap(f'timer {label}', fn)

    def tick(self, t: float) -> None:
        """Count one instant the node ran at simulated time ``t`` s."""
        if self.enabled:
            self.ticks += 1
            self.sim_s = max(self.sim_s, t)

    def report(self) -> dict:
        """Return what was measured (module docstring), seconds."""
        threads = {}
        for tid, (name, cpu) in _threads_cpu().items():
            if tid == threading.get_native_id():
                continue
            kind = _kind(name)
            threads[kind] = threads.get(kind, 0.0) + cpu - self._threads0.get(tid, (name, 0.0))[1]
        return {'main_s': time.thread_time() - self._t0, 'callbacks': self.callbacks,
                'calls': self.calls, 'steps': self.steps, 'threads_s': threads,
                'ticks': self.ticks, 'sim_s': self.sim_s}

    def line(self) -> str:
        """Return the report as one log line: :data:`PREFIX`, then JSON."""
        return PREFIX + json.dumps(self.report(), sort_keys=True)


#: this process's account (on when :data:`ENV` is set)
ACCOUNT = CpuAccount(os.environ.get(ENV, '') not in ('', '0'))
