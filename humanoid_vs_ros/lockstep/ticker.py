"""
What drives a node's ``on_tick(t)``: the one tick builder and the tick parameters of every node.

* ``tick_source: clock`` (simulation, lockstep or real time): a
  :class:`~humanoid_vs_ros.lockstep.barrier.LockstepParticipant`, due at the instants of its
  ``lockstep_schedule`` entry. It waits, per tick, for each ``upstream`` node's
  acknowledgement of that node's latest instant at or before the tick (the same tick when both
  are due) and for an input of the tick (``input_ready(t)``, e.g. :func:`image_ready`): in
  lockstep as long as it takes (logged every ``ready_timeout``), in real time at most
  ``ready_timeout`` wall seconds.
* ``tick_source: timer`` (a real robot, no ``/clock``): a steady wall timer of ``period``.

:func:`tick_specs` declares the tick parameters once for every node (per-node defaults only),
among them ``tick_on``: when the node must run, which ``hvs-experiment`` turns into the
schedule table (:mod:`humanoid_vs_ros.lockstep.schedule`).
"""

from typing import Callable, Sequence

from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.barrier import LockstepParticipant
import rclpy.clock


#: ``tick_on`` item: the node's own choice (its module's ``default_tick_on(params)``)
AUTO = 'auto'


def tick_specs(control_period: float | None = 0.0, ready_timeout: float = 0.5,
               image: bool = False) -> tuple[ParamSpec, ...]:
    """
    Return the tick parameters of a node, with its defaults.

    ``control_period`` None: the node has no such parameter (its period is its own, e.g. the
    walking generator's re-plan period). ``image``: add ``image_period`` (wait for the camera
    image of each tick) and ``latency_frames`` (the pipelined perception latency).
    """
    specs = [ParamSpec('tick_source', 'str', 'what drives the node: clock (sim, /clock ticks) | '
                       'timer (wall clock, real robot)', choices=('clock', 'timer'),
                       default='clock')]
    if control_period is not None:
        specs.append(ParamSpec('control_period', 'float', 'minimum time between two runs of '
                               'the node (0: every tick; timer mode needs > 0)', 's', low=0.0,
                               high=1.0, default=control_period))
    if image:
        specs.append(ParamSpec('image_period', 'float', 'camera period: > 0 makes each lockstep '
                               'tick wait for its image (stamped in sim time)', 's', low=0.0,
                               high=10.0, default=0.0))
        specs.append(ParamSpec('latency_frames', 'int', 'lockstep: the result of a frame is '
                               "published at the node's k-th next tick (0: in the same tick); "
                               'the node computes it while the simulation goes on', '-', low=0,
                               high=10, default=0))
    specs += [ParamSpec('tick_on', 'str_list', 'when the node runs in lockstep: auto (the '
                        "node's choice) | * (every tick) | rate[@phase] (Hz[@s]) | "
                        'camera:front|depth|fixed | node:<name> (with that node)',
                        default=[AUTO]),
              ParamSpec('upstream', 'str_list', 'nodes whose lockstep ack of their latest '
                        'instant at or before the tick is awaited first', default=[]),
              ParamSpec('ready_timeout', 'float', 'lockstep: wall time between two log lines '
                        '(at least 1 s) while a tick waits for its upstream acks and inputs; '
                        'realtime: the longest wait', 's', low=0.0, high=10.0, low_open=True,
                        default=ready_timeout)]
    return tuple(specs)


def check_tick_params(p: dict, node_name: str) -> None:
    """Raise InvalidParameterError if timer mode is asked for without a control period."""
    if p['tick_source'] == 'timer' and p.get('control_period', 1.0) <= 0:
        raise InvalidParameterError(f'parameter {node_name}.control_period must be > 0 s with '
                                    'tick_source timer; valid range: (0, 1] s')


def image_ready(last_image_stamp: Callable[[], float | None],
                image_period: float) -> Callable[[float], bool] | None:
    """
    Return the "image of tick t has arrived" predicate, or None when ``image_period`` <= 0.

    True once an image stamped after t - image_period has arrived; before the first image it does
    not wait. The camera's stamps must be simulation time (the sim bridge stamps them t_k), which
    makes lockstep runs independent of transport delays.
    """
    if image_period <= 0:
        return None

    def ready(t: float) -> bool:
        s = last_image_stamp()
        return s is None or s > t - image_period + 1e-6
    return ready


def make_ticker(node, on_tick: Callable[[float], None], tick_source: str, period: float,
                upstream: Sequence[str] = (), ready_timeout: float = 0.5,
                input_ready: Callable[[float], bool] | None = None,
                on_peer_ack: Callable[[str, int], None] | None = None,
                after_ack: Callable[[float], None] | None = None, deliver: Sequence = ()):
    """
    Return what drives ``on_tick(t)`` every ``period`` s (0 in clock mode: every due tick).

    Clock mode: a :class:`LockstepParticipant` whose tick t waits (module docstring) until every
    ``upstream`` node has acknowledged its latest instant <= t and ``input_ready(t)`` holds;
    ``after_ack(t)`` runs after the acknowledgement, ``deliver`` are the publishers whose
    messages every reader must have first (the outputs other nodes take at the same tick; see
    :mod:`humanoid_vs_ros.lockstep.barrier`). ``on_peer_ack(name, stamp_ns)`` sees every
    other participant's ack (clock mode). Timer mode: a steady wall timer; ``on_tick`` (then
    ``after_ack``) receives the node's clock time.
    """
    if tick_source == 'timer':
        steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)

        def fire() -> None:
            t = node.get_clock().now().nanoseconds * 1e-9
            on_tick(t)
            if after_ack is not None:
                after_ack(t)
        return node.create_timer(period, fire, clock=steady)
    names = [u for u in upstream if u]
    holder = []
    checks = []
    if input_ready is not None:
        checks.append(input_ready)
    if names:
        checks.append(lambda t: all(holder[0].upstream_acked(u, t) for u in names))

    def ready(t: float) -> bool:
        return all(c(t) for c in checks)

    participant = LockstepParticipant(node, on_tick, period=period,
                                      ready=ready if checks else None,
                                      ready_timeout=ready_timeout, on_peer_ack=on_peer_ack,
                                      after_ack=after_ack, deliver=deliver)
    holder.append(participant)
    return participant


def poke(ticker) -> None:
    """Re-check a waiting tick now (call from the input callbacks a ``ready`` depends on)."""
    fn = getattr(ticker, 'poke', None)
    if fn is not None:
        fn()
