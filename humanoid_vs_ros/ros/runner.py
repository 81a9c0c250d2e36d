"""
Process entry point shared by every node: init, spin, clean shutdown on SIGINT/SIGTERM.

Node classes follow one convention so that both a console script and the in-process
orchestrator can build them::

    class MyNode(rclpy.node.Node):
        def __init__(self, *, context=None, name='my_node', cli_args=None): ...
        def on_shutdown(self) -> None: ...   # optional: last words (e.g. publish zero /cmd_vel)

and the module has ``def main(argv=None) -> int: return run_node(MyNode, argv)``.
Exit codes: 0 clean stop, 2 invalid parameter (the message names it), 3 the node could not go on
(:class:`NodeFailure`, e.g. the recorder on a full disk: one ``[FATAL]`` line on stderr says
why), 1 unexpected error.
Decision: the Fast DDS profile (:mod:`humanoid_vs_ros.ros.fastdds`) is chosen in
:func:`run_node`, right before ``rclpy.init`` (never at import), so every node process has it.
"""

import signal
import sys
from typing import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import fastdds
from humanoid_vs_ros.ros.cpu_account import ACCOUNT
from humanoid_vs_ros.ros.executors import make_executor
from humanoid_vs_ros.ros.process import freeze_startup_objects, tune_process
import rclpy
from rclpy.executors import ExternalShutdownException
import rclpy.signals
import rclpy.utilities

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_INVALID_PARAMETER = 2
EXIT_NODE_FAILED = 3


class NodeFailure(RuntimeError):
    """
    Raised by a node's callback or ``on_shutdown`` when the node cannot go on.

    :func:`run_node` stops the node (``on_shutdown`` still runs), prints ``[FATAL] <message>``
    on stderr and exits with EXIT_NODE_FAILED.
    """


def run_node(factory: Callable[..., object], argv: Sequence[str] | None = None,
             writer_heartbeat: bool = True) -> int:
    """
    Build a node with ``factory()`` (ROS args of ``argv`` apply), spin it, return an exit code.

    SIGINT and SIGTERM end the spin loop (within 0.1 s); ``node.on_shutdown()`` then runs while
    the context is still valid, so it can publish (e.g. a zero /cmd_vel). ``writer_heartbeat``
    selects the Fast DDS writer profile (:func:`fastdds.use_profile`): every lockstep
    participant awaits the delivery of its outputs (``wait_for_all_acked``), which the default
    3 s heartbeat would delay by up to 3 s per tick.
    """
    return run_nodes([factory], argv, writer_heartbeat)


def run_nodes(factories: Sequence[Callable[..., object]], argv: Sequence[str] | None = None,
              writer_heartbeat: bool = True) -> int:
    """
    Build several nodes in this process, spin them in one executor, return an exit code.

    As :func:`run_node` (a ROS 2 component container): the nodes are built in order and shut
    down in order (each one's ``on_shutdown``, then its destruction), so a recorder given last
    closes its bag after the others' last messages.
    """
    args = list(sys.argv if argv is None else argv)
    tune_process()
    fastdds.use_profile(writer_heartbeat=writer_heartbeat)
    # Own signal handlers: rclpy's would shut the context down before on_shutdown could publish.
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []

    def on_signal(signum, frame) -> None:
        # Only set a flag: raising here could unwind through an executor's C++ callback.
        stop.append(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    nodes = []
    code = EXIT_OK
    try:
        executor = make_executor()
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        freeze_startup_objects()
        ACCOUNT.restart()          # HVS_CPU_ACCOUNT: CPU per callback from here (else no-op)
        for node in nodes:
            ACCOUNT.instrument(node)
        # spin_once with a timeout, not spin(): a signal is only handled when control returns
        # to Python, which an idle wait in rcl would postpone forever.
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except InvalidParameterError as exc:
        print(f'[FATAL] invalid parameter: {exc}', file=sys.stderr, flush=True)
        code = EXIT_INVALID_PARAMETER
    except NodeFailure as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = EXIT_NODE_FAILED
    except (KeyboardInterrupt, ExternalShutdownException):
        code = EXIT_OK
    finally:
        if nodes and ACCOUNT.enabled:
            print(ACCOUNT.line(), flush=True)
        for node in nodes:
            hook = getattr(node, 'on_shutdown', None)
            if hook is not None:
                try:
                    hook()
                except NodeFailure as exc:
                    print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
                    code = EXIT_NODE_FAILED
                except Exception as exc:  # noqa: B902 - shutdown must complete
                    print(f'[ERROR] on_shutdown failed: {exc!r}', file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.utilities.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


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
