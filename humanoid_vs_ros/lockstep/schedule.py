"""
When each lockstep participant is due, on the clock master's tick grid (no ROS import).

:func:`frames_until` counts the frames of a rate (frame n at the first tick at or after
``phase + n / rate``); :class:`RateSchedule` (a sensor of the sim bridge) and
:class:`TickSchedule` (a participant: its rates, or every tick) use it, so a camera's frames and
the ticks of the nodes that process them are the same instants. :func:`parse_schedule` reads the
text form of the ``lockstep_schedule`` parameter (``*``, or ``rate[@phase],...``).

The experiment's schedule (``hvs-experiment``, before the graph starts): each participant
declares when it must run in its ``tick_on`` parameter
(:func:`humanoid_vs_ros.lockstep.ticker.tick_specs`); ``auto`` is its node module's
``default_tick_on(params)`` (the walking generator: its re-plan rate; the tracker and the
obstacle detector: their camera's frames; the servo controller and the arbiter: with their
upstream nodes). :func:`resolve_schedules` turns the items into rates on the clock master's tick
grid, the text form of :func:`parse_schedule`:

* ``*`` every tick; ``<Hz>[@<phase s>]`` a rate;
* ``camera:<front|depth|fixed>`` the clock master's frame rate of that camera (none without it);
* ``node:<name>`` every instant of that participant (ignored if it is not in the experiment).

Decisions: a participant with no instant left (e.g. only absent nodes) is due at every tick; the
``command_source`` of a node (the walking generator's arbiter) is also due at every instant of
that node, so the command of a re-plan is computed at the re-plan instant.
"""

import math

from humanoid_vs_ros.errors import InvalidParameterError


def frames_until(t_ns: int, rate: float, phase_ns: int = 0) -> int:
    """
    Return how many frames of ``rate`` Hz (frame n at ``phase + n / rate``) are due by ``t_ns``.

    Frame n counts from the first tick at or after its time (a 1e-6 frame tolerance absorbs
    the rounding of the tick grid); rate 0 has no frames.
    """
    if rate <= 0:
        return 0
    x = (t_ns - phase_ns) * rate * 1e-9 + 1e-6
    return int(math.floor(x)) + 1 if x >= 0 else 0


class RateSchedule:
    """
    A sensor rate on the tick grid: frame n is due at the first tick at or after n / rate.

    Decision: 12 Hz on 10 ms ticks alternates 8- and 9-tick gaps and averages exactly 12 Hz;
    rate 0 is never due. The same frames as :class:`TickSchedule` (:func:`frames_until`).
    """

    def __init__(self, rate: float) -> None:
        """Start at frame 0 (due at the first tick); ``rate`` in Hz, >= 0."""
        if not (math.isfinite(rate) and rate >= 0):
            raise InvalidParameterError(f'sensor rate must be finite and >= 0 Hz, got {rate}')
        self.rate = rate
        self.next_n = 0

    def due(self, t_ns: int) -> bool:
        """Return True if a frame is due at the tick ``t_ns`` (and count it)."""
        n = frames_until(t_ns, self.rate)
        if n > self.next_n:
            self.next_n = n
            return True
        return False


#: A schedule entry meaning "every tick of the master".
EVERY_TICK = '*'


class TickSchedule:
    """
    When one lockstep participant must run, on the clock master's tick grid (integer ns).

    ``rates`` are ``(rate_hz, phase_s)`` pairs: the participant is due at the tick of every
    frame of every rate (:func:`frames_until`: frame n of a rate at the first tick at or after
    ``phase + n / rate``), so two rates whose frames fall on one tick make one instant. ``every``
    (or no rate at all) makes it due at every tick. The clock master syncs only at the union of
    its participants' instants and waits, at each, only for those due (:mod:`.barrier`).
    """

    def __init__(self, period_ns: int, rates=(), every: bool = False,
                 start_ns: int = 0) -> None:
        """``period_ns`` the master's tick; ``rates`` [(Hz > 0, phase s >= 0)]; grid from start."""
        if period_ns <= 0:
            raise InvalidParameterError(f'tick period must be > 0 ns, got {period_ns}')
        clean = []
        for rate, phase in rates:
            if not (math.isfinite(rate) and rate > 0 and math.isfinite(phase) and phase >= 0):
                raise InvalidParameterError(
                    f'schedule rate {rate!r} Hz, phase {phase!r} s: need rate > 0, phase >= 0')
            clean.append((float(rate), int(round(phase * 1e9))))
        self.period_ns = int(period_ns)
        self.start_ns = int(start_ns)
        self.rates = tuple(clean)
        self.every = bool(every) or not clean

    def _on_grid(self, t_ns: int) -> bool:
        return t_ns >= self.start_ns and (t_ns - self.start_ns) % self.period_ns == 0

    def due(self, t_ns: int) -> bool:
        """Return True if the participant must run at the tick ``t_ns``."""
        if not self._on_grid(t_ns):
            return False
        if self.every:
            return True
        prev = t_ns - self.period_ns
        return any(frames_until(t_ns - self.start_ns, r, ph)
                   > frames_until(prev - self.start_ns, r, ph) for r, ph in self.rates)

    def next_due(self, t_ns: int) -> int:
        """Return the first instant strictly after ``t_ns`` at which it is due."""
        k = max(0, (t_ns - self.start_ns) // self.period_ns + 1)
        t = self.start_ns + k * self.period_ns
        while not self.due(t):  # at most one frame period of ticks
            t += self.period_ns
        return t

    def latest_due(self, t_ns: int) -> int | None:
        """Return the last instant at or before ``t_ns`` at which it is due (None: none)."""
        k = (t_ns - self.start_ns) // self.period_ns
        t = self.start_ns + k * self.period_ns
        while t >= self.start_ns:
            if self.due(t):
                return t
            t -= self.period_ns
        return None

    def spec(self) -> str:
        """Return the text form of :func:`parse_schedule` (the rates; the grid is the master's)."""
        if self.every:
            return EVERY_TICK
        return ','.join(f'{r:g}@{ph * 1e-9:g}' if ph else f'{r:g}' for r, ph in self.rates)


def parse_schedule(text: str, period_ns: int, start_ns: int = 0) -> TickSchedule:
    """
    Parse one schedule: ``*`` (every tick) or comma-separated ``rate[@phase]`` (Hz, s).

    Example: ``10,12`` is due at 10 Hz and at 12 Hz; ``12@0.05`` at 12 Hz from 0.05 s.
    Raises InvalidParameterError naming the bad item.
    """
    text = text.strip()
    if text in ('', EVERY_TICK):
        return TickSchedule(period_ns, every=True, start_ns=start_ns)
    rates = []
    for item in text.split(','):
        rate, _, phase = item.strip().partition('@')
        try:
            rates.append((float(rate), float(phase) if phase else 0.0))
        except ValueError:
            raise InvalidParameterError(f'schedule item {item!r}: expected rate[@phase] in '
                                        'Hz[@s] or *') from None
    return TickSchedule(period_ns, rates, start_ns=start_ns)


def parse_schedule_table(entries, period_ns: int, start_ns: int = 0) -> dict:
    """
    Parse ``['name=schedule', ...]`` (the ``lockstep_schedule`` parameter) into TickSchedules.

    Names are node names without the namespace slash; empty entries are skipped.
    """
    table = {}
    for entry in entries or ():
        if not entry:
            continue
        name, sep, text = entry.partition('=')
        if not sep or not name.strip():
            raise InvalidParameterError(f'lockstep_schedule entry {entry!r}: expected '
                                        'name=schedule')
        table[name.strip().lstrip('/')] = parse_schedule(text, period_ns, start_ns)
    return table


def _rate_item(item: str, node: str) -> str:
    rate, _, phase = item.partition('@')
    try:
        r, ph = float(rate), float(phase) if phase else 0.0
    except ValueError:
        raise InvalidParameterError(
            f'parameter {node}.tick_on item {item!r}: expected auto, *, <Hz>[@<s>], '
            'camera:<front|depth|fixed> or node:<name>') from None
    if not (r > 0 and ph >= 0):
        raise InvalidParameterError(f'parameter {node}.tick_on item {item!r}: the rate must be '
                                    '> 0 Hz and the phase >= 0 s')
    return f'{r:.12g}@{ph:.12g}' if ph else f'{r:.12g}'


def resolve_schedules(tick_on: dict[str, list[str]], camera_rates: dict[str, float],
                      command_sources: dict[str, str] | None = None) -> dict[str, str]:
    """
    Return ``{participant: schedule text}`` from ``{participant: tick_on items}``.

    ``camera_rates`` maps ``front``/``depth``/``fixed`` to the clock master's frame rates (Hz,
    0 = off); ``command_sources`` maps a participant to the participant whose commands it takes.
    Items are those of the module docstring (``auto`` already replaced). Raises
    InvalidParameterError naming a bad item.
    """
    own: dict[str, set] = {}
    every: dict[str, bool] = {}
    deps: dict[str, set] = {}
    for name, items in tick_on.items():
        own[name], every[name], deps[name] = set(), False, set()
        for item in items:
            item = str(item).strip()
            if item == EVERY_TICK:
                every[name] = True
            elif item.startswith('camera:'):
                key = item.split(':', 1)[1]
                if key not in ('front', 'depth', 'fixed'):
                    raise InvalidParameterError(f'parameter {name}.tick_on item {item!r}: '
                                                'camera must be front, depth or fixed')
                rate = float(camera_rates.get(key, 0.0))
                if rate > 0:
                    own[name].add(_rate_item(repr(rate), name))
            elif item.startswith('node:'):
                deps[name].add(item.split(':', 1)[1].lstrip('/'))
            else:
                own[name].add(_rate_item(item, name))
    for consumer, source in (command_sources or {}).items():
        if source in deps and consumer in deps:
            deps[source].add(consumer)
    # every instant of a dependency, transitively (a fixpoint over the union)
    changed = True
    while changed:
        changed = False
        for name in tick_on:
            for d in deps[name]:
                if d not in own:
                    continue
                if every[d] and not every[name]:
                    every[name] = changed = True
                if not own[d] <= own[name]:
                    own[name] |= own[d]
                    changed = True
    return {name: EVERY_TICK if every[name] or not own[name] else ','.join(sorted(
        own[name], key=lambda x: (float(x.split('@')[0]), x))) for name in tick_on}
