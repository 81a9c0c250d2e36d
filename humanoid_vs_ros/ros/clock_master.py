"""
The clock master's contract: its parameters and its start-up, shared by every node that owns time.

A clock master (:mod:`humanoid_vs_ros.nodes.clock` without a simulator, or the MuJoCo sim bridge)
declares :data:`CLOCK_SPECS` (the orchestrator fills ``participants``, ``wait_for``,
``lockstep_mode``, ``tick_period``, ``ack_timeout`` and ``t_end``), owns a :class:`ClockMaster`,
and ticks once every participant and ``wait_for`` node subscribes to ``/clock``, its own writers
have matched the awaited nodes' readers and ``settle_time`` wall seconds of quiet discovery have
passed (or after ``start_timeout``, logging what is missing).
"""

from typing import Callable

from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.ros.lockstep import LockstepClock, unmatched_publishers
from rclpy.clock import Clock, ClockType

#: Shortest wall time between every awaited node on /clock and the first tick (s).
SETTLE_TIME = 0.5

CLOCK_SPECS = (
    ParamSpec('lockstep_mode', 'str', "clock mode: lockstep (wait for every participant's ack) "
              '| realtime (wall-paced)', choices=('lockstep', 'realtime'), default='lockstep'),
    ParamSpec('tick_period', 'float', 'simulation time between ticks', 's', low=0.0, high=1.0,
              low_open=True, default=0.01),
    ParamSpec('participants', 'str_list', 'node names whose ack is awaited each tick (set by '
              'hvs-experiment)', default=[]),
    ParamSpec('wait_for', 'str_list', 'extra nodes that must subscribe to /clock before the '
              'first tick', default=[]),
    ParamSpec('ack_timeout', 'float', 'wall time after which a missing ack is logged and '
              'skipped', 's', low=0.0, high=60.0, low_open=True, default=1.0),
    ParamSpec('start_timeout', 'float', 'longest wall wait for the participants before starting '
              'anyway', 's', low=0.0, high=600.0, low_open=True, default=60.0),
    ParamSpec('t_end', 'float', 'last tick time; 0 = run until stopped', 's', low=0.0, high=1e6,
              default=0.0),
)


class ClockMaster:
    """The :class:`LockstepClock` of a clock-master node and its start-up (module docstring)."""

    def __init__(self, node, p: dict, on_tick: Callable[[float], bool] | None = None,
                 after_tick: Callable[[float], None] | None = None,
                 settle_time: float = SETTLE_TIME) -> None:
        """Create the clock on ``node`` from validated :data:`CLOCK_SPECS` values ``p``."""
        self._node = node
        self.p = p
        self.clock = LockstepClock(
            node, p['tick_period'], on_tick or (lambda t: True),
            participants=[x for x in p['participants'] if x], mode=p['lockstep_mode'],
            ack_timeout=p['ack_timeout'], t_end=p['t_end'] or None, after_tick=after_tick)
        self._wait_for = [x for x in p['wait_for'] if x]
        self._settle_ns = int(max(SETTLE_TIME, settle_time) * 1e9)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_wait = self._steady.now().nanoseconds
        self._settled_at = None
        self._start_timer = node.create_timer(0.05, self._try_start, clock=self._steady)

    def _try_start(self) -> None:
        missing = self.clock.missing_peers(self._wait_for)
        now = self._steady.now().nanoseconds
        waited = (now - self._t_wait) * 1e-9
        if missing and waited < self.p['start_timeout']:
            return
        # Discovery is asynchronous: give the other endpoints (e.g. the recorder's) time to
        # match as well before the first tick.
        if self._settled_at is None:
            self._settled_at = now
        if now - self._settled_at < self._settle_ns:
            return
        # and our own writers must have matched the awaited nodes' readers (lockstep module doc)
        unmatched = unmatched_publishers(self._node, self._wait_for) if not missing else []
        if unmatched and waited < self.p['start_timeout']:
            return
        log = self._node.get_logger()
        if unmatched:
            log.warning(f'starting with unmatched publishers {unmatched}')
        self._start_timer.cancel()
        if missing:
            log.warning(f'starting without {missing} after {waited:.1f} s')
        log.info(f'clock starts ({self.p["lockstep_mode"]}, {self.p["tick_period"]:g} s ticks, '
                 f'participants {sorted(self.clock.participants)})')
        self.clock.start()

    def stop(self) -> None:
        """Stop ticking (and the start-up timer)."""
        self._start_timer.cancel()
        self.clock.stop()
