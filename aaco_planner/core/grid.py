"""
The occupancy grid model.

A :class:`GridMap` is a boolean ``(height, width)`` array indexed
``[row, col]`` with row = y and col = x (OccupancyGrid order: row 0 is the
bottom of the map), a resolution in metres per cell and the world position of
the lower-left corner of cell (0, 0).  Cell ``(row, col)`` has its centre at
``origin + resolution * (index + 0.5)``.

A grid may carry a cost layer (:mod:`.costs`): a float32 per cell in [0, 1)
that cost-aware planning adds to length; ``None`` means no cost.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .costs import cost_from_occupancy, DEFAULT_OCCUPIED_THRESHOLD
from .errors import InvalidMapError

__all__ = ['GridMap', 'DEFAULT_MAX_MAP_CELLS', 'DEFAULT_OCCUPIED_THRESHOLD', 'MIN_RESOLUTION_M',
           'MAX_RESOLUTION_M', 'MAX_ABS_COORDINATE_M', 'occupancy_to_blocked']

#: Largest map accepted by default (cells), about 8000 x 8000.
DEFAULT_MAX_MAP_CELLS = 64_000_000
#: Physical bounds of a map: cell size [m] (0.1 mm .. 1 km) and the largest
#: |coordinate| of its corners [m] (10 000 km, more than any site on Earth).
MIN_RESOLUTION_M = 1e-4
MAX_RESOLUTION_M = 1e3
MAX_ABS_COORDINATE_M = 1e7


def occupancy_to_blocked(values: NDArray[np.int8], *,
                         occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                         allow_unknown: bool = False) -> NDArray[np.bool_]:
    """
    Turn OccupancyGrid values into a blocked mask.

    Parameters
    ----------
    values : ndarray of int
        Occupancy values, ``-1`` unknown or ``0..100``.
    occupied_threshold : int
        A value ``>= occupied_threshold`` is blocked.
    allow_unknown : bool
        When false, unknown (``-1``) cells are blocked.

    Returns
    -------
    ndarray of bool
        True where the cell is blocked.

    """
    values = np.asarray(values)
    blocked = values >= occupied_threshold
    if not allow_unknown:
        blocked |= values < 0
    return blocked


def _checked_cost(cost: ArrayLike, shape: tuple[int, int]) -> NDArray[np.float32]:
    """Return ``cost`` as a read-only float32 copy, or raise InvalidMapError saying why."""
    try:
        # Checked after the cast: a float64 just below 1 may round to 1.0 in float32.
        checked = np.array(cost, dtype=np.float32, copy=True)
    except (TypeError, ValueError) as exc:
        raise InvalidMapError(f'cost must be an array of numbers ({exc})') from None
    if checked.shape != shape:
        raise InvalidMapError(f'cost shape {checked.shape} != grid shape {shape}')
    in_range = (checked >= 0.0) & (checked < 1.0)  # False for NaN
    if not in_range.all():
        bad = checked[~in_range][0]
        raise InvalidMapError(f'cost must be finite and in [0, 1), found {bad}')
    checked.setflags(write=False)
    return checked


def _cell_index(position_cells: float, size: int) -> int:
    """Floor a position to a cell index, clamped to ``-1..size`` (far outside stays outside)."""
    if not position_cells >= 0.0:  # also NaN from inf - inf
        return -1
    if position_cells >= size:
        return size
    return int(math.floor(position_cells))


@dataclass(frozen=True, eq=False)
class GridMap:
    """
    A blocked/free grid with its place in the world.

    Parameters
    ----------
    blocked : array_like of bool, shape (height, width)
        True where the cell is blocked.  Copied into a read-only array.
    resolution_m : float
        Cell size [m/cell], finite and > 0.
    origin_x_m, origin_y_m : float
        World position [m] of the lower-left corner of cell (0, 0).
    cost : array_like of float, shape (height, width), optional
        The cost layer, finite and in [0, 1) (:func:`.costs.cost_layer`),
        copied into a read-only float32 array; None (the default) means no
        cost.  Blocked cells may have any value in range.

    """

    blocked: NDArray[np.bool_]
    resolution_m: float = 1.0
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    cost: NDArray[np.float32] | None = None

    def __post_init__(self) -> None:
        blocked = np.array(self.blocked, dtype=bool, copy=True)
        if blocked.ndim != 2 or blocked.shape[0] == 0 or blocked.shape[1] == 0:
            raise InvalidMapError(
                f'grid must be a non-empty 2-D array, got shape {blocked.shape}')
        blocked.setflags(write=False)
        object.__setattr__(self, 'blocked', blocked)
        for name in ('resolution_m', 'origin_x_m', 'origin_y_m'):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InvalidMapError(f'{name} must be a number, got {value!r}') from None
            if not math.isfinite(value):
                raise InvalidMapError(f'{name} must be finite, got {value}')
            object.__setattr__(self, name, value)
        if self.resolution_m <= 0.0:
            raise InvalidMapError(f'resolution_m must be > 0, got {self.resolution_m}')
        if not MIN_RESOLUTION_M <= self.resolution_m <= MAX_RESOLUTION_M:
            raise InvalidMapError(
                f'resolution_m = {self.resolution_m:.6g} m is outside the physical bounds '
                f'[{MIN_RESOLUTION_M:g}, {MAX_RESOLUTION_M:g}] m')
        height, width = blocked.shape
        corners = (self.origin_x_m, self.origin_y_m, self.origin_x_m + width * self.resolution_m,
                   self.origin_y_m + height * self.resolution_m)
        if max(abs(v) for v in corners) > MAX_ABS_COORDINATE_M:
            raise InvalidMapError(
                f'map corners ({corners[0]:.6g}, {corners[1]:.6g}) .. ({corners[2]:.6g}, '
                f'{corners[3]:.6g}) m lie outside the physical bounds '
                f'+-{MAX_ABS_COORDINATE_M:g} m')
        if self.cost is not None:
            object.__setattr__(self, 'cost', _checked_cost(self.cost, blocked.shape))

    @classmethod
    def from_occupancy(cls, data: ArrayLike, width: int, height: int, resolution_m: float,
                       origin_x_m: float = 0.0, origin_y_m: float = 0.0,
                       origin_yaw_rad: float = 0.0, *,
                       occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                       allow_unknown: bool = False,
                       max_cells: int = DEFAULT_MAX_MAP_CELLS) -> GridMap:
        """
        Build a grid from OccupancyGrid-style data.

        Parameters
        ----------
        data : array_like of int
            ``width * height`` values, row-major with x fastest, ``-1`` unknown
            or ``0..100``.  Not modified; read-only buffers are fine.
        width, height : int
            Map size [cells].
        resolution_m : float
            Cell size [m/cell].
        origin_x_m, origin_y_m : float
            World position [m] of the lower-left corner of cell (0, 0).
        origin_yaw_rad : float
            Must be 0: rotated maps are refused.
        occupied_threshold : int
            Values ``>= occupied_threshold`` are blocked (1..100).  Values
            below it become the cost layer ``value / occupied_threshold``
            (:func:`.costs.cost_from_occupancy`) when any of them is > 0, as
            in a Nav2 costmap; a map of only 0, 100 and -1 gets no cost.
        allow_unknown : bool
            Treat unknown cells as free (their cost is 0).
        max_cells : int
            Largest accepted ``width * height``; checked before any allocation.

        Raises
        ------
        InvalidMapError
            With a message that names the offending field and value.

        """
        for name, value in (('width', width), ('height', height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InvalidMapError(f'{name} must be an integer, got {value!r}')
            if value <= 0:
                raise InvalidMapError(f'{name} must be > 0, got {value}')
        width, height = int(width), int(height)
        if width * height > max_cells:
            raise InvalidMapError(
                f'map of {width} x {height} = {width * height} cells exceeds '
                f'max_map_cells = {max_cells}')
        try:
            yaw = float(origin_yaw_rad)
        except (TypeError, ValueError):
            raise InvalidMapError(f'origin yaw must be a number, got {origin_yaw_rad!r}') from None
        if not math.isfinite(yaw):
            raise InvalidMapError(f'origin yaw must be finite, got {yaw}')
        if abs(math.remainder(yaw, 2.0 * math.pi)) > 1e-6:
            raise InvalidMapError(
                f'rotated maps are not supported: origin yaw is {yaw:.6f} rad, must be 0')
        if not 1 <= int(occupied_threshold) <= 100:
            raise InvalidMapError(
                f'occupied_threshold must be in 1..100, got {occupied_threshold}')
        values = np.asarray(data)
        if values.ndim != 1:
            values = values.reshape(-1)
        if values.size != width * height:
            raise InvalidMapError(
                f'data has {values.size} values, width x height = {width} x {height} '
                f'= {width * height}')
        if values.size and not np.issubdtype(values.dtype, np.integer):
            raise InvalidMapError(f'data must be integers, got dtype {values.dtype}')
        if values.size:
            low, high = int(values.min()), int(values.max())
            if low < -1 or high > 100:
                raise InvalidMapError(
                    f'occupancy values must be -1 (unknown) or 0..100, found {low}..{high}')
        values = values.reshape(height, width)
        blocked = occupancy_to_blocked(values, occupied_threshold=int(occupied_threshold),
                                       allow_unknown=bool(allow_unknown))
        cost = cost_from_occupancy(values, int(occupied_threshold))
        return cls(blocked, resolution_m, origin_x_m, origin_y_m,
                   cost if cost.any() else None)

    @property
    def height(self) -> int:
        """Return the number of rows (y) [cells]."""
        return int(self.blocked.shape[0])

    @property
    def width(self) -> int:
        """Return the number of columns (x) [cells]."""
        return int(self.blocked.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)`` [cells]."""
        return (self.height, self.width)

    def contains(self, row: int, col: int) -> bool:
        """Return True when ``(row, col)`` is a cell of the map."""
        return 0 <= row < self.height and 0 <= col < self.width

    def is_free(self, row: int, col: int) -> bool:
        """Return True when ``(row, col)`` is inside the map and not blocked."""
        return self.contains(row, col) and not bool(self.blocked[row, col])

    def world_to_cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """
        Return the ``(row, col)`` of the cell containing the world point.

        The result may lie outside the map (indices are clamped to -1 and
        ``height``/``width`` there); check it with :meth:`contains`.

        Raises
        ------
        ValueError
            If a coordinate is not finite.

        """
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise ValueError(f'world point must be finite, got ({x_m}, {y_m})')
        col = _cell_index((x_m - self.origin_x_m) / self.resolution_m, self.width)
        row = _cell_index((y_m - self.origin_y_m) / self.resolution_m, self.height)
        return row, col

    def cell_to_world(self, row: float, col: float) -> tuple[float, float]:
        """Return the world ``(x, y)`` [m] of the centre of cell ``(row, col)``."""
        return (self.origin_x_m + self.resolution_m * (col + 0.5),
                self.origin_y_m + self.resolution_m * (row + 0.5))

    def cells_to_world(self, cells: ArrayLike) -> NDArray[np.float64]:
        """Convert ``(N, 2)`` ``(row, col)`` cells to ``(N, 2)`` world ``(x, y)`` [m]."""
        cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        xy = np.empty_like(cells)
        xy[:, 0] = self.origin_x_m + self.resolution_m * (cells[:, 1] + 0.5)
        xy[:, 1] = self.origin_y_m + self.resolution_m * (cells[:, 0] + 0.5)
        return xy

    def with_blocked(self, blocked: ArrayLike) -> GridMap:
        """Return a grid with the same geometry and cost layer and another blocked mask."""
        blocked = np.asarray(blocked, dtype=bool)
        if blocked.shape != self.shape:
            raise InvalidMapError(f'blocked mask shape {blocked.shape} != grid {self.shape}')
        return GridMap(blocked, self.resolution_m, self.origin_x_m, self.origin_y_m, self.cost)

    def with_cost(self, cost: ArrayLike | None) -> GridMap:
        """
        Return a grid with the same geometry and blocked mask and another cost layer.

        Parameters
        ----------
        cost : array_like of float, shape (height, width), or None
            The new cost layer, finite and in [0, 1); None removes it.

        Raises
        ------
        InvalidMapError
            If the shape or a value is wrong.

        """
        return GridMap(self.blocked, self.resolution_m, self.origin_x_m, self.origin_y_m, cost)
