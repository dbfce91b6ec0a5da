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

from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['Peer', 'available_peers', 'missing_peers', 'path_stats', 'PathStats']


class Peer(NamedTuple):
    """A peer planner."""

    name: str
    diagonal_rule: str
    run: Callable[[NDArray[np.bool_], tuple[int, int], tuple[int, int]], NDArray | None]
    max_cells: int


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
              'ours': _ours_astar}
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
