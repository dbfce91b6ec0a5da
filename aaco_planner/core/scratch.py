"""
Scratch arrays lent from plan to plan.

A plan on a large map fills arrays of hundreds of MB (the field's distances,
the colony's pheromone); fresh memory is paid in page faults on every plan
(0.1-0.5 s on 16 M cells on a busy VM).  A :class:`ScratchPool` keeps the
:class:`Scratch` sets of a :class:`~aaco_planner.core.planner.Planner` and lends
one to each plan that runs at a time, so plans on several threads never share one.
"""

from __future__ import annotations

from contextlib import contextmanager
import threading
from typing import Iterator

import numpy as np
from numpy.typing import DTypeLike, NDArray

__all__ = ['Scratch', 'ScratchPool']


class Scratch:
    """
    Named flat arrays kept from run to run, each grown when a run needs more.

    :meth:`array` hands out the first ``size`` values of the array of that
    name: what a field search or a colony run fills anew every time.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, NDArray] = {}

    @property
    def nbytes(self) -> int:
        """Bytes held."""
        return sum(a.nbytes for a in self._arrays.values())

    def array(self, name: str, size: int, dtype: DTypeLike, fill=None) -> NDArray:
        """Return ``size`` values of array ``name`` (of ``dtype``), all ``fill`` if given."""
        held = self._arrays.get(name)
        if held is None or held.size < size or held.dtype != np.dtype(dtype):
            held = self._arrays[name] = np.empty(size, dtype=dtype)
        out = held[:size]
        if fill is not None:
            out.fill(fill)
        return out


class ScratchPool:
    """:class:`Scratch` sets, one lent to each user at a time (a new one when none is free)."""

    def __init__(self) -> None:
        self._free: list[Scratch] = []
        self._lock = threading.Lock()

    @contextmanager
    def borrow(self) -> Iterator[Scratch]:
        """Lend a set for one run; it comes back when the run ends."""
        with self._lock:
            item = self._free.pop() if self._free else Scratch()
        try:
            yield item
        finally:
            with self._lock:
                self._free.append(item)

    @property
    def nbytes(self) -> int:
        """Bytes held by the sets not lent out."""
        with self._lock:
            return sum(item.nbytes for item in self._free)
