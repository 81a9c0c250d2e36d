"""
The clock master's contract: its parameters and its start-up, shared by every node that owns time.

A clock master (:mod:`humanoid_vs_ros.nodes.clock` without a simulator, or the MuJoCo sim bridge)
declares :data:`CLOCK_SPECS` (the orchestrator fills ``participants``, ``wait_for``,
``lockstep_mode``, ``tick_period``, ``ack_timeout``, ``t_end`` and the ``lockstep_schedule``
table of :mod:`humanoid_vs_ros.lockstep.barrier`), owns a :class:`ClockMaster`, and ticks once
every participant has announced itself ready (``/lockstep/ready``), every participant and
``wait_for`` node subscribes to ``/clock``, its own writers have matched their readers and
``settle_time`` wall seconds of quiet discovery have passed. Decision: it never starts without
them (that would lose determinism); every ``start_timeout`` it logs what is missing.
"""

from typing import Callable

from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.lockstep.barrier import lockstep_param, LockstepClock, SCHEDULE_PARAM
from humanoid_vs_ros.lockstep.barrier import schedule_table, unmatched_publishers
from rclpy.clock import Clock, ClockType

#: Shortest wall time between every awaited node on /clock and the first tick (s).
SETTLE_TIME = 0.5

CLOCK_SPECS = (
    ParamSpec('lockstep_mode', 'str', "clock mode: lockstep (wait for every due participant's "
              'ack) | realtime (wall-paced)', choices=('lockstep', 'realtime'),
              default='lockstep'),
    ParamSpec('tick_period', 'float', 'simulation time between ticks', 's', low=0.0, high=1.0,
              low_open=True, default=0.01),
    ParamSpec('participants', 'str_list', 'node names whose ack is awaited at their instants '
              '(set by hvs-experiment)', default=[]),
    ParamSpec('wait_for', 'str_list', 'extra nodes that must subscribe to /clock before the '
              'first tick', default=[]),
    ParamSpec('ack_timeout', 'float', 'lockstep: wall time between two log lines (and /clock '
              're-sends) while an instant waits for its acks; never skipped', 's', low=0.0,
              high=60.0, low_open=True, default=1.0),
    ParamSpec('start_timeout', 'float', 'wall time between two log lines while the first tick '
              'waits for the participants', 's', low=0.0, high=600.0, low_open=True,
              default=60.0),
    ParamSpec('t_end', 'float', 'last tick time; 0 = run until stopped', 's', low=0.0, high=1e6,
              default=0.0),
)


class ClockMaster:
    """The :class:`LockstepClock` of a clock-master node and its start-up (module docstring)."""

    def __init__(self, node, p: dict, on_tick: Callable[[float], bool] | None = None,
                 after_tick: Callable[[float], None] | None = None,
                 settle_time: float = SETTLE_TIME, own=None,
                 pre_ready: Callable[[float], bool] | None = None,
                 prepare: Callable[[float], None] | None = None) -> None:
        """Create the clock on ``node`` from validated :data:`CLOCK_SPECS` values ``p``."""
        self._node = node
        self.p = p
        participants = [x for x in p['participants'] if x]
        self.clock = LockstepClock(
            node, p['tick_period'], on_tick or (lambda t: True),
            participants=participants, mode=p['lockstep_mode'],
            ack_timeout=p['ack_timeout'], t_end=p['t_end'] or None, after_tick=after_tick,
            schedules=schedule_table(lockstep_param(node, SCHEDULE_PARAM)), own=own,
            pre_ready=pre_ready, prepare=prepare)
        self._wait_for = [x for x in p['wait_for'] if x]
        self._settle_ns = int(max(SETTLE_TIME, settle_time) * 1e9)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_wait = self._last_log = self._steady.now().nanoseconds
        self._settled_at = None
        self._start_timer = node.create_timer(0.05, self._try_start, clock=self._steady)

    def missing(self) -> list[str]:
        """Return what keeps the first tick from starting (empty: nothing)."""
        out = [f'{n} not on /clock' for n in self.clock.missing_peers(self._wait_for)]
        if not out:
            out = [f'{n} not ready' for n in self.clock.not_ready()]
        if not out:
            # our own writers must have matched every reader (lockstep module doc)
            out = unmatched_publishers(self._node,
                                       self._wait_for + sorted(self.clock.participants))
        return out

    def _try_start(self) -> None:
        now = self._steady.now().nanoseconds
        missing = self.missing()
        if missing:
            self._settled_at = None
            if (now - self._last_log) * 1e-9 >= self.p['start_timeout']:
                self._last_log = now
                self._node.get_logger().warning(
                    f'first tick still waiting after {(now - self._t_wait) * 1e-9:.0f} s for '
                    f'{missing}')
            return
        # Discovery is asynchronous: give the other endpoints (e.g. the recorder's) time to
        # match as well before the first tick.
        if self._settled_at is None:
            self._settled_at = now
        if now - self._settled_at < self._settle_ns:
            return
        self._start_timer.cancel()
        self._node.get_logger().info(
            f'clock starts ({self.p["lockstep_mode"]}, {self.p["tick_period"]:g} s ticks, '
            f'participants {sorted(self.clock.participants)}, schedules '
            f'{ {k: v.spec() for k, v in sorted(self.clock.schedules.items())} })')
        self.clock.start()

    def stop(self) -> None:
        """Stop ticking (and the start-up timer)."""
        self._start_timer.cancel()
        self.clock.stop()
