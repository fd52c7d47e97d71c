"""Which executor spins the node, and a spin loop that works with all of them.

``single`` (``SingleThreadedExecutor``) is the default. ``events`` is rclpy's
``experimental.EventsExecutor``; it needs less CPU per message, but measured here with
bench/bench_node.py (rclpy 7.1, rmw_fastrtps_cpp, a publisher in another process at 1 kHz) it
evaluated only 50-54 % of the messages where ``single`` evaluated 100 %, so it is opt-in
(``spring_balance_node --executor events``) until it is measured to deliver every message. Its
``spin()`` does not return on Ctrl-C or a context shutdown in this rclpy, while ``spin_once`` with
a timeout does, so ``spin_until_shutdown`` loops on ``spin_once`` for every executor.
"""

from __future__ import annotations

from rclpy.context import Context
from rclpy.executors import Executor, MultiThreadedExecutor, SingleThreadedExecutor

EXECUTORS = ('events', 'single')
DEFAULT_EXECUTOR = 'single'
SPIN_TIMEOUT_S = 0.1


def make_executor(name: str = DEFAULT_EXECUTOR, *, context: Context | None = None) -> Executor:
    """A new executor: ``'events'`` (EventsExecutor) or ``'single'`` (SingleThreadedExecutor)."""
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {name!r} (choose from {", ".join(EXECUTORS)})')


def runs_coroutine_callbacks(executor: Executor) -> bool:
    """Whether ``executor`` can run ``async`` service callbacks (the EventsExecutor cannot)."""
    return isinstance(executor, (SingleThreadedExecutor, MultiThreadedExecutor))


def spin_until_shutdown(executor: Executor, context: Context) -> None:
    """Spin until ``context`` is shut down (Ctrl-C does that through rclpy's signal handler).

    A ``SingleThreadedExecutor`` spins with ``spin()``: a ``spin_once`` with a timeout creates and
    destroys an rcl timer on every call, a measurable cost per message at 1 kHz. Other executors
    loop on ``spin_once`` with a timeout (the EventsExecutor's ``spin()`` does not return on a
    shutdown).

    Raises
    ------
    rclpy.executors.ExternalShutdownException
        When the shutdown interrupts the spin (the caller treats it as a normal end).
    """
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin()  # returns on a context or executor shutdown
        return
    while context.ok():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
