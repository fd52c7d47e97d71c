"""Which executor spins the node, and a spin loop that works with all of them.

``events`` is rclpy's ``experimental.EventsExecutor``: at 1 kHz it spends about a quarter of the
CPU time per message that ``SingleThreadedExecutor`` (``single``) spends (bench/bench_node.py:
0.09 against 0.31 core for an empty callback). Its ``spin()`` does not return on Ctrl-C or a
context shutdown in this rclpy (7.1), while ``spin_once`` with a timeout does, so
``spin_until_shutdown`` loops on ``spin_once`` for every executor.
"""

from __future__ import annotations

from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor

EXECUTORS = ('events', 'single')
DEFAULT_EXECUTOR = 'events'
SPIN_TIMEOUT_S = 0.1


def make_executor(name: str = DEFAULT_EXECUTOR, *, context: Context | None = None) -> Executor:
    """A new executor: ``'events'`` (EventsExecutor) or ``'single'`` (SingleThreadedExecutor)."""
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {name!r} (choose from {", ".join(EXECUTORS)})')


def spin_until_shutdown(executor: Executor, context: Context) -> None:
    """Spin until ``context`` is shut down (Ctrl-C does that through rclpy's signal handler).

    Raises
    ------
    rclpy.executors.ExternalShutdownException
        When the shutdown interrupts a ``spin_once`` (the caller treats it as a normal end).
    """
    while context.ok():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
