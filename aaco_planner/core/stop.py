"""
Stopping a plan: a flag the compiled kernels poll, set by a small watcher thread.

Compiled kernels run without the GIL and cannot call Python, so a plan's
cancellation (``should_stop``) and its time budget (``deadline``) reach them
through :attr:`StopSignal.flag`, a one-element ``int8`` array that every long
kernel loop reads every few thousand steps.  While the plan runs, a watcher
thread polls ``should_stop`` and the deadline every :data:`POLL_S` seconds and
writes the flag.  The deadline is a callable, so a budget changed while the
plan runs applies at once.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

import numpy as np

from .errors import PlanningCancelledError, PlanningTimeoutError

__all__ = ['StopSignal', 'GO', 'CANCELLED', 'OUT_OF_TIME', 'POLL_S', 'raise_if_stopped']

#: Flag values.
GO, CANCELLED, OUT_OF_TIME = 0, 1, 2
#: How often the watcher looks at ``should_stop`` and the clock [s].
POLL_S = 0.002


class StopSignal:
    """
    The stop flag of one plan.

    Use it as a context manager around the plan: the watcher thread runs only
    inside the ``with`` block, and only when there is something to watch.

    Parameters
    ----------
    should_stop : callable, optional
        True asks the plan to stop (it ends with :class:`PlanningCancelledError`).
    deadline : callable, optional
        Returns the ``time.perf_counter()`` value after which the plan must end,
        or None for no budget; read on every poll.

    """

    def __init__(self, should_stop: Callable[[], bool] | None = None,
                 deadline: Callable[[], float | None] | None = None) -> None:
        self.flag = np.zeros(1, dtype=np.int8)
        self._should_stop = should_stop
        self._deadline = deadline
        self._done = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> StopSignal:
        self.poll()
        if self._should_stop is not None or self._deadline is not None:
            self._thread = threading.Thread(target=self._watch, name='aaco-stop-watch',
                                            daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._done.set()
        if self._thread is not None:
            self._thread.join()

    def _watch(self) -> None:
        while not self._done.wait(POLL_S):
            if self.poll() == CANCELLED:
                return

    def poll(self) -> int:
        """Update the flag from ``should_stop`` and the deadline now; return it."""
        if self.flag[0] == CANCELLED:
            return CANCELLED
        if self._should_stop is not None and self._should_stop():
            self.flag[0] = CANCELLED
        elif self.flag[0] == GO and self._deadline is not None:
            deadline = self._deadline()
            if deadline is not None and time.perf_counter() > deadline:
                self.flag[0] = OUT_OF_TIME
        return int(self.flag[0])

    def check(self, stage: str) -> None:
        """
        Raise when the plan must stop now.

        Raises
        ------
        PlanningCancelledError
            ``should_stop`` returned True.
        PlanningTimeoutError
            The deadline passed.

        """
        state = self.poll()
        if state == CANCELLED:
            raise PlanningCancelledError(f'plan cancelled during {stage}')
        if state == OUT_OF_TIME:
            raise PlanningTimeoutError(f'planning time ran out during {stage}')


def raise_if_stopped(status: int, what: str, progress: str = '') -> None:
    """
    Raise the error of a kernel that the flag stopped with ``status``; nothing for GO.

    ``what`` names the stage in the message, ``progress`` how far it got.

    Raises
    ------
    PlanningCancelledError
        For ``CANCELLED``.
    PlanningTimeoutError
        For ``OUT_OF_TIME``.

    """
    after = f' after {progress}' if progress else ''
    if status == CANCELLED:
        raise PlanningCancelledError(f'{what} cancelled{after}')
    if status == OUT_OF_TIME:
        raise PlanningTimeoutError(f'{what} ran out of time{after}')
