"""
The lockstep schedule of an experiment: when each participant is due (ROS-free).

Each participant declares when it must run in its ``tick_on`` parameter
(:func:`humanoid_vs_ros.ros.ticker.tick_specs`); ``auto`` is its node module's
``default_tick_on(params)`` (the walking generator: its re-plan rate; the tracker and the
obstacle detector: their camera's frames; the servo controller and the arbiter: with their
upstream nodes). :func:`resolve_schedules` turns the items into rates on the clock master's tick
grid, the text form of :func:`humanoid_vs_ros.ros.schedule.parse_schedule`:

* ``*`` every tick; ``<Hz>[@<phase s>]`` a rate;
* ``camera:<front|depth|fixed>`` the clock master's frame rate of that camera (none without it);
* ``node:<name>`` every instant of that participant (ignored if it is not in the experiment).

Decisions: a participant with no instant left (e.g. only absent nodes) is due at every tick; the
``command_source`` of a node (the walking generator's arbiter) is also due at every instant of
that node, so the command of a re-plan is computed at the re-plan instant.
"""

from humanoid_vs_ros.errors import InvalidParameterError

EVERY = '*'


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
            if item == EVERY:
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
    return {name: EVERY if every[name] or not own[name] else ','.join(sorted(
        own[name], key=lambda x: (float(x.split('@')[0]), x))) for name in tick_on}
