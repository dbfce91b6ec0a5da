"""
Peer grid planners run beside ours, each behind a guarded import.

Every peer takes ``(blocked, start, goal)`` with ``(row, col)`` cells and
returns the ``(N, 2)`` cell path or None.  :func:`path_stats` measures any
cell path by our rules: length (1 per straight step, sqrt(2) per diagonal),
diagonal steps that cut a corner (a side cell blocked: forbidden for us and in
the Moving AI rules), and steps that are not 8-neighbour moves or enter a
blocked cell.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['Peer', 'available_peers', 'missing_peers', 'path_stats', 'polyline_stats',
           'PathStats', 'theta_star']


class Peer(NamedTuple):
    """A peer planner."""

    name: str
    diagonal_rule: str
    run: Callable[[NDArray[np.bool_], tuple[int, int], tuple[int, int]], NDArray | None]
    max_cells: int
    #: True when the peer returns any-angle waypoints instead of unit steps.
    any_angle: bool = False


class PathStats(NamedTuple):
    """Our measurement of a cell path."""

    length_cells: float
    corner_cuts: int
    bad_steps: int
    endpoints_ok: bool


def path_stats(blocked: NDArray[np.bool_], cells: NDArray, start: tuple[int, int],
               goal: tuple[int, int]) -> PathStats:
    """Measure a cell path by our rules (see the module docstring)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    d = np.diff(cells, axis=0)
    unit = (np.abs(d).max(axis=1) == 1) if len(d) else np.zeros(0, dtype=bool)
    inside = blocked[cells[:, 0], cells[:, 1]]
    bad = int((~unit).sum() + inside.sum())
    diag = unit & (d[:, 0] != 0) & (d[:, 1] != 0)
    a = cells[:-1][diag]
    dd = d[diag]
    cuts = blocked[a[:, 0] + dd[:, 0], a[:, 1]] | blocked[a[:, 0], a[:, 1] + dd[:, 1]]
    length = float(np.hypot(d[:, 0], d[:, 1]).sum())
    ends = (len(cells) > 0 and tuple(cells[0]) == tuple(start)
            and tuple(cells[-1]) == tuple(goal))
    return PathStats(length, int(cuts.sum()), bad, bool(ends))


def polyline_stats(blocked: NDArray[np.bool_], points: NDArray, start: tuple[int, int],
                   goal: tuple[int, int]) -> PathStats:
    """
    Measure a waypoint path between cell centres.

    ``bad_steps`` counts segments that fail the strict exact test (a touched
    blocked cell, corners counting); ``corner_cuts`` is 0, as the strict test
    covers them.
    """
    from aaco_planner.core.line_of_sight import segments_clear
    points = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    d = np.diff(points, axis=0)
    bad = int((~segments_clear(blocked, points[:-1], points[1:])).sum()) if len(d) else 0
    ends = (len(points) > 0 and tuple(points[0]) == tuple(start)
            and tuple(points[-1]) == tuple(goal))
    return PathStats(float(np.hypot(d[:, 0], d[:, 1]).sum()), 0, bad, bool(ends))


def theta_star(blocked: NDArray[np.bool_], start: tuple[int, int],
               goal: tuple[int, int]) -> NDArray[np.intp] | None:
    """
    Return Theta* waypoints (``(K, 2)`` cells) or None: written here for comparison.

    Basic Theta* (Nash et al., 2007): A* over the 8-grid without corner
    cutting, Euclidean heuristic, and on each relaxation the parent of the
    expanded cell is tried first when it sees the neighbour under the strict
    exact test (``aaco_planner.core.line_of_sight.segment_is_clear``).
    """
    import heapq
    from aaco_planner.core.line_of_sight import segment_is_clear
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    start, goal = tuple(start), tuple(goal)
    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    counter = 0
    heap = [(math.dist(start, goal), counter, start)]
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]
    while heap:
        _, _, s = heapq.heappop(heap)
        if s in closed:
            continue
        if s == goal:
            chain = [goal]
            while chain[-1] != start:
                chain.append(parent[chain[-1]])
            return np.array(chain[::-1], dtype=np.intp)
        closed.add(s)
        r, c = s
        for dr, dc in moves:
            n = (r + dr, c + dc)
            if not (0 <= n[0] < height and 0 <= n[1] < width) or blocked[n] or n in closed:
                continue
            if dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]):
                continue
            p = parent[s]
            if p != s and segment_is_clear(blocked, p, n):
                cand, via = g[p] + math.dist(p, n), p
            else:
                cand, via = g[s] + math.dist(s, n), s
            if cand < g.get(n, math.inf) - 1e-12:
                g[n] = cand
                parent[n] = via
                counter += 1
                heapq.heappush(heap, (cand + math.dist(n, goal), counter, n))
    return None


def _theta():
    return Peer('Theta* (ours, written here)',
                'any-angle: waypoints at cell centres; expansion on the 8-grid without corner '
                'cutting; a parent shortcut must pass the strict exact test; pure Python, '
                'maps up to 200k cells', theta_star, 200_000, True)


def _pyastar2d():
    import pyastar2d

    def run(blocked, start, goal):
        weights = np.where(blocked, np.inf, 1.0).astype(np.float32)
        path = pyastar2d.astar_path(weights, tuple(start), tuple(goal), allow_diagonal=True)
        return None if path is None else np.asarray(path)

    return Peer('pyastar2d (allow_diagonal)',
                'diagonal moves allowed whenever the target cell is free (corners may be cut); '
                'a move costs the entered cell\'s weight, 1 for straight and diagonal alike',
                run, 10**8)


def _skimage():
    from skimage.graph import route_through_array

    def run(blocked, start, goal):
        costs = np.where(blocked, np.inf, 1.0)
        try:
            path, _ = route_through_array(costs, tuple(start), tuple(goal),
                                          fully_connected=True, geometric=True)
        except ValueError:
            return None
        return np.asarray(path)

    return Peer('scikit-image route_through_array (MCP, geometric)',
                'fully connected (8 neighbours), a diagonal costs sqrt(2) x the mean of the two '
                'cells\' costs; side cells are not checked (corners may be cut)', run, 10**8)


def _pathfinding():
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid
    from pathfinding.finder.a_star import AStarFinder

    def run(blocked, start, goal):
        grid = Grid(matrix=np.where(blocked, 0, 1).tolist())
        finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)
        path, _ = finder.find_path(grid.node(start[1], start[0]), grid.node(goal[1], goal[0]),
                                   grid)
        if not path:
            return None
        return np.array([(node.y, node.x) for node in path])

    return Peer('pathfinding AStarFinder (only_when_no_obstacle)',
                'diagonal only when both side cells are free (no corner cutting, our rule); '
                'octile costs; pure Python, so only run on maps up to 200k cells',
                run, 200_000)


def _ours_astar():
    from aaco_planner.core.astar import astar

    def run(blocked, start, goal):
        cells, _ = astar(blocked, tuple(start), tuple(goal))
        return np.asarray(cells)

    return Peer('aaco_planner.core.astar (ours)',
                'diagonal only when both side cells are free (no corner cutting); octile costs',
                run, 10**8)


_FACTORIES = {'pyastar2d': _pyastar2d, 'scikit-image': _skimage, 'pathfinding': _pathfinding,
              'ours': _ours_astar, 'theta*': _theta}
_MISSING: dict[str, str] = {}


def available_peers() -> list[Peer]:
    """Return the peers whose packages import; record the others in :func:`missing_peers`."""
    out = []
    for name, factory in _FACTORIES.items():
        try:
            out.append(factory())
        except ImportError as exc:
            _MISSING[name] = f'{name} skipped: {exc}'
    return out


def missing_peers() -> list[str]:
    """Return one message per peer that could not be imported."""
    return list(_MISSING.values())
