"""
The executor of every node process and of the in-process graph (one choice, one place).

``HVS_EXECUTOR=single`` selects rclpy's SingleThreadedExecutor. The default is rclpy's
EventsExecutor (C++ event queue, callbacks in arrival order), measured about 20 times faster per
lockstep tick than SingleThreadedExecutor with six nodes in one process; it does not support
guard conditions, which this package therefore does not use with it
(:class:`~humanoid_vs_ros.lockstep.barrier.LockstepParticipant` runs its tick from a guard
condition only with the single-threaded executor).
"""

import os

from rclpy.executors import SingleThreadedExecutor


def executor_kind() -> str:
    """Return ``events`` (default, when rclpy has it) or ``single`` (``HVS_EXECUTOR``)."""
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
