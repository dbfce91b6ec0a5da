"""
The ends of a planned path: from cell-centre waypoints to the exact requested points.

The planner works on cells, so its waypoints are cell centres.  A request
names exact world points, which lie somewhere inside the start and goal
cells.  Appending them as extra segments leaves sub-cell "hooks" at both ends
(the first pose faces back towards the start cell's centre, the last-but-one
towards the goal cell's centre), and a controller that follows the path's
orientations starts by turning the wrong way.

:func:`path_with_exact_ends` instead *replaces* the first (last) cell-centre
waypoint by the exact start (goal) whenever the straight segment from the
exact point to the next waypoint touches no blocked cell, checked with
:func:`segment_cells`, an exact traversal for segments with arbitrary float
end points.  Only when that segment is not clear is the short hook kept: it
lies inside the start (goal) cell, which is free.  The node and ``aaco_plan``
both call it, so they return the same polyline and length for one request.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .grid import GridMap

__all__ = ['path_with_exact_ends', 'polyline_is_free', 'polyline_length_m', 'segment_cells',
           'segment_is_free_world']

#: Widening of every cell test [cells]: a segment that passes within this of
#: a cell counts as touching it, so rounding can only make the test stricter.
_TOUCH_MARGIN_CELLS = 1e-9


def segment_cells(a_cells: ArrayLike, b_cells: ArrayLike) -> NDArray[np.int64]:
    """
    Return every cell a closed segment touches, in continuous cell coordinates.

    Cell ``(row, col)`` is the closed square ``[col, col + 1] x [row, row + 1]``
    of the coordinates ``u = (x - origin_x) / resolution``, ``v = (y -
    origin_y) / resolution``.  A cell counts when the segment passes through
    it, runs along one of its edges or meets only one of its corners.

    Parameters
    ----------
    a_cells, b_cells : array_like of float, shape (2,)
        End points ``(u, v)`` [cells]; any finite floats.

    Returns
    -------
    ndarray of int64, shape (N, 2)
        ``(row, col)`` of the touched cells, each once (cells outside the
        map are included; the caller decides what they mean).

    Notes
    -----
    The segment is cut into its pieces over the column strips ``[c, c + 1]``
    it crosses; on each piece ``v`` runs over an interval ``[v_lo, v_hi]``
    and the rows touched are exactly ``ceil(v_lo) - 1 .. floor(v_hi)``.
    Both intervals are widened by a 1e-9-cell margin.

    Examples
    --------
    >>> segment_cells((0.5, 0.5), (1.5, 1.5)).tolist()  # through a shared corner
    [[0, 0], [1, 0], [0, 1], [1, 1]]

    """
    u0, v0 = (float(t) for t in np.asarray(a_cells, dtype=np.float64).reshape(2))
    u1, v1 = (float(t) for t in np.asarray(b_cells, dtype=np.float64).reshape(2))
    if not all(math.isfinite(t) for t in (u0, v0, u1, v1)):
        raise ValueError(f'segment end points must be finite, got {a_cells}, {b_cells}')
    eps = _TOUCH_MARGIN_CELLS
    u_lo, u_hi = min(u0, u1), max(u0, u1)
    cols = np.arange(math.ceil(u_lo - eps) - 1, math.floor(u_hi + eps) + 1, dtype=np.int64)
    # The u-interval of the segment inside each column strip (widened).
    left = np.maximum(cols.astype(np.float64), u_lo)
    right = np.minimum(cols.astype(np.float64) + 1.0, u_hi)
    keep = left <= right + 2.0 * eps
    cols, left, right = cols[keep], left[keep], right[keep]
    du = u1 - u0
    if abs(du) <= 0.0:
        v_a = np.full(len(cols), min(v0, v1))
        v_b = np.full(len(cols), max(v0, v1))
    else:
        slope = (v1 - v0) / du
        v_a = v0 + (np.clip(left, u_lo, u_hi) - u0) * slope
        v_b = v0 + (np.clip(right, u_lo, u_hi) - u0) * slope
    v_lo = np.minimum(v_a, v_b) - eps
    v_hi = np.maximum(v_a, v_b) + eps
    first_row = np.ceil(v_lo).astype(np.int64) - 1
    last_row = np.floor(v_hi).astype(np.int64)
    counts = np.maximum(last_row - first_row + 1, 0)
    rows = np.repeat(first_row, counts) + (
        np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts))
    return np.stack([rows, np.repeat(cols, counts)], axis=1)


def _to_cells(grid: GridMap, xy: ArrayLike) -> tuple[float, float]:
    """Return world ``(x, y)`` [m] in continuous cell coordinates ``(u, v)``."""
    x_m, y_m = (float(t) for t in np.asarray(xy, dtype=np.float64).reshape(2))
    return ((x_m - grid.origin_x_m) / grid.resolution_m,
            (y_m - grid.origin_y_m) / grid.resolution_m)


def segment_is_free_world(grid: GridMap, a_xy: ArrayLike, b_xy: ArrayLike) -> bool:
    """
    Return True when the world segment touches only free cells of ``grid``.

    Parameters
    ----------
    grid : GridMap
        The grid the path must stay clear on (the inflated one).
    a_xy, b_xy : array_like of float, shape (2,)
        World end points [m].

    Returns
    -------
    bool
        False when any touched cell (see :func:`segment_cells`) is blocked or
        outside the map.

    """
    cells = segment_cells(_to_cells(grid, a_xy), _to_cells(grid, b_xy))
    rows, cols = cells[:, 0], cells[:, 1]
    inside = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    if not inside.all():
        return False
    return not bool(grid.blocked[rows, cols].any())


def polyline_is_free(grid: GridMap, points_xy: ArrayLike) -> bool:
    """
    Return True when every segment of a world polyline touches only free cells.

    Parameters
    ----------
    grid : GridMap
        The inflated grid.
    points_xy : array_like of float, shape (N, 2)
        World points [m], e.g. the poses of a ``nav_msgs/Path``; a single
        point must lie in free cells only (all the cells its position
        touches).

    Returns
    -------
    bool
        False for no points, or when any segment (see
        :func:`segment_is_free_world`) touches a blocked or outside cell.

    """
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        return False
    if len(points) == 1:
        return segment_is_free_world(grid, points[0], points[0])
    return all(segment_is_free_world(grid, a, b) for a, b in zip(points[:-1], points[1:]))


def polyline_length_m(points_xy: ArrayLike) -> float:
    """Return the length of a world polyline [m] (0 for fewer than two points)."""
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def path_with_exact_ends(grid: GridMap, waypoints_xy: ArrayLike, start_xy: ArrayLike,
                         goal_xy: ArrayLike) -> NDArray[np.float64]:
    """
    Return the world polyline of a plan that starts and ends at the exact requested points.

    Parameters
    ----------
    grid : GridMap
        The grid the plan was made on (inflated); segments must stay clear on it.
    waypoints_xy : array_like of float, shape (K, 2)
        The plan's waypoints at cell centres [m] (``PlanResult.waypoints_world``),
        start first; ``K >= 1``.
    start_xy, goal_xy : array_like of float, shape (2,)
        The exact requested start and goal [m].

    Returns
    -------
    ndarray of float64, shape (M, 2)
        The polyline, without consecutive duplicates.  An exact end point is
        used only when it lies in the cell of the waypoint it stands for: a
        start that escaped from a blocked cell, or a goal moved to a free
        cell, keeps its cell centre.  It then *replaces* that waypoint when
        the segment to its neighbour touches no blocked cell, and is
        prepended (appended) as a segment inside its own free cell otherwise.

    Raises
    ------
    ValueError
        If there are no waypoints or a point is not finite.

    """
    points = np.asarray(waypoints_xy, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        raise ValueError('a plan has at least one waypoint')
    start = np.asarray(start_xy, dtype=np.float64).reshape(2)
    goal = np.asarray(goal_xy, dtype=np.float64).reshape(2)
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(start))
            and np.all(np.isfinite(goal))):
        raise ValueError('waypoints, start and goal must be finite')

    def same_cell(exact: NDArray[np.float64], centre: NDArray[np.float64]) -> bool:
        return grid.world_to_cell(*exact) == grid.world_to_cell(*centre)

    polyline = [p for p in points]
    if same_cell(start, polyline[0]):
        if len(polyline) > 1 and segment_is_free_world(grid, start, polyline[1]):
            polyline[0] = start
        else:
            polyline.insert(0, start)
    if same_cell(goal, points[-1]):
        if len(polyline) > 1 and segment_is_free_world(grid, polyline[-2], goal):
            polyline[-1] = goal
        else:
            polyline.append(goal)
    out = np.array(polyline, dtype=np.float64).reshape(-1, 2)
    if len(out) > 1:
        keep = np.ones(len(out), dtype=bool)
        keep[1:] = np.any(np.diff(out, axis=0) != 0.0, axis=1)
        out = out[keep]
    return out
