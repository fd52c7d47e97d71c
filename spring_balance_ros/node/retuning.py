"""The node's ``~/retune``: re-tune the springs for the current payload off the executor thread.

``retune_springs`` is the whole computation (``spring_balance_ros.design.retune`` on a private
copy of the model in use, then the model with the re-tuned springs), so it can run in a worker
thread while the executor goes on evaluating joint states with the old model; ``run_in_thread``
hands its outcome back as an rclpy ``Future`` that an ``async`` callback awaits. The node then
swaps the model on the executor thread, between two messages.
"""

from __future__ import annotations

from dataclasses import dataclass
import threading
from typing import Callable, Mapping, TypeVar

from rclpy.executors import Executor
from rclpy.task import Future

from spring_balance_ros.core import BalanceModel, DesignError, Payload, SpringBalanceError
from spring_balance_ros.design.retune import retune, RetuneResult

ResultT = TypeVar('ResultT')
SPRINGS_UNCHANGED = 'Springs unchanged.'


@dataclass(frozen=True)
class RetuneOutcome:
    """What one re-tune gives the service and the diagnostics.

    Attributes
    ----------
    success
        True when ``model`` balances the payload within the tolerance.
    message
        The readable summary (changes, residual before and after) or the reason of a failure.
    model
        The model with the re-tuned springs (None on failure: the springs stay as they are).
    result
        The design result (also the best found when infeasible; None if the re-tune could not
        start).
    """

    success: bool
    message: str
    model: BalanceModel | None = None
    result: RetuneResult | None = None


def retune_springs(model: BalanceModel, payload: Payload | None,
                   workspace_deg: Mapping[str, tuple[float, float]]) -> RetuneOutcome:
    """Re-tune the adjustable parameters of ``model``'s springs for ``payload``.

    Thread-safe with respect to ``model``: the work is done on a new robot carrying ``payload``
    (its own Pinocchio data), ``model`` is only read.

    Parameters
    ----------
    model
        The model in use (its robot, springs and options).
    payload
        The payload to balance (None: no payload).
    workspace_deg
        Joint ranges in degrees over which the balance is checked (the config's ``workspace``;
        URDF limits for the joints it does not name).
    """
    try:
        loaded = model.with_payload(payload)
        result = retune(loaded, payload, workspace_deg=workspace_deg)
        return RetuneOutcome(True, result.summary(), loaded.with_springs(result.springs), result)
    except DesignError as err:
        best = err.best if isinstance(err.best, RetuneResult) else None
        return RetuneOutcome(False, f'{err}. {SPRINGS_UNCHANGED}', None, best)
    except SpringBalanceError as err:
        return RetuneOutcome(False, f'cannot re-tune: {err}. {SPRINGS_UNCHANGED}')


def run_in_thread(function: Callable[[], ResultT], executor: Executor | None,
                  name: str = 'spring_balance_retune') -> Future:
    """Run ``function`` in a daemon thread; its result (or exception) completes the Future.

    With ``executor`` given, completing the Future wakes that executor, so a coroutine awaiting
    it resumes on the executor's thread.
    """
    future = Future(executor=executor)
    future.add_done_callback(lambda _: None)  # scheduling a done callback wakes the executor

    def work() -> None:
        try:
            future.set_result(function())
        except BaseException as err:  # noqa: BLE001 -- handed to the awaiting coroutine
            future.set_exception(err)

    threading.Thread(target=work, name=name, daemon=True).start()
    return future
