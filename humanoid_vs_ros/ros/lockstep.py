"""
Simulation time for the node graph: a lockstep barrier and a real-time pacer (standard msgs).

Protocol (every message is a standard type, so any ROS tool can watch it):

1. The clock master (the sim bridge, or :mod:`humanoid_vs_ros.nodes.clock` when there is no sim)
   owns a :class:`LockstepClock`. At tick ``k`` it calls its ``on_tick(t_k)`` (the bridge
   integrates physics up to ``t_k`` and publishes the sensors the participants read, stamped
   ``t_k``), then publishes ``rosgraph_msgs/Clock`` on ``/clock`` with ``clock = t_k`` and then
   calls its optional ``after_tick(t_k)`` (the bridge publishes what only the recorder reads:
   joint states, CoP, FSR, ground truth), so that this work overlaps the participants'.
2. Every participant node runs with ``use_sim_time`` and owns a :class:`LockstepParticipant`.
   On a new ``/clock`` time it runs its own ``on_tick(t_k)`` (reads its latest inputs, computes,
   publishes outputs stamped ``t_k``) and then acknowledges by publishing ``std_msgs/Header`` on
   ``/lockstep/ack`` with ``stamp = t_k`` and ``frame_id = <node name>``.
3. In ``lockstep`` mode the master publishes tick ``k+1`` only once every name in its
   ``participants`` list has acknowledged ``t_k``. If some have not answered within
   ``ack_timeout`` (wall-clock seconds) it logs one line naming them, counts a timeout and
   proceeds: a dead or stalled node never hangs the simulation.
4. In ``realtime`` mode the master publishes a tick every ``period`` seconds of wall time
   (steady clock) whatever the acks; late acks are only counted (``late_acks``).

Decision: with the EventsExecutor (the package default, see
:func:`humanoid_vs_ros.ros.executors.executor_kind`) callbacks run in arrival order, so messages
received before ``/clock`` are processed before the tick. With rclpy's SingleThreadedExecutor a
participant's tick is run from a guard condition triggered by the ``/clock`` callback, so messages
already received are processed first (it serves subscriptions before guards). A participant may
further pass a ``ready(t)`` predicate (e.g. "my input stamped >= t has arrived", or
:meth:`LockstepParticipant.peer_acked`) to wait for an upstream node of the same tick; it waits at
most ``ready_timeout`` wall seconds and then runs with what it has (logged). Without ``ready``,
each stage sees upstream outputs of the previous tick (one tick of latency per stage), which is
deterministic as long as messages published before an ack reach their subscribers before the next
``/clock`` (true for the local, reliable transport used here).

Discovery before the first tick: a reliable writer delivers only to readers it has already
matched, and each process discovers the others on its own schedule. So a participant whose
``lockstep_await`` parameter names nodes (the orchestrator sets ``['recorder']``) runs its first
tick only once its graph view shows those nodes on ``/clock`` (their other subscriptions were
announced before, in order) and each of its publishers has matched every QoS-compatible
subscription the graph shows on its topic (:func:`unmatched_publishers`), at most
``AWAIT_TIMEOUT`` wall seconds (then it logs what is missing and goes on). The clock master
applies the same check to its own publishers before tick 0. Without it the recorder could miss
the first messages of a run under load.
"""

import time
from typing import Callable, Iterable

from builtin_interfaces.msg import Time
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros.conversions import time_to_ns
from humanoid_vs_ros.ros.executors import executor_kind
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_check_compatible, QoSCompatibility,
                       QoSProfile, ReliabilityPolicy)
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

CLOCK_TOPIC = '/clock'
ACK_TOPIC = '/lockstep/ack'
MODES = ('lockstep', 'realtime')
#: participant parameter: nodes whose subscriptions must be matched before the first tick
AWAIT_PARAM = 'lockstep_await'
#: longest wait for that matching (wall seconds)
AWAIT_TIMEOUT = 5.0
_INFRA_TOPICS = ('/rosout', '/parameter_events', ACK_TOPIC)

#: QoS of /clock and /lockstep/ack: reliable, volatile, deep enough for bursts of acks.
LOCKSTEP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)


def _steady() -> Clock:
    return Clock(clock_type=ClockType.STEADY_TIME)


def unmatched_publishers(node, await_nodes: Iterable[str]) -> list[str]:
    """
    Return what keeps ``node``'s publishers from reaching ``await_nodes`` (empty: nothing).

    Items are ``'node <name> not on /clock'`` for an awaited node absent from ``node``'s graph
    view, and ``'<topic>: matched m of n'`` for a publisher of ``node`` that has matched fewer
    than the ``n`` QoS-compatible subscriptions its graph view shows on the topic, where one of
    them belongs to an awaited node. Infrastructure topics (rosout, parameter events, acks) are
    skipped.
    """
    wanted = {a.lstrip('/') for a in await_nodes if a}
    if not wanted:
        return []
    on_clock = {i.node_name for i in node.get_subscriptions_info_by_topic(CLOCK_TOPIC)}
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
    Clock master: publishes ``/clock`` and (in lockstep mode) waits for every participant.

    ``on_tick(t)`` is called with the tick time in seconds before ``/clock`` is published; it
    returns False to stop. ``after_tick(t)`` (optional) is called right after ``/clock`` is
    published, before any acknowledgement of the tick is processed; it must not raise (an
    exception is logged). ``participants`` are node names (no namespace slash).
    """

    def __init__(self, node, period: float, on_tick: Callable[[float], bool],
                 participants: Iterable[str] = (), mode: str = 'lockstep',
                 ack_timeout: float = 1.0, t_start: float = 0.0,
                 t_end: float | None = None,
                 after_tick: Callable[[float], None] | None = None) -> None:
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
        self.participants = frozenset(p.lstrip('/') for p in participants)
        self.mode = mode
        self._ack_timeout_ns = int(ack_timeout * 1e9)
        self._pub = node.create_publisher(ClockMsg, CLOCK_TOPIC, LOCKSTEP_QOS)
        self._sub = node.create_subscription(Header, ACK_TOPIC, self._on_ack, LOCKSTEP_QOS)
        self._steady = _steady()
        self._k = -1
        self._current_ns: int | None = None
        self._acked: set[str] = set()
        self._deadline_ns = 0
        self._running = False
        self.ticks = 0
        self.timeouts = 0
        self.late_acks = 0
        self.missing_log: list[tuple[float, tuple[str, ...]]] = []
        self._last_missing: tuple[str, ...] = ()
        self.finished = False
        poll = period if mode == 'realtime' else min(0.005, ack_timeout / 4)
        self._timer = node.create_timer(poll, self._on_timer, clock=self._steady,
                                        autostart=False)

    @property
    def time(self) -> float | None:
        """Time of the current tick in seconds (None before start)."""
        return None if self._current_ns is None else self._current_ns * 1e-9

    def missing_peers(self, extra: Iterable[str] = ()) -> list[str]:
        """Return participants (and ``extra`` nodes) not yet subscribed to ``/clock``."""
        subs = {i.node_name for i in self._node.get_subscriptions_info_by_topic(CLOCK_TOPIC)}
        return sorted((set(self.participants) | set(extra)) - subs)

    def start(self) -> None:
        """Publish the first tick and start pacing."""
        self._running = True
        self._timer.reset()
        self._advance()

    def stop(self) -> None:
        """Stop publishing ticks."""
        self._running = False
        self._timer.cancel()

    def _advance(self) -> None:
        if not self._running:
            return
        self._k += 1
        t_ns = tick_ns(self._k, self._period_ns, self._start_ns)
        if self._end_ns is not None and t_ns > self._end_ns:
            self.finished = True
            self.stop()
            return
        keep_going = self._on_tick(t_ns * 1e-9)
        if keep_going is False:
            self.finished = True
            self.stop()
            return
        self._current_ns = t_ns
        self._acked = set()
        self._deadline_ns = self._steady.now().nanoseconds + self._ack_timeout_ns
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self._pub.publish(msg)
        self.ticks += 1
        if self._after_tick is not None:
            try:
                self._after_tick(t_ns * 1e-9)
            except Exception as exc:  # noqa: B902 - log and keep the graph alive
                self._node.get_logger().error(
                    f'after_tick at t={t_ns * 1e-9:.3f} s raised {exc!r}')

    @property
    def current_ns(self) -> int | None:
        """Time of the current tick in integer nanoseconds (None before start)."""
        return self._current_ns

    def acknowledge(self, name: str, stamp_ns: int) -> None:
        """Count ``name``'s acknowledgement of the tick at ``stamp_ns`` (as one on the topic)."""
        name = name.lstrip('/')
        if name not in self.participants:
            return
        if stamp_ns != self._current_ns:
            self.late_acks += 1
            return
        self._acked.add(name)
        if self.mode == 'lockstep' and self._running and self._acked >= self.participants:
            self._last_missing = ()
            self._advance()

    def all_acked(self) -> bool:
        """Return True once every participant has acknowledged the current tick."""
        return self._acked >= self.participants

    def _on_ack(self, msg: Header) -> None:
        self.acknowledge(msg.frame_id, time_to_ns(msg.stamp))

    def _on_timer(self) -> None:
        if not self._running:
            return
        if self.mode == 'realtime':
            self._advance()
            return
        if self._acked >= self.participants:
            self._advance()
        elif self._steady.now().nanoseconds >= self._deadline_ns:
            missing = tuple(sorted(self.participants - self._acked))
            self.timeouts += 1
            self.missing_log.append((self._current_ns * 1e-9, missing))
            if missing != self._last_missing or self.timeouts % 100 == 0:
                self._node.get_logger().warning(
                    f'lockstep: no ack for t={self._current_ns * 1e-9:.3f} s from '
                    f'{list(missing)} within {self._ack_timeout_ns * 1e-9:g} s; proceeding '
                    f'({self.timeouts} timeouts so far)')
            self._last_missing = missing
            self._advance()


class LockstepParticipant:
    """
    Participant: runs ``on_tick(t)`` once per new ``/clock`` time and acknowledges it.

    ``period`` > 0 decimates: ``on_tick`` runs only when at least ``period`` s of sim time have
    passed since its last run (every tick is still acknowledged). ``on_tick`` must not raise;
    if it does, the exception is logged, and the tick is still acknowledged so the graph goes on.
    """

    def __init__(self, node, on_tick: Callable[[float], None], period: float = 0.0,
                 ready: Callable[[float], bool] | None = None,
                 ready_timeout: float = 0.5, defer: bool | None = None,
                 await_timeout: float = AWAIT_TIMEOUT,
                 on_peer_ack: Callable[[str, int], None] | None = None) -> None:
        """
        Subscribe to ``/clock`` (and to acks, for :meth:`peer_acked`) on ``node``.

        ``on_peer_ack(name, stamp_ns)`` (optional) is called for every other node's ack, in
        arrival order (a node can latch what a peer published before acknowledging a tick).

        ``defer`` runs the tick from a guard condition (SingleThreadedExecutor, see the module
        docstring); None chooses it from :func:`humanoid_vs_ros.ros.executors.executor_kind`
        (the EventsExecutor serves callbacks in arrival order and has no guard conditions).
        """
        if defer is None:
            defer = executor_kind() == 'single'
        self._node = node
        self._on_tick = on_tick
        self._period_ns = int(round(period * 1e9))
        self._ready = ready
        self._ready_timeout_ns = int(ready_timeout * 1e9)
        self.name = node.get_name()
        self._ack_pub = node.create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
        self._clock_sub = node.create_subscription(ClockMsg, CLOCK_TOPIC, self._on_clock,
                                                   LOCKSTEP_QOS)
        # Peer acks are only needed by a ready() predicate (peer_acked); without one, skip the
        # subscription: with n participants it would cost n deliveries per tick per node.
        self._peer_sub = None
        self._on_peer_ack_cb = on_peer_ack
        if ready is not None or on_peer_ack is not None:
            self._peer_sub = node.create_subscription(Header, ACK_TOPIC, self._on_peer_ack,
                                                      LOCKSTEP_QOS)
        self._defer = defer
        self._guard = node.create_guard_condition(self._process) if defer else None
        if node.has_parameter(AWAIT_PARAM):
            awaited = node.get_parameter(AWAIT_PARAM).value
        else:
            awaited = node.declare_parameter(
                AWAIT_PARAM, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
                    description='nodes whose subscriptions the publishers of this node must have '
                                'matched before its first lockstep tick [-]')).value
        self._await = [a for a in (awaited or []) if a]
        self._await_since: int | None = None
        self._await_timeout_ns = int(await_timeout * 1e9)
        self._steady = _steady()
        self._pending_ns: int | None = None
        self._pending_since = 0
        self._last_run_ns: int | None = None
        self._last_seen_ns = -1
        self._peer_acks: dict[str, int] = {}
        self.ticks = 0
        self.runs = 0
        self.skipped = 0
        self.ready_timeouts = 0
        # Poll timer for the waits (ready() fallback timeout, first-tick matching): it runs only
        # while a tick is waiting, so an idle participant has no wake-ups (a free-running 2 ms
        # poll cost ~7 % of a core per node on the 2-core machine).
        self._timer = node.create_timer(0.002, self._process, clock=self._steady,
                                        autostart=False)

    @property
    def last_tick(self) -> float | None:
        """Time of the last acknowledged tick in seconds."""
        return None if self._last_seen_ns < 0 else self._last_seen_ns * 1e-9

    def peer_acked(self, name: str, t: float) -> bool:
        """Return True if node ``name`` has acknowledged a tick at or after ``t`` seconds."""
        return self._peer_acks.get(name.lstrip('/'), -1) >= int(round(t * 1e9))

    def poke(self) -> None:
        """Re-check a pending tick's ``ready`` predicate now (call from input callbacks)."""
        if self._pending_ns is not None:
            self._kick()

    def _on_peer_ack(self, msg: Header) -> None:
        name = msg.frame_id.lstrip('/')
        stamp_ns = time_to_ns(msg.stamp)
        self._peer_acks[name] = max(self._peer_acks.get(name, -1), stamp_ns)
        if self._on_peer_ack_cb is not None and name != self.name:
            self._on_peer_ack_cb(name, stamp_ns)
        if self._pending_ns is not None and self._ready is not None:
            self._kick()

    def _on_clock(self, msg: ClockMsg) -> None:
        t_ns = time_to_ns(msg.clock)
        if t_ns <= self._last_seen_ns or (self._pending_ns is not None
                                          and t_ns <= self._pending_ns):
            return
        if self._pending_ns is not None:
            self.skipped += 1
        self._pending_ns = t_ns
        self._pending_since = self._steady.now().nanoseconds
        self._kick()

    def _kick(self) -> None:
        if self._guard is not None:
            self._guard.trigger()
        else:
            self._process()

    def _process(self) -> None:
        t_ns = self._pending_ns
        if t_ns is None:
            return
        t = t_ns * 1e-9
        if self._await and not self._awaited():
            self._poll()
            return
        if self._ready is not None:
            ok = False
            try:
                ok = bool(self._ready(t))
            except Exception as exc:  # noqa: B902 - a predicate bug must not stop the graph
                self._node.get_logger().error(f'lockstep ready({t:.3f}) raised {exc!r}')
                ok = True
            if not ok:
                waited = self._steady.now().nanoseconds - self._pending_since
                if waited < self._ready_timeout_ns:
                    self._poll()
                    return
                self.ready_timeouts += 1
                self._node.get_logger().warning(
                    f'lockstep: inputs for t={t:.3f} s not ready after '
                    f'{self._ready_timeout_ns * 1e-9:g} s; running with the latest ones')
        self._pending_ns = None
        if not self._timer.is_canceled():
            self._timer.cancel()
        due = (self._last_run_ns is None or self._period_ns == 0
               or t_ns - self._last_run_ns >= self._period_ns - 1000)
        if due:
            try:
                self._on_tick(t)
            except Exception as exc:  # noqa: B902 - log, ack, and keep the graph alive
                self._node.get_logger().error(f'tick at t={t:.3f} s raised {exc!r}')
            self._last_run_ns = t_ns
            self.runs += 1
        self._last_seen_ns = t_ns
        self.ticks += 1
        stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        self._ack_pub.publish(Header(stamp=stamp, frame_id=self.name))

    def _poll(self) -> None:
        """Make sure the poll timer runs while this tick waits (nothing else may wake us)."""
        if self._timer.is_canceled():
            self._timer.reset()

    def _awaited(self) -> bool:
        """Return True once the first-tick matching is done or given up (see module doc)."""
        now = self._steady.now().nanoseconds
        if self._await_since is None:
            self._await_since = now
        missing = unmatched_publishers(self._node, self._await)
        if missing and now - self._await_since < self._await_timeout_ns:
            return False
        if missing:
            self._node.get_logger().warning(
                f'lockstep: first tick after {self._await_timeout_ns * 1e-9:g} s without '
                f'matching {missing}')
        self._await = []
        self._pending_since = now  # the ready() timeout counts from here
        return True


def wait_until(executor, predicate: Callable[[], bool], timeout: float,
               step: float = 0.01) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` wall seconds pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())
