"""
Simulation time for the node graph: a multi-rate lockstep barrier and a real-time pacer.

Protocol (every message is a standard type, so any ROS tool can watch it):

1. Every participant node runs with ``use_sim_time`` and owns a :class:`LockstepParticipant`;
   its ``lockstep_schedule`` parameter (the table of :func:`~.ticker.parse_schedule_table`,
   filled by ``hvs-experiment``) says at which ticks each participant is due (its
   :class:`~.ticker.TickSchedule`: the walking generator at its re-plan instants, perception on
   camera frames, ...). A participant that is not in the table is due at every tick. Once its
   publishers have matched the awaited nodes (``lockstep_await``, the orchestrator sets
   ``['recorder']``: :func:`unmatched_publishers`) and its ``/clock`` and ack endpoints have
   matched the clock master, it announces itself on ``/lockstep/ready`` (std_msgs/Header,
   ``frame_id`` = its name, transient local).
2. The clock master (the sim bridge, or :mod:`humanoid_vs_ros.nodes.clock`) owns a
   :class:`LockstepClock`. It starts only when every participant is ready, and then ticks only at
   the instants where someone is due (the union of the schedules and its own instants, e.g.
   camera frames): ``/clock`` jumps over the others. For instant ``t``: ``pre_ready(t)`` (the
   bridge: joint targets cover the physics up to ``t``), ``prepare(t)`` (physics, rendering:
   nothing the participants read), then it waits for every acknowledgement due at the previous
   instant, then ``on_tick(t)`` (publishes what the participants of ``t`` read: the cameras),
   ``rosgraph_msgs/Clock`` with ``clock = t`` and ``after_tick(t)``. So the work of instant
   ``t`` overlaps the participants' work of the previous one.
3. A participant due at ``t`` runs its ``on_tick(t)`` on that ``/clock`` (after its ``ready(t)``
   predicate holds, e.g. "my upstream node acknowledged its latest instant <= t"), publishes its
   outputs, waits until every reader has received those that other participants take at the
   same tick (its ``deliver`` publishers, ``wait_for_all_acked``) and then acknowledges on
   ``/lockstep/ack`` (std_msgs/Header, ``stamp = t``, ``frame_id`` = its name); then
   ``after_ack(t)`` (a pipelined node computes there what it publishes at its next instant). A
   participant that is not due ignores the ``/clock``.
4. ``lockstep`` mode never gives up a wait: a participant or an input that is late gets one log
   line per ``ack_timeout`` (``ready_timeout`` for a participant) wall seconds, a
   ``/lockstep/events`` message (diagnostic_msgs/DiagnosticStatus, level WARN, ``values`` t,
   waiting_for, waited_s) and the master re-publishes the pending ``/clock`` (a restarted node
   gets it); ``hvs-experiment`` fails the run after its ``stall_timeout``. ``realtime`` mode
   paces the instants with the wall clock and waits for nothing; a participant gives up waiting
   for its inputs after ``ready_timeout`` (an ERROR event, counted ``gave_up``).

Decisions: the order in which two topics' messages reach a node is not the order in which they
were published (measured: 1072 of 20000 data messages taken after the acknowledgement published
after them, between two processes with the EventsExecutor; more within one process), so a
message is known to have arrived only when its writer says so: the bridge's cameras and a
participant's ``deliver`` outputs are awaited with ``wait_for_all_acked`` before the ``/clock``
or the acknowledgement that releases their readers, and messages with stamps (joint targets,
odometry) are matched by stamp. With the EventsExecutor (the package default, see
:func:`humanoid_vs_ros.ros.executors.executor_kind`) a delivered message's callback runs before
that of a message delivered later. With rclpy's SingleThreadedExecutor a participant's tick is
run from a guard condition triggered by the ``/clock`` callback, so messages already received are
processed first (it serves subscriptions before guards).
"""

import time
from typing import Callable, Iterable

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.lockstep.schedule import parse_schedule_table, TickSchedule
from humanoid_vs_ros.ros.conversions import clock_ns_cdr, clock_ns_from_cdr, header_from_cdr
from humanoid_vs_ros.ros.conversions import header_ns_cdr
from humanoid_vs_ros.ros.cpu_account import ACCOUNT
from humanoid_vs_ros.ros.executors import executor_kind
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_check_compatible, QoSCompatibility,
                       QoSProfile, ReliabilityPolicy)
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

CLOCK_TOPIC = '/clock'
ACK_TOPIC = '/lockstep/ack'
READY_TOPIC = '/lockstep/ready'
EVENTS_TOPIC = '/lockstep/events'
MODES = ('lockstep', 'realtime')
#: participant parameter: nodes whose subscriptions must be matched before the first tick
AWAIT_PARAM = 'lockstep_await'
#: participant parameter: the schedule table ``['@tick=<s>', '<node>=<schedule>', ...]``
SCHEDULE_PARAM = 'lockstep_schedule'
#: participant parameter: the clock master's mode (lockstep: never give up a wait)
MODE_PARAM = 'lockstep_mode'
#: the table entry giving the master's tick period (s); no node name starts with '@'
TICK_ENTRY = '@tick'
#: shortest wall time between two log lines of a participant's lockstep wait (a participant's
#: ``ready_timeout`` bounds its realtime waits, e.g. 0.05 s; a lockstep wait that long is normal
#: on a loaded machine and is not a stall)
LOCKSTEP_LOG_NS = 1_000_000_000
_INFRA_TOPICS = ('/rosout', '/parameter_events', ACK_TOPIC, EVENTS_TOPIC, READY_TOPIC)

#: QoS of /clock and /lockstep/ack: reliable, volatile, deep enough for bursts of acks.
LOCKSTEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: QoS of /lockstep/ready: one announcement per participant, kept for a late clock master
#: (the reader's history must hold one per participant: a keyless topic has one instance).
READY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _steady() -> Clock:
    return Clock(clock_type=ClockType.STEADY_TIME)


def _stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def schedule_table(entries) -> dict[str, TickSchedule]:
    """
    Return ``{node: TickSchedule}`` of a ``lockstep_schedule`` parameter (empty: no table).

    The entry ``@tick=<period s>`` gives the master's tick; the others ``node=schedule``.
    """
    entries = [e for e in (entries or []) if e]
    tick = [e for e in entries if e.startswith(TICK_ENTRY + '=')]
    if not tick:
        if entries:
            raise InvalidParameterError(f'{SCHEDULE_PARAM} {entries!r} has no '
                                        f'{TICK_ENTRY}=<tick period s> entry')
        return {}
    try:
        period_ns = int(round(float(tick[0].split('=', 1)[1]) * 1e9))
    except ValueError:
        raise InvalidParameterError(f'{SCHEDULE_PARAM}: bad {tick[0]!r}') from None
    return parse_schedule_table([e for e in entries if e not in tick], period_ns)


def format_schedule_table(period: float, schedules: dict[str, str]) -> list[str]:
    """Return the ``lockstep_schedule`` entries of a tick ``period`` (s) and ``{node: spec}``."""
    return [f'{TICK_ENTRY}={period!r}'] + [f'{k}={v}' for k, v in sorted(schedules.items())]


_DESCRIPTIONS = {
    AWAIT_PARAM: 'nodes whose subscriptions the publishers of this node must have matched '
                 'before its first lockstep tick [-]',
    SCHEDULE_PARAM: 'lockstep schedule table: @tick=<period s> and <node>=<rate[@phase],...|*> '
                    '(set by hvs-experiment) [-]',
    MODE_PARAM: "the clock master's mode: lockstep (waits never give up) | realtime [-]",
}


def lockstep_param(node, name: str):
    """Return the value of one of the lockstep parameters of :data:`_DESCRIPTIONS` (declared)."""
    if node.has_parameter(name):
        return node.get_parameter(name).value
    kind = Parameter.Type.STRING if name == MODE_PARAM else Parameter.Type.STRING_ARRAY
    return node.declare_parameter(name, kind,
                                  ParameterDescriptor(description=_DESCRIPTIONS[name])).value


class _Events:
    """Publisher of ``/lockstep/events`` and the counters of one lockstep endpoint."""

    def __init__(self, node) -> None:
        self._node = node
        self._pub = node.create_publisher(DiagnosticStatus, EVENTS_TOPIC, LOCKSTEP_QOS)
        self.stalls = 0
        self.gave_up = 0

    def report(self, t: float, waiting_for: str, waited_s: float, gave_up: bool) -> None:
        if gave_up:
            self.gave_up += 1
        else:
            self.stalls += 1
        what = 'gave up waiting' if gave_up else 'waiting'
        text = f'lockstep: {what} for {waiting_for} at t={t:.3f} s ({waited_s:.1f} s)'
        log = self._node.get_logger()
        (log.error if gave_up else log.warning)(text)
        self._pub.publish(DiagnosticStatus(
            level=DiagnosticStatus.ERROR if gave_up else DiagnosticStatus.WARN,
            name=self._node.get_name(), message=text,
            values=[KeyValue(key='t', value=f'{t:.9f}'),
                    KeyValue(key='waiting_for', value=waiting_for),
                    KeyValue(key='waited_s', value=f'{waited_s:.3f}'),
                    KeyValue(key='gave_up', value=str(gave_up).lower())]))


def unmatched_publishers(node, await_nodes: Iterable[str]) -> list[str]:
    """
    Return what keeps ``node``'s publishers from reaching ``await_nodes`` (empty: nothing).

    Items are ``'node <name> not on /clock'`` for an awaited node absent from ``node``'s graph
    view (a node is present once it subscribes to ``/clock`` or, the clock master, to the acks:
    lockstep endpoints are created after a node's data endpoints, and discovery announces them
    in order), and ``'<topic>: matched m of n'`` for a publisher of ``node`` that has matched
    fewer than the ``n`` QoS-compatible subscriptions its graph view shows on the topic, where
    one of them belongs to an awaited node. Infrastructure topics (rosout, parameter events,
    lockstep) are skipped.
    """
    wanted = {a.lstrip('/') for a in await_nodes if a}
    if not wanted:
        return []
    on_clock = {i.node_name for i in node.get_subscriptions_info_by_topic(CLOCK_TOPIC)}
    on_clock |= {i.node_name for i in node.get_subscriptions_info_by_topic(ACK_TOPIC)}
    out = [f'node {a} not on {CLOCK_TOPIC}' for a in sorted(wanted - on_clock)]
    me, ns = node.get_name(), node.get_namespace()
    for pub in list(node.publishers):
        topic = pub.topic_name
        if topic in _INFRA_TOPICS:
            continue
        subs = node.get_subscriptions_info_by_topic(topic)
        if not any(i.node_name in wanted for i in subs):
            continue
        mine = [i for i in node.get_publishers_info_by_topic(topic)
                if i.node_name == me and i.node_namespace == ns]
        if mine:
            qos = mine[0].qos_profile
            subs = [i for i in subs
                    if qos_check_compatible(qos, i.qos_profile)[0] != QoSCompatibility.ERROR]
        matched = pub.get_subscription_count()
        if matched < len(subs):
            out.append(f'{topic}: matched {matched} of {len(subs)}')
    return out


def tick_ns(k: int, period_ns: int, start_ns: int = 0) -> int:
    """Return the time in ns of tick ``k`` (integer arithmetic: no drift over long runs)."""
    return start_ns + k * period_ns


class LockstepClock:
    """
    Clock master: publishes ``/clock`` at the instants where someone is due (module docstring).

    ``prepare(t)`` (s, optional) is called before the previous instant's acknowledgements are
    awaited, once ``pre_ready(t)`` (optional) holds (call :meth:`poke` when it may have become
    true); ``on_tick(t)`` once they are in, right before ``/clock`` is published: it returns
    False to stop; ``after_tick(t)`` right after (its exceptions are logged). ``participants``
    are node names (no namespace slash); ``schedules`` maps some of them to their TickSchedule
    (the others are due at every tick); ``own`` (optional, anything with ``due``/``next_due``)
    adds the master's own instants. Without any schedule every tick is an instant.
    """

    def __init__(self, node, period: float, on_tick: Callable[[float], bool],
                 participants: Iterable[str] = (), mode: str = 'lockstep',
                 ack_timeout: float = 1.0, t_start: float = 0.0,
                 t_end: float | None = None,
                 after_tick: Callable[[float], None] | None = None,
                 schedules: dict | None = None, own=None,
                 pre_ready: Callable[[float], bool] | None = None,
                 prepare: Callable[[float], None] | None = None) -> None:
        """Create the publishers/subscription on ``node``; call :meth:`start` to begin."""
        if mode not in MODES:
            raise InvalidParameterError(f'lockstep mode {mode!r} not in {list(MODES)}')
        if not period > 0:
            raise InvalidParameterError(f'lockstep period must be > 0 s, got {period}')
        if not ack_timeout > 0:
            raise InvalidParameterError(f'ack_timeout must be > 0 s, got {ack_timeout}')
        self._node = node
        self._period_ns = int(round(period * 1e9))
        self._start_ns = int(round(t_start * 1e9))
        self._end_ns = None if t_end is None else int(round(t_end * 1e9))
        self._on_tick = on_tick
        self._after_tick = after_tick
        self._prepare = prepare
        self._pre_ready = pre_ready
        self.participants = frozenset(p.lstrip('/') for p in participants)
        self.schedules = {k.lstrip('/'): v for k, v in (schedules or {}).items()}
        self.own = own
        self.mode = mode
        self._ack_timeout_ns = int(ack_timeout * 1e9)
        self._pub = node.create_publisher(ClockMsg, CLOCK_TOPIC, LOCKSTEP_QOS)
        self._sub = node.create_subscription(Header, ACK_TOPIC, self._on_ack, LOCKSTEP_QOS,
                                             raw=True)
        self._ready_sub = node.create_subscription(Header, READY_TOPIC, self._on_ready,
                                                   READY_QOS)
        self.events = _Events(node)
        self.ready_nodes: set[str] = set()
        self._steady = _steady()
        self._current_ns: int | None = None
        self._next_ns: int | None = None
        self._prepared = False
        self._due: frozenset = frozenset()
        self._acked: set[str] = set()
        self._wait_since = 0
        self._last_log = 0
        self._busy = False
        self._running = False
        self._wall0_ns = 0
        self.ticks = 0
        self.late_acks = 0
        self.finished = False
        poll = period if mode == 'realtime' else ack_timeout
        self._timer = node.create_timer(poll, self._on_timer, clock=self._steady,
                                        autostart=False)

    # --- schedule -----------------------------------------------------------------------

    def due_at(self, t_ns: int) -> frozenset:
        """Return the participants due at the tick ``t_ns``."""
        return frozenset(p for p in self.participants
                         if p not in self.schedules or self.schedules[p].due(t_ns))

    def next_instant(self, t_ns: int | None) -> int:
        """Return the first instant after ``t_ns`` (None: the first one) where someone is due."""
        after = self._start_ns - 1 if t_ns is None else t_ns
        k = max(0, (after - self._start_ns) // self._period_ns + 1)
        every = self._start_ns + k * self._period_ns
        if (any(p not in self.schedules for p in self.participants)
                or (not self.participants and self.own is None)):
            return every
        cands = [self.schedules[p].next_due(after) for p in self.participants]
        if self.own is not None:
            cands.append(self.own.next_due(after))
        return max(every, min(cands))

    # --- state --------------------------------------------------------------------------

    @property
    def time(self) -> float | None:
        """Time of the current instant in seconds (None before start)."""
        return None if self._current_ns is None else self._current_ns * 1e-9

    @property
    def current_ns(self) -> int | None:
        """Time of the current instant in integer nanoseconds (None before start)."""
        return self._current_ns

    @property
    def pending_ns(self) -> int | None:
        """Return the instant being prepared (physics done or under way, not yet published)."""
        return self._next_ns

    @property
    def stalls(self) -> int:
        """Return how many waits longer than ``ack_timeout`` were logged."""
        return self.events.stalls

    def missing_peers(self, extra: Iterable[str] = ()) -> list[str]:
        """Return participants (and ``extra`` nodes) not yet subscribed to ``/clock``."""
        subs = {i.node_name for i in self._node.get_subscriptions_info_by_topic(CLOCK_TOPIC)}
        return sorted((set(self.participants) | set(extra)) - subs)

    def not_ready(self) -> list[str]:
        """Return the participants that have not announced themselves on /lockstep/ready."""
        return sorted(self.participants - self.ready_nodes)

    def all_acked(self) -> bool:
        """Return True once every participant due at the current instant has acknowledged."""
        return self._acked >= self._due

    def start(self) -> None:
        """Publish the first instant and start pacing."""
        self._running = True
        self._wall0_ns = self._steady.now().nanoseconds
        self._wait_since = self._wall0_ns
        self._timer.reset()
        self._advance()

    def stop(self) -> None:
        """Stop publishing ticks."""
        self._running = False
        self._timer.cancel()

    def poke(self) -> None:
        """Re-check a pending instant now (call when ``pre_ready`` may have become true)."""
        if self._running and self.mode == 'lockstep':
            self._advance()

    def _finish(self) -> None:
        self.finished = True
        self.stop()

    def _advance(self) -> None:
        """Run the instant state machine as far as it can go (module docstring, step 2)."""
        if self._busy:
            return
        self._busy = True
        try:
            self._advance_loop()
        finally:
            self._busy = False

    def _advance_loop(self) -> None:
        realtime = self.mode == 'realtime'
        while self._running:
            if self._next_ns is None:
                self._next_ns = self.next_instant(self._current_ns)
                self._prepared = False
                self._wait_since = self._steady.now().nanoseconds
            t_ns = self._next_ns
            if self._end_ns is not None and t_ns > self._end_ns:
                if realtime or self._acked >= self._due:  # the last instant is done
                    self._finish()
                self._prepared = True  # nothing to prepare: waits for the last acks only
                return
            if realtime and (self._steady.now().nanoseconds - self._wall0_ns
                             < t_ns - self._start_ns):
                return  # paced by the wall clock (the timer comes back)
            if not self._prepared:
                if not realtime and self._pre_ready is not None and not self._pre_ready(
                        t_ns * 1e-9):
                    return
                if self._prepare is not None:
                    with ACCOUNT.step('prepare'):
                        self._guarded(self._prepare, t_ns * 1e-9, 'prepare')
                self._prepared = True
            if not realtime and not self._acked >= self._due:
                return
            with ACCOUNT.step('publish_tick'):
                go_on = self._on_tick(t_ns * 1e-9) is not False
            if not go_on:
                self._finish()
                return
            self._publish(t_ns)

    def _publish(self, t_ns: int) -> None:
        t = t_ns * 1e-9
        if self.mode == 'realtime':
            self.late_acks += len(self._due - self._acked)
        self._current_ns = t_ns
        self._next_ns = None
        self._due = self.due_at(t_ns)
        self._acked = set()
        self._pub.publish(clock_ns_cdr(t_ns))
        self.ticks += 1
        ACCOUNT.tick(t)
        if self._after_tick is not None:
            with ACCOUNT.step('after_tick'):
                self._guarded(self._after_tick, t, 'after_tick')

    def _guarded(self, fn, t: float, what: str) -> None:
        try:
            fn(t)
        except Exception as exc:  # noqa: B902 - log and keep the graph alive
            self._node.get_logger().error(f'{what} at t={t:.3f} s raised {exc!r}')

    def acknowledge(self, name: str, stamp_ns: int) -> None:
        """Count ``name``'s acknowledgement of the instant ``stamp_ns`` (as one on the topic)."""
        name = name.lstrip('/')
        if name not in self.participants:
            return
        if stamp_ns != self._current_ns:
            self.late_acks += 1
            return
        self._acked.add(name)
        if self.mode == 'lockstep' and self._running and self._acked >= self._due:
            self._advance()

    def _on_ack(self, data: bytes) -> None:
        try:
            stamp_ns, name = header_from_cdr(data)
        except InvalidInputError as exc:
            self._node.get_logger().error(f'{ACK_TOPIC}: malformed ack ignored ({exc})')
            return
        self.acknowledge(name, stamp_ns)

    def _on_ready(self, msg: Header) -> None:
        self.ready_nodes.add(msg.frame_id.lstrip('/'))

    def waiting_for(self) -> str:
        """Describe what the pending instant waits for (empty: nothing)."""
        if self._next_ns is None or not self._running:
            return ''
        if not self._prepared:
            return 'pre-tick inputs (joint targets)'
        missing = sorted(self._due - self._acked)
        return f'acks of t={self.time:.3f} s from {missing}' if missing else ''

    def _on_timer(self) -> None:
        if not self._running:
            return
        if self.mode == 'realtime':
            self._advance()
            return
        self._advance()
        what = self.waiting_for()
        now = self._steady.now().nanoseconds
        if what and now - self._wait_since >= self._ack_timeout_ns \
                and now - self._last_log >= self._ack_timeout_ns:
            self._last_log = now
            t = (self._current_ns if self._prepared else self._next_ns) * 1e-9
            self.events.report(t, what, (now - self._wait_since) * 1e-9, gave_up=False)
            if self._prepared and self._current_ns is not None:
                # a restarted participant missed this /clock; the others ignore a repeat
                msg = ClockMsg()
                msg.clock = _stamp(self._current_ns)
                self._pub.publish(msg)


class LockstepParticipant:
    """
    Participant: runs ``on_tick(t)`` at each ``/clock`` instant where it is due, then acks it.

    Its schedule is its entry of the ``lockstep_schedule`` parameter (every instant without
    one). ``period`` > 0 decimates further: ``on_tick`` runs only when at least ``period`` s of
    sim time have passed since its last run (every due instant is still acknowledged).
    ``on_tick`` must not raise; if it does, the exception is logged, and the instant is still
    acknowledged so the graph goes on. ``after_ack(t)`` (optional) runs right after the ack.
    """

    def __init__(self, node, on_tick: Callable[[float], None], period: float = 0.0,
                 ready: Callable[[float], bool] | None = None,
                 ready_timeout: float = 0.5, defer: bool | None = None,
                 on_peer_ack: Callable[[str, int], None] | None = None,
                 after_ack: Callable[[float], None] | None = None,
                 deliver: Iterable = ()) -> None:
        """
        Subscribe to ``/clock`` (and to acks, for :meth:`peer_acked`) on ``node``.

        ``deliver``: publishers whose messages every reader must have before the ack (lockstep,
        module docstring; waited for as long as it takes, logged every ``ready_timeout``).

        ``on_peer_ack(name, stamp_ns)`` (optional) is called for every other node's ack, in
        arrival order (a node can latch what a peer published before acknowledging a tick).
        ``ready(t)`` (optional) must hold before the tick at ``t`` runs: in lockstep it is
        waited for as long as it takes (a log line and an event every ``ready_timeout`` wall
        seconds, also while the first tick waits for its matching), in realtime at most
        ``ready_timeout``.

        ``defer`` runs the tick from a guard condition (SingleThreadedExecutor, see the module
        docstring); None chooses it from :func:`humanoid_vs_ros.ros.executors.executor_kind`
        (the EventsExecutor serves callbacks in arrival order and has no guard conditions).
        """
        if defer is None:
            defer = executor_kind() == 'single'
        self._node = node
        self._on_tick = on_tick
        self._after_ack = after_ack
        self._deliver = list(deliver)
        self._period_ns = int(round(period * 1e9))
        self._ready = ready
        self._ready_timeout_ns = int(ready_timeout * 1e9)
        # lockstep: a wait is logged (a stall) once it lasts this long, then every as long
        self._log_ns = max(self._ready_timeout_ns, LOCKSTEP_LOG_NS)
        self.name = node.get_name()
        self._awaited_names = [a for a in (lockstep_param(node, AWAIT_PARAM) or []) if a]
        self.table = schedule_table(lockstep_param(node, SCHEDULE_PARAM))
        self.schedule = self.table.get(self.name)
        mode = lockstep_param(node, MODE_PARAM) or 'lockstep'
        if mode not in MODES:
            raise InvalidParameterError(f'parameter {self.name}.{MODE_PARAM} = {mode!r}; valid: '
                                        f'{list(MODES)}')
        self.mode = mode
        self._ack_pub = node.create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
        self._ready_pub = node.create_publisher(Header, READY_TOPIC, READY_QOS)
        self.events = _Events(node)
        # raw: the stamps are read straight from the CDR bytes (no message objects per tick)
        self._clock_sub = node.create_subscription(ClockMsg, CLOCK_TOPIC, self._on_clock,
                                                   LOCKSTEP_QOS, raw=True)
        # Peer acks are only needed by a ready() predicate (peer_acked); without one, skip the
        # subscription: with n participants it would cost n deliveries per tick per node.
        self._peer_sub = None
        self._on_peer_ack_cb = on_peer_ack
        if ready is not None or on_peer_ack is not None:
            self._peer_sub = node.create_subscription(Header, ACK_TOPIC, self._on_peer_ack,
                                                      LOCKSTEP_QOS, raw=True)
        self._defer = defer
        self._guard = node.create_guard_condition(self._process) if defer else None
        self._await = list(self._awaited_names)
        self._steady = _steady()
        self._pending_ns: int | None = None
        self._pending_since = 0
        self._last_log = 0
        self._last_run_ns: int | None = None
        self._last_seen_ns = -1
        self._peer_acks: dict[str, int] = {}
        self.announced = False
        self.ticks = 0
        self.runs = 0
        self.skipped = 0
        # Poll timers of the waits: they run only while a tick is waiting, so an idle
        # participant has no wake-ups (a free-running 2 ms poll cost ~7 % of a core per node on
        # the 2-core machine). The first-tick matching (discovery calls nobody back) and a
        # realtime wait (its give-up) poll every 5 ms. A lockstep ready() wait is woken by the
        # events it depends on -- a peer's ack, an input callback's poke() -- so its timer only
        # logs the stall (and rechecks) every log period: polled every 5 ms it ran ready() ~20
        # times per tick while the upstream node worked.
        self._timer = node.create_timer(0.005, self._process, clock=self._steady,
                                        autostart=False)
        self._slow_timer = node.create_timer(self._log_ns * 1e-9, self._process,
                                             clock=self._steady, autostart=False)
        self._ready_timer = node.create_timer(0.05, self._announce, clock=self._steady)

    # --- readiness ----------------------------------------------------------------------

    def matched(self) -> list[str]:
        """Return what keeps this node from being ready for the first tick (empty: ready)."""
        node = self._node
        out = unmatched_publishers(node, self._awaited_names)
        if self._clock_sub.get_publisher_count() < 1:
            out.append(f'{CLOCK_TOPIC}: no publisher matched')
        acks = node.get_subscriptions_info_by_topic(ACK_TOPIC)
        if self._ack_pub.get_subscription_count() < max(1, len(acks)):
            out.append(f'{ACK_TOPIC}: matched {self._ack_pub.get_subscription_count()} of '
                       f'{max(1, len(acks))}')
        return out

    def _announce(self) -> None:
        """Announce readiness on /lockstep/ready once every endpoint is matched."""
        if self.announced:
            self._ready_timer.cancel()
            return
        if self.matched():
            return
        self.announced = True
        self._ready_timer.cancel()
        self._ready_pub.publish(Header(frame_id=self.name))

    # --- schedule -----------------------------------------------------------------------

    @property
    def last_tick(self) -> float | None:
        """Time of the last acknowledged tick in seconds."""
        return None if self._last_seen_ns < 0 else self._last_seen_ns * 1e-9

    def latest_instant(self, name: str, t: float) -> float | None:
        """
        Return the last instant <= ``t`` at which node ``name`` is due (s).

        ``t`` itself when there is no schedule table (every node is due at every tick); None
        when the table does not have ``name`` (it is no participant) or it is not due before t.
        """
        name = name.lstrip('/')
        t_ns = int(round(t * 1e9))
        if not self.table:
            return t
        sched = self.table.get(name)
        if sched is None:
            return None
        s = sched.latest_due(t_ns)
        return None if s is None else s * 1e-9

    def peer_acked(self, name: str, t: float) -> bool:
        """Return True if node ``name`` has acknowledged a tick at or after ``t`` seconds."""
        return self._peer_acks.get(name.lstrip('/'), -1) >= int(round(t * 1e9))

    def upstream_acked(self, name: str, t: float) -> bool:
        """
        Return True once ``name`` has acknowledged its latest instant <= ``t`` (same tick).

        True when ``name`` is no participant of the table or has no instant before ``t``.
        """
        s = self.latest_instant(name, t)
        return s is None or self.peer_acked(name, s)

    def poke(self) -> None:
        """Re-check a pending tick's ``ready`` predicate now (call from input callbacks)."""
        if self._pending_ns is not None:
            self._kick()

    def _on_peer_ack(self, data: bytes) -> None:
        try:
            stamp_ns, name = header_from_cdr(data)
        except InvalidInputError as exc:
            self._node.get_logger().error(f'{ACK_TOPIC}: malformed ack ignored ({exc})')
            return
        name = name.lstrip('/')
        self._peer_acks[name] = max(self._peer_acks.get(name, -1), stamp_ns)
        if self._on_peer_ack_cb is not None and name != self.name:
            self._on_peer_ack_cb(name, stamp_ns)
        if self._pending_ns is not None and self._ready is not None:
            self._kick()

    def _on_clock(self, data: bytes) -> None:
        try:
            t_ns = clock_ns_from_cdr(data)
        except InvalidInputError as exc:
            self._node.get_logger().error(f'{CLOCK_TOPIC}: malformed clock ignored ({exc})')
            return
        if t_ns <= self._last_seen_ns or (self._pending_ns is not None
                                          and t_ns <= self._pending_ns):
            return
        if self.schedule is not None and not self.schedule.due(t_ns):
            if self._pending_ns is None:
                self._last_seen_ns = t_ns
            return
        if self._pending_ns is not None:
            self.skipped += 1
        self._pending_ns = t_ns
        self._pending_since = self._steady.now().nanoseconds
        self._last_log = self._pending_since
        self._kick()

    def _kick(self) -> None:
        if self._guard is not None:
            self._guard.trigger()
        else:
            self._process()

    def _stalled(self, t: float, what: str, period_ns: int) -> bool:
        """Log a stall every ``period_ns``; return True when a realtime wait must give up."""
        now = self._steady.now().nanoseconds
        waited = now - self._pending_since
        if self.mode == 'realtime':
            if waited >= self._ready_timeout_ns:
                self.events.report(t, what, waited * 1e-9, gave_up=True)
                return True
            return False
        if now - self._last_log >= period_ns:
            self._last_log = now
            self.events.report(t, what, waited * 1e-9, gave_up=False)
        return False

    def _process(self) -> None:
        t_ns = self._pending_ns
        if t_ns is None:
            return
        t = t_ns * 1e-9
        if self._await:
            missing = unmatched_publishers(self._node, self._await)
            if missing:
                self._stalled(t, f'first-tick matching {missing}', self._log_ns)
                self._poll()
                return
            self._await = []
            self._pending_since = self._last_log = self._steady.now().nanoseconds
        if self._ready is not None:
            ok = False
            try:
                ok = bool(self._ready(t))
            except Exception as exc:  # noqa: B902 - a predicate bug must not stop the graph
                self._node.get_logger().error(f'lockstep ready({t:.3f}) raised {exc!r}')
                ok = True
            if not ok and not self._stalled(t, 'inputs (ready)', self._log_ns):
                self._poll(slow=self.mode == 'lockstep')
                return
        self._pending_ns = None
        for timer in (self._timer, self._slow_timer):
            if not timer.is_canceled():
                timer.cancel()
        due = (self._last_run_ns is None or self._period_ns == 0
               or t_ns - self._last_run_ns >= self._period_ns - 1000)
        if due:
            with ACCOUNT.step('tick'):
                self._call(self._on_tick, t, 'tick')
            self._last_run_ns = t_ns
            self.runs += 1
            ACCOUNT.tick(t)
        self._last_seen_ns = t_ns
        self.ticks += 1
        if self.mode == 'lockstep':
            with ACCOUNT.step('deliver'):
                self._delivered(t)
        with ACCOUNT.step('ack'):
            self._ack_pub.publish(header_ns_cdr(t_ns, self.name))
        if due and self._after_ack is not None:
            with ACCOUNT.step('after_ack'):
                self._call(self._after_ack, t, 'after_ack')

    def _delivered(self, t: float) -> None:
        """Wait until every reader has the ``deliver`` messages published so far (logged)."""
        step = Duration(nanoseconds=self._log_ns)
        for pub in self._deliver:
            w0 = self._steady.now().nanoseconds
            while not pub.wait_for_all_acked(step):
                self.events.report(t, f'{pub.topic_name} delivery',
                                   (self._steady.now().nanoseconds - w0) * 1e-9, gave_up=False)

    def _call(self, fn, t: float, what: str) -> None:
        try:
            fn(t)
        except Exception as exc:  # noqa: B902 - log, ack, and keep the graph alive
            self._node.get_logger().error(f'{what} at t={t:.3f} s raised {exc!r}')

    def _poll(self, slow: bool = False) -> None:
        """Make sure a poll timer runs while this tick waits (``slow``: the log period's)."""
        timer, other = ((self._slow_timer, self._timer) if slow
                        else (self._timer, self._slow_timer))
        if not other.is_canceled():
            other.cancel()
        if timer.is_canceled():
            timer.reset()


def wait_until(executor, predicate: Callable[[], bool], timeout: float,
               step: float = 0.01) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` wall seconds pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())
