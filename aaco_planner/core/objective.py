"""
The path objective and the path metrics of cost-aware planning.

For a polyline of world points ``(x, y)`` [m] on a :class:`.grid.GridMap`:

- :func:`path_objective`: J = length + ``cost_weight`` * integral of cost ds
  + ``turn_weight`` * sum of |heading change|, the one objective A*,
  smoothing and the colony share;
- :func:`path_clearance`: the distance [m] from the path to the raw map's
  obstacle cells, sampled every 0.01 m;
- :func:`mean_inflation_cost`: the benchmark's measure of how close a path
  runs to obstacles, independent of the cost layer the planner used.
"""

from __future__ import annotations

import math
from typing import NamedTuple
import weakref

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .costs import inflation_cost
from .errors import InvalidConfigError
from .grid import GridMap
from .jit import kernel, register_warm_up
from .line_of_sight import kernel_array, segments_cost

__all__ = ['CLEARANCE_STEP_M', 'Objective', 'cell_path_objective', 'mean_inflation_cost',
           'path_clearance', 'path_objective']

#: Largest spacing [m] of the points at which clearance and the benchmark cost are measured.
CLEARANCE_STEP_M = 0.01

# Points may lie this far outside the map's rectangle [cells] (rounding of world coordinates).
_EDGE_SLACK_CELLS = 1e-9


class Objective(NamedTuple):
    """
    The objective J of a path and its parts, unweighted.

    Attributes
    ----------
    objective : float
        J = ``length_m + cost_weight * cost + turn_weight * turn`` [m].
    length_m : float
        Euclidean length [m].
    cost : float
        Integral of the cost layer along the path [m]: each cell's cost times
        the length of the path inside that cell; 0 without a cost layer.
    turn : float
        Sum of the absolute heading changes at the vertices [rad].

    """

    objective: float
    length_m: float
    cost: float
    turn: float


@kernel
def _grid_lines(x0, dx):
    """Return ``(count, first, step)``: the grid lines a move of ``dx`` from ``x0`` crosses."""
    if dx > 0.0:
        first = math.floor(x0) + 1.0
        return int(math.ceil(x0 + dx) - first), first, 1.0
    if dx < 0.0:
        first = math.ceil(x0) - 1.0
        return int(first - math.floor(x0 + dx)), first, -1.0
    return 0, 0.0, 0.0


@kernel
def _cost_integral(u, v, cost):
    """
    Integrate ``cost`` exactly along the polyline of cell coordinates ``(u, v)`` [cells].

    ``u`` is x / resolution from the origin (column direction) and ``v`` the
    same for y (row direction).  Every segment is cut where it crosses a grid
    line; each piece lies in one cell, found from the piece's midpoint, and
    adds that cell's cost times its length.  A piece running exactly along a
    grid line takes the cell above or to the right of it (floor).
    """
    height, width = cost.shape
    total = 0.0
    for i in range(len(u) - 1):
        u0 = u[i]
        v0 = v[i]
        du = u[i + 1] - u0
        dv = v[i + 1] - v0
        length = math.sqrt(du * du + dv * dv)
        if length == 0.0:
            continue
        # Next grid line crossed in x and in y, as a fraction t of the segment.
        nx, gx, sx = _grid_lines(u0, du)
        ny, gy, sy = _grid_lines(v0, dv)
        tx = (gx - u0) / du if nx > 0 else 2.0
        ty = (gy - v0) / dv if ny > 0 else 2.0
        t_prev = 0.0
        while True:
            t = min(tx, ty, 1.0)
            if t > t_prev:
                t_mid = 0.5 * (t_prev + t)
                col = min(max(int(math.floor(u0 + t_mid * du)), 0), width - 1)
                row = min(max(int(math.floor(v0 + t_mid * dv)), 0), height - 1)
                total += cost[row, col] * (t - t_prev) * length
                t_prev = t
            if t >= 1.0:
                break
            if tx <= ty:
                nx -= 1
                gx += sx
                tx = (gx - u0) / du if nx > 0 else 2.0
            else:
                ny -= 1
                gy += sy
                ty = (gy - v0) / dv if ny > 0 else 2.0
    return total


@kernel
def _row_obstacles(blocked):
    """
    Return the nearest blocked columns of each cell's row.

    ``before[r, c]`` is the last blocked column at or left of ``c``,
    ``after[r, c]`` the first at or right of it; -1 where there is none.
    """
    height, width = blocked.shape
    before = np.empty((height, width), np.int32)
    after = np.empty((height, width), np.int32)
    for r in range(height):
        last = -1
        for c in range(width):
            if blocked[r, c]:
                last = c
            before[r, c] = last
        last = -1
        for c in range(width - 1, -1, -1):
            if blocked[r, c]:
                last = c
            after[r, c] = last
    return before, after


@kernel
def _obstacle_distances(before, after, u, v, to_square):
    """
    Distance [cells] from each point ``(u, v)`` [cells] to the nearest blocked cell.

    To the cell's centre, or to its closed square when ``to_square``.  Per
    row the nearest blocked cell is the last one at or left of the point's
    column or the first one at or right of it (``before``, ``after`` from
    :func:`_row_obstacles`); rows are visited outwards from the point's row
    until the vertical distance alone exceeds the best found, so the answer
    is exact.  ``inf`` when nothing is blocked.
    """
    height, width = before.shape
    half = 0.5 if to_square else 0.0
    out = np.empty(len(u), np.float64)
    for i in range(len(u)):
        x = u[i]
        y = v[i]
        col = min(max(int(math.floor(x)), 0), width - 1)
        row0 = min(max(int(math.floor(y)), 0), height - 1)
        best2 = np.inf
        for step in (-1, 1):
            row = row0 if step < 0 else row0 + 1
            while 0 <= row < height:
                dy = max(abs(y - (row + 0.5)) - half, 0.0)
                if dy * dy >= best2:
                    break
                for candidate in (before[row, col], after[row, col]):
                    if candidate >= 0:
                        dx = max(abs(x - (candidate + 0.5)) - half, 0.0)
                        d2 = dx * dx + dy * dy
                        if d2 < best2:
                            best2 = d2
                row += step
        out[i] = math.sqrt(best2)
    return out


@register_warm_up
def _warm_up() -> None:
    u = np.array([0.5, 1.5])
    _cost_integral(u, u, np.zeros((2, 2), np.float32))
    _obstacle_distances(*_row_obstacles(np.eye(2, dtype=np.bool_)), u, u, False)


def _points(points_xy_m: ArrayLike) -> NDArray[np.float64]:
    """Return the path as a finite ``(N, 2)`` float64 array with N >= 1, or raise ValueError."""
    points = np.asarray(points_xy_m, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise ValueError(f'points_xy_m must have shape (N, 2) with N >= 1, got {points.shape}')
    if not np.isfinite(points).all():
        raise ValueError('points_xy_m must be finite')
    return points


def _weight(name: str, value: float) -> float:
    """Return a weight as a float, finite and >= 0, or raise InvalidConfigError naming it."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidConfigError(f'{name} must be a number, got {value!r}') from None
    if not (math.isfinite(number) and number >= 0.0):
        raise InvalidConfigError(f'{name} must be finite and >= 0, got {value}')
    return number


def _to_cells(points: NDArray[np.float64], grid: GridMap) -> tuple[NDArray, NDArray]:
    """Return the points' x and y in cells from the grid's origin (cell (r, c) is [c, c+1))."""
    return ((points[:, 0] - grid.origin_x_m) / grid.resolution_m,
            (points[:, 1] - grid.origin_y_m) / grid.resolution_m)


def _turn_rad(points: NDArray[np.float64]) -> float:
    """Return the sum of absolute heading changes [rad], ignoring repeated points."""
    steps = np.diff(points, axis=0)
    steps = steps[np.hypot(steps[:, 0], steps[:, 1]) > 0.0]
    if len(steps) < 2:
        return 0.0
    a, b = steps[:-1], steps[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    return float(np.abs(np.arctan2(cross, dot)).sum())


def path_objective(points_xy_m: ArrayLike, grid: GridMap, cost_weight: float,
                   turn_weight: float) -> Objective:
    """
    Return the objective J of a path and its parts.

    Parameters
    ----------
    points_xy_m : array_like of float, shape (N, 2)
        The path's vertices, world ``(x, y)`` [m], N >= 1, inside the map's
        rectangle.
    grid : GridMap
        The map whose ``cost`` layer is integrated (none: the cost part is 0).
    cost_weight : float
        Weight of the cost integral [m per m of full cost], >= 0.
    turn_weight : float
        Weight of turning [m/rad], >= 0.

    Returns
    -------
    Objective
        ``(objective, length_m, cost, turn)``: J = length_m + cost_weight *
        cost + turn_weight * turn [m].  With both weights 0, J is the length.

    Raises
    ------
    ValueError
        If the points are malformed or outside the map.
    InvalidConfigError
        If a weight is negative or not finite.

    Notes
    -----
    The cost integral is exact for the piecewise-constant cost layer: every
    segment is cut where it crosses a grid line and each piece adds its
    cell's cost times its length (a piece lying on a grid line counts for
    the cell above or to its right).  The turn at a vertex is the angle in
    [0, pi] between the incoming and outgoing segments; repeated points are
    skipped.

    Examples
    --------
    >>> import numpy as np
    >>> grid = GridMap(np.zeros((2, 2), bool), cost=[[0.0, 0.5], [0.0, 0.0]])
    >>> j = path_objective([(0.5, 0.5), (1.5, 0.5), (1.5, 1.5)], grid, 2.0, 1.0)
    >>> j.length_m, j.cost, round(j.turn, 6), round(j.objective, 6)
    (2.0, 0.5, 1.570796, 4.570796)

    """
    points = _points(points_xy_m)
    cost_w = _weight('cost_weight', cost_weight)
    turn_w = _weight('turn_weight', turn_weight)
    u, v = _to_cells(points, grid)
    outside = ((u < -_EDGE_SLACK_CELLS) | (u > grid.width + _EDGE_SLACK_CELLS)
               | (v < -_EDGE_SLACK_CELLS) | (v > grid.height + _EDGE_SLACK_CELLS))
    if outside.any():
        x, y = points[np.argmax(outside)]
        raise ValueError(f'path point ({x}, {y}) is outside the map')
    steps = np.diff(points, axis=0)
    length = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
    cost = 0.0
    if grid.cost is not None and len(points) > 1:
        cost_layer = kernel_array(grid.cost, np.float32)
        cost = float(_cost_integral(u, v, cost_layer)) * grid.resolution_m
    turn = _turn_rad(points)
    return Objective(length + cost_w * cost + turn_w * turn, length, cost, turn)


def cell_path_objective(cells: ArrayLike, cell_cost: NDArray[np.floating] | None,
                        cost_weight: float, turn_weight_cells: float) -> float:
    """
    Return J of a polyline of cell centres in cells: what :func:`path_objective` is in metres.

    ``length + cost_weight * integral of cell_cost + turn_weight_cells *
    turning`` [cells], with ``turn_weight_cells`` = turn_weight [m/rad] /
    resolution [m/cell]; the cost part is 0 when ``cell_cost`` is None or
    ``cost_weight`` is 0.  Cheap enough to rank many candidate paths (no
    :class:`GridMap` is built).
    """
    points = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    if len(points) < 2:
        return 0.0
    steps = np.diff(points, axis=0)
    total = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
    if cell_cost is not None and cost_weight > 0.0:
        ends = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        total += cost_weight * float(segments_cost(cell_cost, ends[:-1], ends[1:]).sum())
    if turn_weight_cells > 0.0:
        total += turn_weight_cells * _turn_rad(points)
    return total


def _samples(points: NDArray[np.float64],
             step_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Return points at most ``step_m`` apart along the path and their trapezoid weights [m].

    Every segment is cut into equal pieces of at most ``step_m``; the samples
    are the pieces' ends (so all vertices are among them).  A path of length
    0 gives its first point with weight 0.
    """
    steps = np.diff(points, axis=0)
    lengths = np.hypot(steps[:, 0], steps[:, 1])
    pieces = np.where(lengths > 0.0, np.ceil(lengths / step_m), 0).astype(np.int64)
    count = int(pieces.sum())
    if count == 0:
        return points[:1].copy(), np.zeros(1)
    segment = np.repeat(np.arange(len(steps)), pieces)
    first = np.cumsum(pieces) - pieces
    k = np.arange(count) - np.repeat(first, pieces) + 1
    t = k / pieces[segment]
    samples = np.empty((count + 1, 2))
    samples[0] = points[0]
    samples[1:] = points[segment] + t[:, None] * steps[segment]
    piece_m = lengths[segment] / pieces[segment]
    weights = np.zeros(count + 1)
    weights[:-1] += 0.5 * piece_m
    weights[1:] += 0.5 * piece_m
    return samples, weights


def _sampled_distances(points_xy_m: ArrayLike, raw_grid: GridMap, step_m: float,
                       to_square: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the obstacle distances [m] at the path's samples and the samples' weights [m]."""
    points = _points(points_xy_m)
    step = float(step_m)
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f'step_m must be finite and > 0, got {step_m}')
    samples, weights = _samples(points, step)
    u, v = _to_cells(samples, raw_grid)
    cells = _obstacle_distances(*_row_tables(raw_grid), u, v, bool(to_square))
    return cells * raw_grid.resolution_m, weights


# Per raw grid, the row tables of its obstacles: made once per map, not once per path.
_ROW_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _row_tables(raw_grid: GridMap) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    tables = _ROW_TABLES.get(raw_grid)
    if tables is None:
        tables = _row_obstacles(kernel_array(raw_grid.blocked, np.bool_))
        _ROW_TABLES[raw_grid] = tables
    return tables


def _mean(values: NDArray[np.float64], weights: NDArray[np.float64]) -> float:
    """Return the weighted mean, or the plain one when the weights are all 0."""
    total = float(weights.sum())
    if total == 0.0:
        return float(values.mean())
    if np.isinf(values).any():
        return math.inf
    return float((values * weights).sum() / total)


def path_clearance(points_xy_m: ArrayLike, raw_grid: GridMap, *,
                   step_m: float = CLEARANCE_STEP_M,
                   to_square: bool = False) -> tuple[float, float]:
    """
    Return the smallest and the mean distance from a path to the raw map's obstacle cells.

    Parameters
    ----------
    points_xy_m : array_like of float, shape (N, 2)
        The path's vertices, world ``(x, y)`` [m], N >= 1 (they may lie
        outside the map).
    raw_grid : GridMap
        The map before inflation; its blocked cells are the obstacles.
    step_m : float
        Largest spacing [m] of the points measured along the path.
    to_square : bool
        Measure to the nearest point of an obstacle cell's square instead of
        its centre.

    Returns
    -------
    min_m, mean_m : float
        The smallest distance [m] and its mean along the path (arc-length
        weighted, trapezoid rule); ``inf`` when the map has no obstacle.  A
        path of one point gives that point's distance twice.

    Notes
    -----
    By default "distance to an obstacle cell" is the Euclidean distance from
    a point of the path to the *centre* of the nearest blocked cell, the
    measure of :func:`.inflation.inflate` and of Nav2's inflation layer: a
    path along the boundary of the map inflated by ``robot_radius`` has a
    clearance of about ``robot_radius``.  The distance to the cell's square
    is smaller by between half a cell and half a cell's diagonal.  Each
    segment is measured at its ends and at points at most ``step_m`` apart;
    each distance is exact, so the smallest is within ``step_m**2 / (8 d)``
    (about 0.04 mm at d = 0.3 m) of the true minimum along a straight
    segment.

    Examples
    --------
    >>> import numpy as np
    >>> raw = GridMap(np.array([[True, False, False, False]]), resolution_m=1.0)
    >>> [round(d, 9) for d in path_clearance([(1.5, 0.5), (3.5, 0.5)], raw)]
    [1.0, 2.0]
    >>> [round(d, 9) for d in path_clearance([(1.5, 0.5), (3.5, 0.5)], raw, to_square=True)]
    [0.5, 1.5]

    """
    distances, weights = _sampled_distances(points_xy_m, raw_grid, step_m, to_square)
    return float(distances.min()), _mean(distances, weights)


def mean_inflation_cost(points_xy_m: ArrayLike, raw_grid: GridMap, robot_radius_m: float,
                        inflation_radius_m: float, cost_scaling_factor: float, *,
                        step_m: float = CLEARANCE_STEP_M) -> float:
    """
    Return the mean inflation cost along a path, the benchmark's closeness measure.

    Parameters
    ----------
    points_xy_m : array_like of float, shape (N, 2)
        The path's vertices, world ``(x, y)`` [m], N >= 1.
    raw_grid : GridMap
        The map before inflation.
    robot_radius_m, inflation_radius_m, cost_scaling_factor : float
        As in :func:`.costs.inflation_cost`.
    step_m : float
        Largest spacing [m] of the measured points along the path.

    Returns
    -------
    float
        :func:`.costs.inflation_cost` of the distance to the nearest obstacle
        cell's centre (as in :func:`path_clearance`) at points at most
        ``step_m`` apart, averaged along the path (arc-length weighted,
        trapezoid rule), in [0, 1).

    """
    distances, weights = _sampled_distances(points_xy_m, raw_grid, step_m, False)
    cost = inflation_cost(distances, robot_radius_m, inflation_radius_m,
                          cost_scaling_factor).astype(np.float64)
    return _mean(cost, weights)
