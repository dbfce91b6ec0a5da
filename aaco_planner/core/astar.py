"""
A* on a blocked mask: 8-connected (the paper's), or 16-connected (ours).

Moves go to the 8 neighbours at cost 1 (straight) or sqrt(2) (diagonal); a
diagonal move needs both orthogonal cells it squeezes between to be free (no
corner cutting, the Moving AI rule).  The heuristic is the octile distance,
which is admissible and consistent for these costs, so the returned path is
optimal.

With ``connectivity=16`` the 8 knight moves (1, 2) at cost sqrt(5) are added,
each allowed when the two cells it crosses are free (so every move passes the
exact line-of-sight test).  Its paths follow straight lines more closely,
which leaves smoothing better places to cut; they are returned rasterised to
8-connected cells so the colony can use them.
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

__all__ = ['astar', 'path_length', 'CONNECTIVITIES', 'NEIGHBOUR_OFFSETS', 'STEP_COSTS']

SQRT2 = math.sqrt(2.0)
SQRT5 = math.sqrt(5.0)
CONNECTIVITIES = (8, 16)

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


def _poll(expansions: int, deadline: float | None,
          should_stop: Callable[[], bool] | None) -> None:
    """Raise when the deadline has passed or a stop was requested."""
    if deadline is not None and time.perf_counter() > deadline:
        raise NoPathError(f'A* ran out of time after {expansions} expansions')
    if should_stop is not None and should_stop():
        raise PlanningCancelledError(f'A* cancelled after {expansions} expansions')


def astar(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int], *,
          deadline: float | None = None,
          should_stop: Callable[[], bool] | None = None,
          connectivity: int = 8) -> tuple[NDArray[np.intp], float]:
    """
    Find a shortest 8-connected (or 16-connected) path without corner cutting.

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
    connectivity : {8, 16}
        8 (the paper's moves) or 16 (knight moves too; see the module notes).

    Returns
    -------
    cells : ndarray of intp, shape (N, 2)
        ``(row, col)`` from start to goal, both included; 8-connected steps
        (a knight move is returned as the three straight steps through the
        two cells it crosses).
    length : float
        Path cost [cells] over the moves searched (for 16: knight moves at
        sqrt(5), so at most the rasterised cells' length).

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
    if connectivity == 16:
        return _astar16(np.asarray(blocked, dtype=bool), start, goal, deadline, should_stop)
    if connectivity != 8:
        raise ValueError(f'connectivity must be 8 or 16, got {connectivity!r}')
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
            _poll(expansions, deadline, should_stop)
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


def _astar16(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int],
             deadline: float | None,
             should_stop: Callable[[], bool] | None) -> tuple[NDArray[np.intp], float]:
    """16-connected A*; see :func:`astar` (not its hot path, so one generic move loop)."""
    height, width = blocked.shape
    pad = 2  # knight moves reach two cells out
    stride = width + 2 * pad
    padded = np.ones((height + 2 * pad, stride), dtype=bool)
    padded[pad:-pad, pad:-pad] = blocked
    free = (~padded).ravel().tolist()
    s = (start[0] + pad) * stride + start[1] + pad
    g_idx = (goal[0] + pad) * stride + goal[1] + pad
    if not (free[s] and free[g_idx]):
        raise NoPathError(f'start {tuple(start)} or goal {tuple(goal)} is blocked')
    # Heuristic: the obstacle-free 16-connected distance (a metric, so consistent):
    # knight moves while the offset is at least twice as long one way, then diagonals.
    rows, cols = np.divmod(np.arange(padded.size), stride)
    d_row = np.abs(rows - (goal[0] + pad))
    d_col = np.abs(cols - (goal[1] + pad))
    lo, hi = np.minimum(d_row, d_col), np.maximum(d_row, d_col)
    h_all = np.where(2 * lo <= hi, lo * SQRT5 + (hi - 2 * lo),
                     (hi - lo) * SQRT5 + (2 * lo - hi) * SQRT2).tolist()
    # (offset, cost, crossed cell a, crossed cell b); a straight move crosses nothing,
    # written as the cell itself (free).
    moves = []
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        moves.append((dr * stride + dc, 1.0, 0, 0))
    for dr in (-1, 1):
        for dc in (-1, 1):
            moves.append((dr * stride + dc, SQRT2, dr * stride, dc))
            # (dr, 2 dc) crosses (0, dc) then (dr, dc); (2 dr, dc) crosses (dr, 0), (dr, dc).
            moves.append((dr * stride + 2 * dc, SQRT5, dc, dr * stride + dc))
            moves.append((2 * dr * stride + dc, SQRT5, dr * stride, dr * stride + dc))
    inf = math.inf
    g_cost = [inf] * len(free)
    g_cost[s] = 0.0
    parent = [-1] * len(free)
    open_ok = free[:]
    tie = count()
    open_heap = [(h_all[s], h_all[s], next(tie), s)]
    heappush, heappop = heapq.heappush, heapq.heappop
    expansions = 0
    while open_heap:
        _, _, _, cur = heappop(open_heap)
        if not open_ok[cur]:
            continue
        if cur == g_idx:
            break
        open_ok[cur] = False
        expansions += 1
        if not expansions & 4095:
            _poll(expansions, deadline, should_stop)
        g_cur = g_cost[cur]
        for off, cost, cross_a, cross_b in moves:
            nxt = cur + off
            g_new = g_cur + cost
            if open_ok[nxt] and g_new < g_cost[nxt] and free[cur + cross_a] \
                    and free[cur + cross_b]:
                g_cost[nxt] = g_new
                parent[nxt] = cur
                h = h_all[nxt]
                heappush(open_heap, (g_new + h, h, next(tie), nxt))
    else:
        raise NoPathError(f'no 16-connected path from {tuple(start)} to {tuple(goal)} '
                          f'({expansions} cells searched)')
    crossed = {off: (a, b) for off, cost, a, b in moves if cost == SQRT5}
    chain = [g_idx]
    while parent[chain[-1]] != -1:
        node = chain[-1]
        prev = parent[node]
        if node - prev in crossed:
            # As 8-connected steps: a straight and a diagonal step where the diagonal's
            # other side cell is free too, else three straight steps through both
            # crossed cells.  Walking back, so the cells go in reverse.
            a, b = crossed[node - prev]
            if free[node - (b - a)]:
                chain.append(prev + a)
            elif free[prev + (b - a)]:
                chain.append(prev + b)
            else:
                chain += [prev + b, prev + a]
        chain.append(prev)
    chain.reverse()
    flat = np.array(chain, dtype=np.intp)
    cells = np.stack([flat // stride - pad, flat % stride - pad], axis=1)
    return cells, float(g_cost[g_idx])
