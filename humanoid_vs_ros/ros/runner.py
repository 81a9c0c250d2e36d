"""
Process entry point shared by every node: init, spin, clean shutdown on SIGINT/SIGTERM.

Node classes follow one convention so that both a console script and the in-process
orchestrator can build them::

    class MyNode(rclpy.node.Node):
        def __init__(self, *, context=None, name='my_node', cli_args=None): ...
        def on_shutdown(self) -> None: ...   # optional: last words (e.g. publish zero /cmd_vel)

and the module has ``def main(argv=None) -> int: return run_node(MyNode, argv)``.
Exit codes: 0 clean stop, 2 invalid parameter (the message names it), 1 unexpected error.
"""

import os
import signal
import sys
from typing import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import fastdds
from humanoid_vs_ros.ros import params as hvs_params
import rclpy
import rclpy.clock
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
import rclpy.signals
import rclpy.utilities

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_INVALID_PARAMETER = 2

# Every node process imports this module before rclpy.init: the Fast DDS profile (large
# shared-memory segment, immediate acknowledgements) applies to all of them.
fastdds.use_profile()


def executor_kind() -> str:
    """
    Return the executor used by this package: ``events`` (default) or ``single``.

    ``HVS_EXECUTOR=single`` selects rclpy's SingleThreadedExecutor. The default is rclpy's
    EventsExecutor (C++ event queue, callbacks in arrival order), measured about 20 times faster
    per lockstep tick than SingleThreadedExecutor with six nodes in one process; it does not
    support guard conditions, which this package therefore does not use with it.
    """
    kind = os.environ.get('HVS_EXECUTOR', 'events')
    if kind == 'events':
        try:
            import rclpy.experimental  # noqa: F401
        except ImportError:
            return 'single'
    return kind if kind in ('events', 'single') else 'events'


def make_executor(context=None):
    """Return a new executor of :func:`executor_kind` bound to ``context``."""
    if executor_kind() == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def setup_node_params(node, specs, config_name: str) -> dict:
    """
    Declare ``specs`` on ``node`` with defaults from ``config/<config_name>.yaml``.

    Also turns ``use_sim_time`` on unless it was given on the command line / params file.
    Returns the validated values; raises InvalidParameterError naming any bad parameter.
    """
    defaults = hvs_params.default_params(specs, config_name)
    overrides = getattr(node, '_parameter_overrides', {})
    if 'use_sim_time' not in overrides:
        node.set_parameters([Parameter('use_sim_time', value=defaults.get('use_sim_time', True))])
    return hvs_params.declare_parameters(node, specs, defaults)


def run_node(factory: Callable[..., object], argv: Sequence[str] | None = None) -> int:
    """
    Build a node with ``factory()`` (ROS args of ``argv`` apply), spin it, return an exit code.

    SIGINT and SIGTERM end the spin loop (within 0.1 s); ``node.on_shutdown()`` then runs while
    the context is still valid, so it can publish (e.g. a zero /cmd_vel).
    """
    args = list(sys.argv if argv is None else argv)
    # Own signal handlers: rclpy's would shut the context down before on_shutdown could publish.
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []

    def on_signal(signum, frame) -> None:
        # Only set a flag: raising here could unwind through an executor's C++ callback.
        stop.append(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = EXIT_OK
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        # spin_once with a timeout, not spin(): a signal is only handled when control returns
        # to Python, which an idle wait in rcl would postpone forever.
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except InvalidParameterError as exc:
        print(f'[FATAL] invalid parameter: {exc}', file=sys.stderr, flush=True)
        code = EXIT_INVALID_PARAMETER
    except (KeyboardInterrupt, ExternalShutdownException):
        code = EXIT_OK
    finally:
        if node is not None:
            hook = getattr(node, 'on_shutdown', None)
            if hook is not None:
                try:
                    hook()
                except Exception as exc:  # noqa: B902 - shutdown must complete
                    print(f'[ERROR] on_shutdown failed: {exc!r}', file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.utilities.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


def make_ticker(node, on_tick: Callable[[float], None], period: float, tick_source: str,
                upstream: Sequence[str] = (), ready_timeout: float = 0.05):
    """
    Return what drives ``on_tick(t)`` every ``period`` s: /clock ticks or a wall-clock timer.

    ``tick_source='clock'`` (simulation, lockstep or real-time): a
    :class:`~humanoid_vs_ros.ros.lockstep.LockstepParticipant`; ``upstream`` names nodes whose
    ack for the same tick is awaited first (same-tick pipeline, at most ``ready_timeout`` wall
    seconds). ``tick_source='timer'`` (real robot, no /clock): a steady wall timer.
    """
    from humanoid_vs_ros.ros.lockstep import LockstepParticipant
    if tick_source == 'timer':
        steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        return node.create_timer(period, lambda: on_tick(node.get_clock().now().nanoseconds
                                                         * 1e-9), clock=steady)
    names = [u for u in upstream if u]
    holder = []

    def ready(t: float) -> bool:
        return all(holder[0].peer_acked(u, t) for u in names)

    participant = LockstepParticipant(node, on_tick, period=period,
                                      ready=ready if names else None,
                                      ready_timeout=ready_timeout)
    holder.append(participant)
    return participant


def log_at_level(logger, level, text: str) -> None:
    """
    Log ``text`` at the severity of a DiagnosticStatus level (OK, WARN, else ERROR).

    One call site per severity: rclpy refuses a single logging call site used at several
    severities ("Logger severity cannot be changed between calls").
    """
    if level == DiagnosticStatus.OK:
        logger.info(text)
    elif level == DiagnosticStatus.WARN:
        logger.warning(text)
    else:
        logger.error(text)


#: Tick parameters shared by the image-driven nodes (tracker, obstacle detector).
IMAGE_TICK_SPECS = (
    hvs_params.ParamSpec('tick_source', 'str', 'what drives the node',
                         choices=('clock', 'timer')),
    hvs_params.ParamSpec('control_period', 'float', 'minimum time between two processed images '
                         '(0: every tick; timer mode needs > 0)', 's', low=0.0, high=1.0),
    hvs_params.ParamSpec('image_period', 'float', 'camera period: wait for the image of each '
                         'tick (0: do not wait)', 's', low=0.0, high=10.0),
    hvs_params.ParamSpec('upstream', 'str_list', 'nodes whose lockstep ack is awaited each tick'),
    hvs_params.ParamSpec('ready_timeout', 'float', 'longest wait for upstream acks per tick', 's',
                         low=0.0, high=1.0, low_open=True),
)


def check_image_tick(p: dict, name: str) -> None:
    """Raise InvalidParameterError if timer mode is asked for without a control period."""
    if p['tick_source'] == 'timer' and p['control_period'] <= 0:
        raise InvalidParameterError(f'parameter {name}.control_period must be > 0 s with '
                                    'tick_source timer; valid range: (0, 1] s')
