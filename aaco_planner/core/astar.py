"""
8-connected A* on a blocked mask.

Moves go to the 8 neighbours at cost 1 (straight) or sqrt(2) (diagonal); a
diagonal move needs both orthogonal cells it squeezes between to be free (no
corner cutting, the Moving AI rule).  The heuristic is the octile distance,
which is admissible and consistent for these costs, so the returned path is
optimal.
"""

from __future__ import annotations

import heapq
from itertools import count
import math
import time
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .errors import NoPathError, PlanningCancelledError

__all__ = ['astar', 'path_length', 'NEIGHBOUR_OFFSETS', 'STEP_COSTS']

SQRT2 = math.sqrt(2.0)

#: ``(d_row, d_col)`` of the 8 moves: 4 straight, then 4 diagonal.
NEIGHBOUR_OFFSETS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1),
                              (-1, -1), (-1, 1), (1, -1), (1, 1)], dtype=np.int64)
#: Cost of each move in :data:`NEIGHBOUR_OFFSETS` [cells].
STEP_COSTS = np.array([1.0] * 4 + [SQRT2] * 4)


def path_length(cells: NDArray[np.integer]) -> float:
    """Return the Euclidean length of a polyline of ``(row, col)`` cells [cells]."""
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    return float(np.hypot(*np.diff(cells, axis=0).T).sum())


def astar(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int], *,
          deadline: float | None = None,
          should_stop: Callable[[], bool] | None = None) -> tuple[NDArray[np.intp], float]:
    """
    Find a shortest 8-connected path without corner cutting.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.  Not modified.
    start, goal : tuple of int
        ``(row, col)`` cells, inside the grid and free.
    deadline : float, optional
        A ``time.perf_counter()`` value; past it the search gives up with
        :class:`NoPathError` (checked every few thousand expansions).
    should_stop : callable, optional
        Polled every few thousand expansions; when it returns True the search
        stops with :class:`PlanningCancelledError`.

    Returns
    -------
    cells : ndarray of intp, shape (N, 2)
        ``(row, col)`` from start to goal, both included.
    length : float
        Path cost [cells].

    Raises
    ------
    NoPathError
        When the goal cannot be reached (or the deadline passed).

    Notes
    -----
    The open set is a binary heap of ``(f, h, counter, cell)`` with lazy
    deletion: ties on f go to the cell nearer the goal, then first-in
    first-out by the counter, so cells are never compared.  The grid is
    padded with a blocked border so the inner loop needs no bounds checks.

    Examples
    --------
    >>> import numpy as np
    >>> cells, length = astar(np.zeros((3, 3), bool), (0, 0), (2, 2))
    >>> round(length, 4), len(cells)
    (2.8284, 3)

    """
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    stride = width + 2
    padded = np.ones((height + 2, stride), dtype=bool)
    padded[1:-1, 1:-1] = blocked
    free = (~padded).ravel().tolist()
    s = (start[0] + 1) * stride + start[1] + 1
    g_idx = (goal[0] + 1) * stride + goal[1] + 1
    if not (free[s] and free[g_idx]):
        raise NoPathError(f'start {tuple(start)} or goal {tuple(goal)} is blocked')
    goal_row, goal_col = divmod(g_idx, stride)
    n, e, w, so = -stride, 1, -1, stride
    straight = (n, so, w, e)
    # (offset, side_a, side_b): a diagonal needs both side cells free.
    diagonal = ((n + w, n, w), (n + e, n, e), (so + w, so, w), (so + e, so, e))
    diag_gain = SQRT2 - 2.0
    inf = math.inf
    size = len(free)
    # Flat lists, not dicts: indexing is the inner loop's main cost.
    g_cost = [inf] * size
    g_cost[s] = 0.0
    parent = [-1] * size
    # free and not yet closed; `free` itself stays as it is for the corner rule.
    open_ok = free[:]
    tie = count()
    row, col = divmod(s, stride)
    dr, dc = abs(row - goal_row), abs(col - goal_col)
    h0 = dr + dc + diag_gain * min(dr, dc)
    open_heap = [(h0, h0, next(tie), s)]
    heappush, heappop = heapq.heappush, heapq.heappop
    expansions = 0
    while open_heap:
        _, _, _, cur = heappop(open_heap)
        if not open_ok[cur]:
            continue  # a stale entry of a closed cell
        if cur == g_idx:
            break
        open_ok[cur] = False
        expansions += 1
        if not expansions & 4095:
            if deadline is not None and time.perf_counter() > deadline:
                raise NoPathError(f'A* ran out of time after {expansions} expansions')
            if should_stop is not None and should_stop():
                raise PlanningCancelledError(f'A* cancelled after {expansions} expansions')
        g_cur = g_cost[cur]
        g_straight = g_cur + 1.0
        g_diagonal = g_cur + SQRT2
        # Two loops, not one over (offset, cost, sides): this is the hot loop, and the
        # straight moves then skip the corner check and the tuple unpacking.
        for off in straight:
            nxt = cur + off
            if open_ok[nxt] and g_straight < g_cost[nxt]:
                g_cost[nxt] = g_straight
                parent[nxt] = cur
                row, col = divmod(nxt, stride)
                dr = row - goal_row if row > goal_row else goal_row - row
                dc = col - goal_col if col > goal_col else goal_col - col
                h = dr + dc + diag_gain * (dr if dr < dc else dc)
                heappush(open_heap, (g_straight + h, h, next(tie), nxt))
        for off, side_a, side_b in diagonal:
            nxt = cur + off
            if open_ok[nxt] and g_diagonal < g_cost[nxt] and free[cur + side_a] \
                    and free[cur + side_b]:
                g_cost[nxt] = g_diagonal
                parent[nxt] = cur
                row, col = divmod(nxt, stride)
                dr = row - goal_row if row > goal_row else goal_row - row
                dc = col - goal_col if col > goal_col else goal_col - col
                h = dr + dc + diag_gain * (dr if dr < dc else dc)
                heappush(open_heap, (g_diagonal + h, h, next(tie), nxt))
    else:
        raise NoPathError(f'no 8-connected path from {tuple(start)} to {tuple(goal)} '
                          f'({expansions} cells searched)')
    chain = []
    node = g_idx
    while node != -1:
        chain.append(node)
        node = parent[node]
    chain.reverse()
    flat = np.array(chain, dtype=np.intp)
    cells = np.stack([flat // stride - 1, flat % stride - 1], axis=1)
    return cells, float(g_cost[g_idx])
