"""
Obstacle inflation by a robot radius, and the map the planner plans on.

Every cell whose centre lies within ``robot_radius_m / resolution`` cells
(Euclidean, centre to centre) of a blocked cell's centre becomes blocked, so
that the robot can then be planned as a point.  :func:`planning_grid` is the
one preparation of a raw map (cost layer, then inflation) that the node and
``aaco_plan`` share.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .costs import cost_layer
from .errors import InvalidConfigError
from .grid import GridMap

__all__ = ['inflate', 'inflate_mask', 'planning_grid']

# Slack on the squared-radius comparison, so a radius of exactly k cells
# includes the cells at distance k despite floating-point division.
_RADIUS_SLACK = 1e-9


def inflate_mask(blocked: NDArray[np.bool_], radius_cells: float) -> NDArray[np.bool_]:
    """
    Dilate a blocked mask by an exact Euclidean disk.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.  Not modified.
    radius_cells : float
        Disk radius [cells], >= 0.

    Returns
    -------
    ndarray of bool, shape (H, W)
        A new mask: True where a blocked cell's centre lies within
        ``radius_cells`` of the cell's centre.

    Notes
    -----
    A row pass finds, for every cell, the column distance ``dx`` to the
    nearest blocked cell in its own row; the cell at row offset ``dy`` is then
    within the disk exactly when ``dx**2 + dy**2 <= r**2``.  That is one
    vectorised comparison per row offset, ``O(H W r)`` in all.

    """
    blocked = np.asarray(blocked, dtype=bool)
    if not math.isfinite(radius_cells) or radius_cells < 0:
        raise InvalidConfigError(f'inflation radius must be finite and >= 0, got {radius_cells}')
    height, width = blocked.shape
    r2 = radius_cells * radius_cells + _RADIUS_SLACK
    reach = int(math.floor(math.sqrt(r2)))
    if reach < 1 or not blocked.any():
        return blocked.copy()
    reach = min(reach, max(height, width))
    cap = reach + 1
    cols = np.arange(width, dtype=np.int32)
    far = np.int32(width + cap + 1)
    last = np.where(blocked, cols, -far)
    np.maximum.accumulate(last, axis=1, out=last)
    following = np.where(blocked, cols, 2 * far)[:, ::-1]
    following = np.minimum.accumulate(following, axis=1)[:, ::-1]
    dx = np.minimum(cols - last, following - cols)
    np.minimum(dx, cap, out=dx)
    dx = dx.astype(np.int16 if cap < 32000 else np.int32)
    out = dx == 0
    for dy in range(0, reach + 1):
        limit = math.floor(math.sqrt(max(r2 - dy * dy, 0.0)))
        near = dx <= limit
        if dy == 0:
            out |= near
            continue
        if dy >= height:
            break
        out[dy:] |= near[:-dy]
        out[:-dy] |= near[dy:]
    return out


def inflate(grid: GridMap, robot_radius_m: float) -> GridMap:
    """
    Return ``grid`` with its obstacles inflated by ``robot_radius_m``.

    The geometry and the cost layer (``grid.cost``) are kept as they are:
    the cost layer is computed from the raw map (:func:`.costs.cost_layer`),
    before inflation, and newly blocked cells keep their cost.

    Parameters
    ----------
    grid : GridMap
        The map; not modified.
    robot_radius_m : float
        Robot radius [m], finite and >= 0.

    Raises
    ------
    InvalidConfigError
        If the radius is negative or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> g = GridMap(np.pad([[True]], 2), resolution_m=0.5)
    >>> int(inflate(g, 0.5).blocked.sum())   # the cell and its 4 neighbours
    5

    """
    try:
        radius = float(robot_radius_m)
    except (TypeError, ValueError):
        raise InvalidConfigError(f'robot_radius_m must be a number, got {robot_radius_m!r}') \
            from None
    if not math.isfinite(radius) or radius < 0:
        raise InvalidConfigError(f'robot_radius_m must be finite and >= 0, got {robot_radius_m}')
    return grid.with_blocked(inflate_mask(grid.blocked, radius / grid.resolution_m))


def planning_grid(raw: GridMap, robot_radius_m: float, inflation_radius_m: float,
                  cost_scaling_factor: float) -> GridMap:
    """
    Return the grid a plan runs on: the raw map with its cost layer, inflated.

    The cost layer (:func:`.costs.cost_layer`) is built when it has something
    to show: an inflation gradient (``inflation_radius_m >
    robot_radius_m``) or the map's own costs (``raw.cost``, e.g. a Nav2
    costmap's values below ``occupied_threshold``).  Otherwise the grid has
    no cost layer, and planning is length-only whatever ``cost_weight`` is.
    The obstacles are then inflated by ``robot_radius_m`` (:func:`inflate`).
    The node and ``aaco_plan`` both prepare their maps here.

    Parameters
    ----------
    raw : GridMap
        The map before inflation; not modified.
    robot_radius_m : float
        Robot radius [m], finite and >= 0.
    inflation_radius_m, cost_scaling_factor : float
        The gradient of :func:`.costs.inflation_cost` (Nav2's names) [m], [1/m].

    Returns
    -------
    GridMap
        Same geometry as ``raw``; ``cost`` is the cost layer or None.

    Raises
    ------
    InvalidConfigError
        If a radius or the scaling factor is negative or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> raw = GridMap(np.pad([[True]], 3), resolution_m=0.1)
    >>> planning_grid(raw, 0.1, 0.0, 3.0).cost is None
    True
    >>> grid = planning_grid(raw, 0.1, 0.25, 3.0)
    >>> int(grid.blocked.sum()), round(float(grid.cost[3, 5]), 4)
    (5, 0.7408)

    """
    if inflation_radius_m > robot_radius_m or raw.cost is not None:
        # The cost layer: the map's own costs (a Nav2 costmap) and the inflation gradient.
        cost = cost_layer(raw.blocked, raw.resolution_m, robot_radius_m, inflation_radius_m,
                          cost_scaling_factor, raw.cost)
        raw = raw.with_cost(cost)
    return inflate(raw, robot_radius_m)
