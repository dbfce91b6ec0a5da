"""
Typed planning errors.

Every failure the core can report is a :class:`PlanningError` subclass with a
stable ``code`` (the ROS layer puts it in logs and ``/diagnostics``, the CLI
in its JSON) and a message that names the offending values.  An error about a
cell or a point also carries it as fields (``exc.cell``, ``exc.point_xy_m``,
...), so a front end never has to read them back out of the text; the text
names a cell with :func:`cell_text`: its row, col and, where the grid is
known, its centre in metres.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence

__all__ = [
    'PlanningError',
    'InvalidMapError',
    'InvalidConfigError',
    'InvalidRequestError',
    'StartOutsideMapError',
    'GoalOutsideMapError',
    'StartEqualsGoalError',
    'StartOccupiedError',
    'GoalOccupiedError',
    'NoPathError',
    'NoAntArrivedError',
    'MemoryBudgetError',
    'PathTooLongError',
    'PlanningCancelledError',
    'PlanningTimeoutError',
    'cell_text',
]


class _Geometry(Protocol):
    """What :func:`cell_text` needs of a grid (a :class:`~aaco_planner.core.grid.GridMap`)."""

    resolution_m: float
    origin_x_m: float
    origin_y_m: float


def cell_text(cell: Sequence[int], grid: _Geometry | None = None) -> str:
    """
    Return how a message names a cell: ``(row r, col c)``, with its centre when known.

    Parameters
    ----------
    cell : pair of int
        ``(row, col)``.
    grid : GridMap, optional
        The grid the cell belongs to; with it the text adds the cell's centre
        ``at (x X, y Y) m``.

    Examples
    --------
    >>> cell_text((2, 5))
    '(row 2, col 5)'
    >>> from aaco_planner.core.grid import GridMap
    >>> import numpy as np
    >>> cell_text((2, 5), GridMap(np.zeros((4, 8), bool), 0.5, origin_x_m=-1.0))
    '(row 2, col 5) at (x 1.750, y 1.250) m'

    """
    row, col = int(cell[0]), int(cell[1])
    text = f'(row {row}, col {col})'
    if grid is None:
        return text
    x_m = grid.origin_x_m + (col + 0.5) * grid.resolution_m
    y_m = grid.origin_y_m + (row + 0.5) * grid.resolution_m
    return f'{text} at (x {x_m:.3f}, y {y_m:.3f}) m'


class PlanningError(Exception):
    """
    Base class of every error the planning core raises on purpose.

    Parameters
    ----------
    message : str
        The whole sentence a user reads.
    **fields
        The structured facts of the message, set as attributes; only the
        names the class declares (each subclass lists its own, default None).

    """

    code = 'planning_error'

    def __init__(self, message: str = '', **fields: Any) -> None:
        super().__init__(message)
        for name, value in fields.items():
            if name.startswith('_') or name == 'code' or not hasattr(type(self), name):
                raise TypeError(f'{type(self).__name__} has no field {name!r}')
            setattr(self, name, value)


class InvalidMapError(PlanningError, ValueError):
    """The map is malformed (shape, resolution, origin, values, size)."""

    code = 'invalid_map'


class InvalidConfigError(PlanningError, ValueError):
    """A configuration value is out of range or breaks a cross-field rule."""

    code = 'invalid_config'


class InvalidRequestError(PlanningError):
    """A point or pose of the request is not finite or malformed, or a request field is bad."""

    code = 'invalid_request'


class _OutsideMapError(PlanningError):
    #: The point asked for, ``(x, y)`` [m] (None when the request named a cell).
    point_xy_m: tuple[float, float] | None = None
    #: The cell asked for, ``(row, col)`` (None when the request named a point).
    cell: tuple[int, int] | None = None


class StartOutsideMapError(_OutsideMapError):
    """The start lies outside the map (fields ``point_xy_m`` or ``cell``)."""

    code = 'start_outside_map'


class GoalOutsideMapError(_OutsideMapError):
    """The goal lies outside the map (fields ``point_xy_m`` or ``cell``)."""

    code = 'goal_outside_map'


class StartEqualsGoalError(PlanningError):
    """Start and goal are the same point: there is nothing to plan (field ``point_xy_m``)."""

    code = 'start_equals_goal'
    #: The point [m].
    point_xy_m: tuple[float, float] | None = None


class _OccupiedError(PlanningError):
    #: The blocked cell asked for, ``(row, col)``.
    cell: tuple[int, int] | None = None
    #: How far a free cell was looked for [m] (``start_escape_m`` / ``goal_tolerance_m``).
    radius_m: float | None = None


class StartOccupiedError(_OccupiedError):
    """The start is blocked and no free cell lies within the escape radius (``cell``)."""

    code = 'start_occupied'


class GoalOccupiedError(_OccupiedError):
    """The goal is blocked and no free cell lies within the goal tolerance (``cell``)."""

    code = 'goal_occupied'


class NoPathError(PlanningError):
    """No collision-free path connects start and goal (``start_cell``, ``goal_cell``)."""

    code = 'no_path'
    #: The cells planned between, ``(row, col)``, when the message names them.
    start_cell: tuple[int, int] | None = None
    goal_cell: tuple[int, int] | None = None


class NoAntArrivedError(NoPathError):
    """
    No ant of traditional ACO (``algorithm: aco``) reached the goal; it may be reachable.

    A subclass of :class:`NoPathError` (``aaco_plan`` exits with 3 for both), with
    its own code: the goal may well be reachable (more ants or iterations
    may find it; ``aaco`` never fails this way, its guide is an
    exact path).
    """

    code = 'no_ant_arrived'


class MemoryBudgetError(PlanningError):
    """A map or request needs more planning memory than the budget (``estimate_mb``)."""

    code = 'memory_budget'
    #: The estimate and the budget it exceeds [MiB].
    estimate_mb: float | None = None
    budget_mb: float | None = None


class PathTooLongError(PlanningError):
    """The path has more waypoints than the front end may publish (``max_path_poses``)."""

    code = 'path_too_long'
    #: Waypoints of the path, and the most allowed.
    waypoints: int | None = None
    max_poses: int | None = None


class PlanningCancelledError(PlanningError):
    """The caller's ``should_stop`` asked the plan to stop (e.g. the node is shutting down)."""

    code = 'cancelled'


class PlanningTimeoutError(PlanningError):
    """``max_planning_time_s`` ran out before any collision-free path was found."""

    code = 'timeout'
