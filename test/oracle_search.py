"""
Pure-Python oracles of the compiled searches: yesterday's A* and a plain Dijkstra.

:func:`oracle_astar` is the pure-Python A* that ``aaco_planner.core.astar`` was
before its search became a numba kernel (8- and 16-connected, no corner
cutting, length costs only), kept here unchanged so the compiled kernel can be
checked against it.  :func:`reference_dijkstra` is a deliberately plain
Dijkstra over dicts and ``heapq`` that shares no code with either: it gives
the cost from one cell to every cell, with the cost layer and node mask of
``aaco_planner.core.field``.
"""

from __future__ import annotations

import heapq
from itertools import count
import math
import time
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from aaco_planner.core.errors import NoPathError, PlanningCancelledError

SQRT2 = math.sqrt(2.0)
SQRT5 = math.sqrt(5.0)


def _poll(expansions: int, deadline: float | None,
          should_stop: Callable[[], bool] | None) -> None:
    """Raise when the deadline has passed or a stop was requested."""
    if deadline is not None and time.perf_counter() > deadline:
        raise NoPathError(f'A* ran out of time after {expansions} expansions')
    if should_stop is not None and should_stop():
        raise PlanningCancelledError(f'A* cancelled after {expansions} expansions')


def oracle_astar(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int], *,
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
    >>> cells, length = oracle_astar(np.zeros((3, 3), bool), (0, 0), (2, 2))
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


def _moves(connectivity: int) -> list[tuple[int, int, list[tuple[int, int]]]]:
    """
    Return ``(d_row, d_col, cells that must be free)`` of every move.

    Written from the rules, not from the tables of the core: a diagonal needs
    its two side cells, a knight move ``(a, 2b)`` the cells ``(0, b)`` and
    ``(a, b)``, a knight move ``(2a, b)`` the cells ``(a, 0)`` and ``(a, b)``.
    """
    reach = 1 if connectivity == 8 else 2
    moves = []
    for dr in range(-reach, reach + 1):
        for dc in range(-reach, reach + 1):
            if not (dr or dc) or math.gcd(abs(dr), abs(dc)) != 1:
                continue
            sr, sc = (dr > 0) - (dr < 0), (dc > 0) - (dc < 0)
            if abs(dr) == 1 and abs(dc) == 1:
                need = [(dr, 0), (0, dc)]
            elif abs(dc) == 2:
                need = [(0, sc), (sr, sc)]
            elif abs(dr) == 2:
                need = [(sr, 0), (sr, sc)]
            else:
                need = []
            moves.append((dr, dc, need))
    assert len(moves) == connectivity
    return moves


def reference_dijkstra(blocked: np.ndarray, source, *, connectivity: int = 8,
                       cell_cost: np.ndarray | None = None, cost_weight: float = 0.0,
                       node_mask: np.ndarray | None = None,
                       crossed_in_mask: bool = False) -> np.ndarray:
    """
    Return the cheapest cost from ``source`` to every cell, ``inf`` where unreachable.

    A move of length L from a to b costs ``L * (1 + w * (cost[a] + cost[b]) / 2)``, a
    knight move the mean over a, b and the two cells it crosses;
    nodes are the free cells inside ``node_mask``; the side and crossed cells
    of a move need only be free, except that with ``crossed_in_mask`` the two
    cells a knight move crosses must be nodes too (the rule of
    ``cost_to_go(connectivity=16)``).
    """
    height, width = blocked.shape
    moves = _moves(connectivity)
    dist = np.full((height, width), math.inf)

    def is_node(r, c):
        return (0 <= r < height and 0 <= c < width and not blocked[r, c]
                and (node_mask is None or node_mask[r, c]))

    source = (int(source[0]), int(source[1]))
    if not is_node(*source):
        return dist
    best = {source: 0.0}
    heap = [(0.0, source)]
    done = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        dist[r, c] = d
        for dr, dc, need in moves:
            nr, nc = r + dr, c + dc
            if not is_node(nr, nc) or any(blocked[r + a, c + b] for a, b in need):
                continue
            if crossed_in_mask and abs(dr) + abs(dc) == 3 \
                    and not all(is_node(r + a, c + b) for a, b in need):
                continue
            step = math.hypot(dr, dc)
            if cell_cost is not None:
                passed = [(r, c), (nr, nc)]
                if abs(dr) + abs(dc) == 3:      # a knight move passes its two crossed cells
                    passed += [(r + a, c + b) for a, b in need]
                step *= 1.0 + cost_weight * sum(float(cell_cost[p]) for p in passed) / len(passed)
            nd = d + step
            if nd < best.get((nr, nc), math.inf):
                best[(nr, nc)] = nd
                heapq.heappush(heap, (nd, (nr, nc)))
    return dist


def path_cost(cells, *, cell_cost: np.ndarray | None = None, cost_weight: float = 0.0) -> float:
    """Return the cost of a path of ``(row, col)`` cells under the step-cost rule above."""
    cells = np.asarray(cells).reshape(-1, 2)
    total = 0.0
    for (r, c), (nr, nc) in zip(cells[:-1].tolist(), cells[1:].tolist()):
        step = math.hypot(nr - r, nc - c)
        if cell_cost is not None:
            passed = [(r, c), (nr, nc)]
            dr, dc = nr - r, nc - c
            if abs(dr) + abs(dc) == 3:          # a knight move: its two crossed cells too
                if abs(dc) == 2:
                    passed += [(r, c + dc // 2), (r + dr, c + dc // 2)]
                else:
                    passed += [(r + dr // 2, c), (r + dr // 2, c + dc)]
            step *= 1.0 + cost_weight * sum(float(cell_cost[p]) for p in passed) / len(passed)
        total += step
    return total


def rasterise16(blocked: np.ndarray, nodes) -> np.ndarray:
    """
    Return a path of 16-connected moves as 8-connected cells, by the rule of the 16-connected A*.

    A knight move from i to j crosses a (beside i, in its row or column) and
    b (diagonal to i).  It becomes i, a, j when the diagonal step a -> j has
    its other side cell (not b) free; else i, b, j when the diagonal i -> b
    has its other side cell (not a) free; else the straight steps i, a, b, j.
    Other moves are kept as they are.
    """
    height, width = blocked.shape

    def free(r, c):
        return 0 <= r < height and 0 <= c < width and not blocked[r, c]

    nodes = np.asarray(nodes).reshape(-1, 2).tolist()
    out = [tuple(nodes[0])]
    for (r, c), (nr, nc) in zip(nodes[:-1], nodes[1:]):
        dr, dc = nr - r, nc - c
        if abs(dr) + abs(dc) == 3:
            sr, sc = (dr > 0) - (dr < 0), (dc > 0) - (dc < 0)
            a = (r, c + sc) if abs(dc) == 2 else (r + sr, c)
            b = (r + sr, c + sc)
            # The side cells of a -> j are (a_row + sr, a_col) and (a_row, a_col + sc).
            a_sides = {(a[0] + sr, a[1]), (a[0], a[1] + sc)} - {b}
            i_sides = {(r + sr, c), (r, c + sc)} - {a}
            (a_other,), (i_other,) = a_sides, i_sides
            if free(*a_other):
                out.append(a)
            elif free(*i_other):
                out.append(b)
            else:
                out += [a, b]
        out.append((nr, nc))
    return np.array(out, dtype=np.intp)
