"""
The cost layer: a float per cell in [0, 1) that the planner adds to length.

Two sources, the larger of which counts per cell (:func:`cost_layer`):

- the map's own values below ``occupied_threshold``, so that a Nav2 global
  costmap published as ``nav_msgs/OccupancyGrid`` (0 free, 1..98 inflation
  gradient, 99 inscribed, 100 lethal, -1 unknown) can be planned on as it is
  (:func:`cost_from_occupancy`);
- an inflation gradient from an exact Euclidean distance transform of the raw
  map's obstacles with the meaning and names of Nav2's inflation layer,
  ``inflation_radius`` [m] and ``cost_scaling_factor`` [1/m]
  (:func:`distance_to_obstacles`, :func:`inflation_cost`).

Distances are between cell centres, as in :mod:`.inflation` and in Nav2's
inflation layer, so "blocked after inflation by ``robot_radius``" and "cost
at distance ``< robot_radius``" describe the same cells.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidConfigError, InvalidMapError
from .jit import kernel, register_warm_up
from .line_of_sight import derived_of_immutable, kernel_array

__all__ = ['MAX_COST', 'DEFAULT_OCCUPIED_THRESHOLD', 'cost_from_occupancy', 'cost_layer',
           'distance_to_obstacles', 'inflation_cost', 'padded_cost_layer']

#: The largest float32 below 1: the cost of cells inside the robot radius.
MAX_COST = float(np.nextafter(np.float32(1.0), np.float32(0.0)))
#: OccupancyGrid values at or above it are obstacles: map_server's occupied_thresh 0.65 on
#: the 0..100 scale.  The one place of this default (here, as grid.py imports this module).
DEFAULT_OCCUPIED_THRESHOLD = 65

# A cell exactly at the inflation radius (e.g. 11 cells x 0.05 m = 0.55 m) is
# inside it despite the rounding of ``cells * resolution``.
_REACH_SLACK_M = 1e-9


@kernel
def _squared_edt(blocked):
    """
    Squared Euclidean distance [cells**2] from each cell centre to the nearest blocked centre.

    Two separable passes (Felzenszwalb and Huttenlocher 2012): per column the
    distance to the nearest blocked cell of that column, then per row the
    lower envelope of the parabolas ``(x - q)**2 + g(q)**2``.  All distances
    are integers, so float64 holds them exactly.
    """
    height, width = blocked.shape
    inf = np.inf
    g2 = np.empty((height, width), np.float64)
    # Column pass, row by row so that memory is read in order: the distance
    # to the last blocked cell below, then to the next one above.
    last = np.full(width, -1, np.int64)
    for r in range(height):
        for c in range(width):
            if blocked[r, c]:
                last[c] = r
                g2[r, c] = 0.0
            elif last[c] >= 0:
                g2[r, c] = r - last[c]
            else:
                g2[r, c] = inf
    for c in range(width):
        last[c] = -1
    for r in range(height - 1, -1, -1):
        for c in range(width):
            if blocked[r, c]:
                last[c] = r
            elif last[c] >= 0 and last[c] - r < g2[r, c]:
                g2[r, c] = last[c] - r
    for r in range(height):
        for c in range(width):
            g2[r, c] = g2[r, c] * g2[r, c]
    out = np.empty((height, width), np.float64)
    sites = np.empty(width, np.int64)
    bounds = np.empty(width + 1, np.float64)
    for r in range(height):
        f = g2[r]
        k = -1
        for q in range(width):
            fq = f[q]
            if fq == inf:
                continue
            if k < 0:
                k = 0
                sites[0] = q
                bounds[0] = -inf
                bounds[1] = inf
                continue
            while True:
                p = sites[k]
                s = ((fq + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
                if s <= bounds[k]:
                    k -= 1  # bounds[0] is -inf, so k never drops below 0
                else:
                    break
            k += 1
            sites[k] = q
            bounds[k] = s
            bounds[k + 1] = inf
        if k < 0:
            for q in range(width):
                out[r, q] = inf
            continue
        j = 0
        for q in range(width):
            while bounds[j + 1] < q:
                j += 1
            d = q - sites[j]
            out[r, q] = d * d + f[sites[j]]
    return out


@kernel
def _inflation_layer(squared_cells, resolution_m, robot_radius_m, inflation_radius_m,
                     cost_scaling_factor, max_cost):
    """Return :func:`inflation_cost` of ``sqrt(squared_cells) * resolution_m`` as float32."""
    height, width = squared_cells.shape
    out = np.zeros((height, width), np.float32)
    reach = inflation_radius_m + _REACH_SLACK_M
    for r in range(height):
        for c in range(width):
            d = math.sqrt(squared_cells[r, c]) * resolution_m
            if d < robot_radius_m:
                out[r, c] = max_cost
            elif d <= reach:
                out[r, c] = min(math.exp(-cost_scaling_factor * (d - robot_radius_m)), max_cost)
    return out


@register_warm_up
def _warm_up() -> None:
    squared = _squared_edt(np.array([[True, False], [False, False]]))
    _inflation_layer(squared, 1.0, 0.5, 1.5, 3.0, MAX_COST)


def distance_to_obstacles(blocked: ArrayLike) -> NDArray[np.float64]:
    """
    Return the exact Euclidean distance transform of a blocked mask.

    Parameters
    ----------
    blocked : array_like of bool, shape (H, W)
        True where blocked.  Not modified.

    Returns
    -------
    ndarray of float64, shape (H, W)
        Distance [cells] from each cell's centre to the nearest blocked cell's
        centre: 0 on blocked cells, ``inf`` everywhere when none is blocked.

    Examples
    --------
    >>> distance_to_obstacles([[True, False, False]]).tolist()
    [[0.0, 1.0, 2.0]]

    """
    blocked = np.asarray(blocked, dtype=bool)
    if blocked.ndim != 2:
        raise InvalidMapError(f'blocked must be a 2-D array, got shape {blocked.shape}')
    if blocked.size == 0:
        return np.zeros(blocked.shape, dtype=np.float64)
    return np.sqrt(_squared_edt(kernel_array(blocked, np.bool_)))


def _check_number(name: str, value: float) -> float:
    """Return ``value`` as a float, finite and >= 0, or raise InvalidConfigError naming it."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidConfigError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(number) or number < 0.0:
        raise InvalidConfigError(f'{name} must be finite and >= 0, got {value}')
    return number


def inflation_cost(distance_m: ArrayLike, robot_radius_m: float, inflation_radius_m: float,
                   cost_scaling_factor: float) -> NDArray[np.float32]:
    """
    Apply Nav2's inflation-layer cost to distances from the nearest obstacle.

    Parameters
    ----------
    distance_m : array_like of float
        Distance [m] to the nearest obstacle (cell centre to cell centre for a
        grid), ``>= 0``; ``inf`` means no obstacle.
    robot_radius_m : float
        Inscribed robot radius [m], >= 0.
    inflation_radius_m : float
        Distance [m] beyond which the cost is 0, >= 0.
    cost_scaling_factor : float
        Decay rate [1/m] of the cost, >= 0.

    Returns
    -------
    ndarray of float32, same shape as ``distance_m``
        ``exp(-cost_scaling_factor * (d - robot_radius_m))`` for
        ``robot_radius_m <= d <= inflation_radius_m`` (+ 1 nm for rounding),
        0 for larger ``d``, and
        :data:`MAX_COST` (the largest float32 below 1) for ``d`` below the
        robot radius, where the cell is blocked after inflation anyway.  Every
        value is in [0, 1): a value that would round to 1 is :data:`MAX_COST`.
        With ``inflation_radius_m <= robot_radius_m`` there is no gradient.

    Raises
    ------
    InvalidConfigError
        If a radius or the scaling factor is negative or not finite.
    ValueError
        If a distance is negative or NaN.

    Examples
    --------
    >>> cost = inflation_cost([0.1, 0.3, 0.5, 0.7], 0.3, 0.55, 3.0)
    >>> [round(float(c), 4) for c in cost], bool(cost.max() < 1.0)
    ([1.0, 1.0, 0.5488, 0.0], True)

    """
    robot = _check_number('robot_radius_m', robot_radius_m)
    reach = _check_number('inflation_radius_m', inflation_radius_m)
    scale = _check_number('cost_scaling_factor', cost_scaling_factor)
    d = np.asarray(distance_m, dtype=np.float64)
    valid = d >= 0.0  # False for NaN
    if not valid.all():
        raise ValueError(f'distances must be >= 0, found {d[~valid].flat[0]}')
    with np.errstate(over='ignore', under='ignore'):
        decay = np.exp(-scale * (d - robot))
    cost = np.where(d < robot, MAX_COST,
                    np.where(d <= reach + _REACH_SLACK_M, np.minimum(decay, MAX_COST), 0.0))
    return cost.astype(np.float32)


def cost_from_occupancy(
        values: ArrayLike,
        occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD) -> NDArray[np.float32]:
    """
    Read OccupancyGrid values below the occupied threshold as a cost.

    Parameters
    ----------
    values : array_like of int
        Occupancy values, ``-1`` unknown or ``0..100``, any shape.
    occupied_threshold : int
        Values ``>= occupied_threshold`` are blocked (1..100).

    Returns
    -------
    ndarray of float32, same shape
        ``value / occupied_threshold`` for ``0 <= value < occupied_threshold``
        (so strictly below 1), and 0 for unknown and blocked cells, whose
        blocking is decided elsewhere (:func:`.grid.occupancy_to_blocked`).

    Notes
    -----
    A Nav2 global costmap published as OccupancyGrid maps its costs 0..252
    onto 0..98 (99 inscribed, 100 lethal); with ``occupied_threshold`` 99
    the inscribed cells are blocked and the gradient becomes a cost up to
    98 / 99.

    Examples
    --------
    >>> cost_from_occupancy([-1, 0, 25, 50, 100], occupied_threshold=100).tolist()
    [0.0, 0.0, 0.25, 0.5, 0.0]

    """
    threshold = int(occupied_threshold)
    if not 1 <= threshold <= 100:
        raise InvalidConfigError(f'occupied_threshold must be in 1..100, got {occupied_threshold}')
    values = np.asarray(values)
    graded = (values >= 0) & (values < threshold)
    cost = np.where(graded, values.astype(np.float64) / threshold, 0.0)
    return np.minimum(cost, MAX_COST).astype(np.float32)


def cost_layer(raw_blocked: ArrayLike, resolution_m: float, robot_radius_m: float,
               inflation_radius_m: float, cost_scaling_factor: float,
               occupancy_cost: ArrayLike | None = None) -> NDArray[np.float32]:
    """
    Return the planner's cost layer: the larger of the inflation gradient and the map's costs.

    Parameters
    ----------
    raw_blocked : array_like of bool, shape (H, W)
        The map's obstacles before inflation.  Not modified.
    resolution_m : float
        Cell size [m/cell], > 0.
    robot_radius_m, inflation_radius_m, cost_scaling_factor : float
        As in :func:`inflation_cost`.  With ``inflation_radius_m <=
        robot_radius_m`` the gradient is off and no distance transform is
        computed; only the map's own costs remain.
    occupancy_cost : array_like of float, shape (H, W), optional
        The map's own costs in [0, 1), e.g. ``GridMap.cost`` as filled by
        :meth:`.grid.GridMap.from_occupancy` (:func:`cost_from_occupancy`).

    Returns
    -------
    ndarray of float32, shape (H, W)
        Per cell the larger of the two layers, in [0, 1).

    Examples
    --------
    The usual pipeline for a map_server map or a costmap (both sources)::

        raw = GridMap.from_occupancy(data, w, h, res)
        cost = cost_layer(raw.blocked, raw.resolution_m, 0.3, 0.55, 3.0, raw.cost)
        grid = inflate(raw.with_cost(cost), robot_radius_m=0.3)

    """
    blocked = np.asarray(raw_blocked, dtype=bool)
    if blocked.ndim != 2:
        raise InvalidMapError(f'raw_blocked must be a 2-D array, got shape {blocked.shape}')
    try:
        resolution = float(resolution_m)
    except (TypeError, ValueError):
        raise InvalidConfigError(f'resolution_m must be a number, got {resolution_m!r}') \
            from None
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise InvalidConfigError(f'resolution_m must be finite and > 0, got {resolution_m}')
    robot = _check_number('robot_radius_m', robot_radius_m)
    reach = _check_number('inflation_radius_m', inflation_radius_m)
    scale = _check_number('cost_scaling_factor', cost_scaling_factor)
    if reach > robot and blocked.any():
        # One pass from the squared transform: no float64 temporaries of the map's size.
        layer = _inflation_layer(_squared_edt(kernel_array(blocked, np.bool_)), resolution,
                                 robot, reach, scale, MAX_COST)
    else:
        layer = np.zeros(blocked.shape, dtype=np.float32)
    if occupancy_cost is not None:
        given = np.asarray(occupancy_cost, dtype=np.float32)
        if given.shape != blocked.shape:
            raise InvalidMapError(
                f'occupancy_cost shape {given.shape} != raw_blocked shape {blocked.shape}')
        if given.size and not ((given >= 0.0) & (given < 1.0)).all():
            raise InvalidMapError('occupancy_cost must be finite and in [0, 1)')
        np.maximum(layer, given, out=layer)
    return layer


def padded_cost_layer(cell_cost, cost_weight: float, shape: tuple[int, int],
                      pad: int) -> tuple[NDArray[np.float32], float]:
    """
    Return the flat cost layer padded by ``pad`` cells and the weight the kernels use.

    The weight is 0 (and the layer a one-element array) when there is no
    layer or no weight, so a kernel can skip reading it.

    Raises
    ------
    ValueError
        For a negative or non-finite weight, or a layer of another shape or
        outside [0, 1).

    """
    cost_weight = float(cost_weight)
    if not np.isfinite(cost_weight) or cost_weight < 0.0:
        raise ValueError(f'cost_weight must be finite and >= 0, got {cost_weight!r}')
    if cell_cost is None or cost_weight == 0.0:
        return np.zeros(1, dtype=np.float32), 0.0
    cell_cost = np.asarray(cell_cost)
    if cell_cost.shape != shape:
        raise ValueError(f'cell_cost has shape {cell_cost.shape}, the grid {shape}')

    def make() -> NDArray[np.float32]:
        if not (np.all(cell_cost >= 0.0) and np.all(cell_cost < 1.0)):
            raise ValueError('cell_cost must lie in [0, 1)')
        padded = np.zeros((shape[0] + 2 * pad, shape[1] + 2 * pad), dtype=np.float32)
        padded[pad:pad + shape[0], pad:pad + shape[1]] = cell_cost
        return padded.ravel()

    # A GridMap's layer is immutable: checked and padded once per map (3 ms on 1.7 M cells).
    return derived_of_immutable(cell_cost, f'padded cost {pad}', make), cost_weight
