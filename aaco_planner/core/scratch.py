"""
Scratch arrays lent from plan to plan.

A plan on a large map fills arrays of hundreds of MB (the field's distances,
the colony's pheromone); fresh memory is paid in page faults on every plan
(0.1-0.5 s on 16 M cells on a busy VM).  A :class:`ScratchPool` keeps the sets
of a :class:`~aaco_planner.core.planner.Planner` and lends one to each plan that
runs at a time, so plans on several threads never share one.
"""

from __future__ import annotations

from contextlib import contextmanager
import threading
from typing import Callable, Generic, Iterator, TypeVar

import numpy as np
from numpy.typing import DTypeLike, NDArray

__all__ = ['ScratchPool', 'grown']

T = TypeVar('T')


def grown(buffer: NDArray, size: int, dtype: DTypeLike) -> NDArray:
    """Return ``buffer`` if it holds ``size`` values, else a new, larger empty one."""
    if buffer.size >= size:
        return buffer
    return np.empty(size, dtype=dtype)


class ScratchPool(Generic[T]):
    """
    Scratch sets made by ``factory``, one lent to each user at a time.

    Parameters
    ----------
    factory : callable
        Makes a new set when none is free.

    """

    def __init__(self, factory: Callable[[], T]) -> None:
        self._factory = factory
        self._free: list[T] = []
        self._lock = threading.Lock()

    @contextmanager
    def borrow(self) -> Iterator[T]:
        """Lend a set for one run; it comes back when the run ends."""
        with self._lock:
            item = self._free.pop() if self._free else self._factory()
        try:
            yield item
        finally:
            with self._lock:
                self._free.append(item)

    @property
    def nbytes(self) -> int:
        """Bytes held by the sets not lent out (those with an ``nbytes``)."""
        with self._lock:
            return sum(getattr(item, 'nbytes', 0) for item in self._free)
