"""
One planning request in world coordinates, the same for every front end.

``aaco_plan`` and the ROS node both answer a request here, so one input gets
one answer from either:

1. :func:`prepare_map`, once per map and map settings: the memory estimate
   of the map (its size checked before the large arrays, its inflated grid's
   free cells after the inflation), the cost layer and the inflation
   (:func:`.inflation.planning_grid`) and the :class:`~.planner.Planner` that
   keeps the map's replan cache;
2. :func:`plan_request`, once per request: the checks of the two world
   points, the same-cell answer, the memory estimate of the plan, the plan
   and its ends at the exact points (:func:`.endpoints.path_with_exact_ends`)
   with the polyline's length.

Failures raise the typed :class:`~.errors.PlanningError` subclasses with their
fields (the cell or point they are about) and their codes.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

from .budget import estimate_plan_memory_mb
from .config import PlannerConfig
from .endpoints import path_with_exact_ends, polyline_length_m
from .errors import (GoalOutsideMapError, InvalidRequestError, MemoryBudgetError,
                     StartEqualsGoalError, StartOutsideMapError)
from .grid import GridMap
from .inflation import planning_grid
from .planner import Planner
from .result import PlanResult, STATUS_SUCCESS

__all__ = ['PreparedMap', 'RequestOutcome', 'prepare_map', 'plan_request', 'bounds_text',
           'metres_text', 'check_map_size',
           'free_cell_count', 'SAME_POINT_M', 'SAME_CELL_REASON']

#: Start and goal closer than this are the same point [m].
SAME_POINT_M = 1e-6
#: The reason of the straight answer between two points of one free cell.
SAME_CELL_REASON = 'start and goal lie in the same free cell'


def metres_text(value_m: float) -> str:
    """
    Return a coordinate as a message prints it: three decimals, or 7 digits when huge.

    Examples
    --------
    >>> metres_text(2.5), metres_text(-1e300), metres_text(123456789.0)
    ('2.500', '-1e+300', '1.234568e+08')

    """
    return f'{value_m:.3f}' if abs(value_m) < 1e6 else f'{value_m:.7g}'


def bounds_text(grid: GridMap) -> str:
    """
    Return the map's extent in metres, as the "outside the map" messages give it.

    Examples
    --------
    >>> bounds_text(GridMap(np.zeros((4, 10), bool), 0.5, origin_x_m=-1.0, origin_y_m=-2.0))
    'x -1.000..4.000 m, y -2.000..0.000 m'

    """
    x_max = grid.origin_x_m + grid.width * grid.resolution_m
    y_max = grid.origin_y_m + grid.height * grid.resolution_m
    return (f'x {metres_text(grid.origin_x_m)}..{metres_text(x_max)} m, '
            f'y {metres_text(grid.origin_y_m)}..{metres_text(y_max)} m')


def free_cell_count(grid: GridMap) -> int:
    """Return how many cells of ``grid`` are free."""
    return int(grid.blocked.size - np.count_nonzero(grid.blocked))


@dataclass(frozen=True, eq=False)
class PreparedMap:
    """
    What depends on the map alone, built once by :func:`prepare_map`.

    Attributes
    ----------
    raw : GridMap
        The converted map before inflation (the clearance, the map's cost values).
    grid : GridMap
        The planning grid: the cost layer and the inflation of ``raw``.
    planner : Planner
        Plans on ``grid``; keeps the replan cache of this map.
    free_cells : int
        Free cells of ``grid``.
    robot_radius_m, inflation_radius_m, cost_scaling_factor : float
        The settings ``grid`` was prepared with [m], [m], [1/m].

    """

    raw: GridMap
    grid: GridMap
    planner: Planner
    free_cells: int
    robot_radius_m: float
    inflation_radius_m: float
    cost_scaling_factor: float

    def bounds_text(self) -> str:
        """Return the map's extent, ``'x a..b m, y c..d m'`` (see :func:`bounds_text`)."""
        return bounds_text(self.grid)


class RequestOutcome(NamedTuple):
    """
    The answer to one request that has a path (a failure raises instead).

    Attributes
    ----------
    code : str
        ``'success'`` or ``'timeout'`` (the best path so far).
    reason : str
        How the plan ended, one sentence.
    points_xy : ndarray of float64, shape (N, 2)
        The polyline from the exact start to the exact goal [m].
    length_m : float
        Its length, :func:`.endpoints.polyline_length_m` [m].
    result : PlanResult or None
        The plan; None for the same-cell answer (no search ran).

    """

    code: str
    reason: str
    points_xy: NDArray[np.float64]
    length_m: float
    result: PlanResult | None


def _check_memory(grid: GridMap, free_cells: int, config: PlannerConfig | None,
                  budget_mb: float, what: str) -> None:
    """
    Raise MemoryBudgetError when a plan on ``grid`` would need more than ``budget_mb``.

    ``what`` is ``'map'`` (the planning grid of a map), ``'cells'`` (its
    cells alone, before inflation: a lower bound) or ``'request'``.
    """
    estimate = estimate_plan_memory_mb(grid.height, grid.width, free_cells, config)
    if estimate <= budget_mb:
        return
    if what == 'cells':
        message = (f'planning on this {grid.width} x {grid.height} map needs an estimated '
                   f'{estimate:.0f} MiB per plan for its cells alone (at least), over '
                   f'max_planning_memory_mb = {budget_mb:g} MiB')
    elif what == 'map':
        message = (f'planning on this {grid.width} x {grid.height} map needs an estimated '
                   f'{estimate:.0f} MiB per plan ({free_cells} free cells after inflation), '
                   f'over max_planning_memory_mb = {budget_mb:g} MiB')
    else:
        message = (f'this plan needs an estimated {estimate:.0f} MiB on the {grid.width} x '
                   f'{grid.height} map, over max_planning_memory_mb = {budget_mb:g} MiB '
                   '(downsample_factor lowers it)')
    raise MemoryBudgetError(message, estimate_mb=estimate, budget_mb=budget_mb)


def check_map_size(height: int, width: int, *, max_planning_memory_mb: float,
                   config: PlannerConfig | None = None) -> None:
    """
    Refuse a map by its size alone, before it is converted (no array is built here).

    The part of a plan's memory estimate that the cells decide, with no free
    cell: a lower bound of what :func:`prepare_map` checks.

    Raises
    ------
    MemoryBudgetError
        When even that exceeds ``max_planning_memory_mb``.

    """
    estimate = estimate_plan_memory_mb(int(height), int(width), 0, config)
    if estimate > max_planning_memory_mb:
        raise MemoryBudgetError(
            f'planning on this {width} x {height} map needs an estimated {estimate:.0f} MiB '
            f'per plan for its cells alone (at least), over max_planning_memory_mb = '
            f'{max_planning_memory_mb:g} MiB', estimate_mb=estimate,
            budget_mb=max_planning_memory_mb)


def prepare_map(raw: GridMap, *, robot_radius_m: float, inflation_radius_m: float = 0.0,
                cost_scaling_factor: float = 3.0, replan_cache_mb: float = 0.0,
                max_planning_memory_mb: float = math.inf,
                config: PlannerConfig | None = None) -> PreparedMap:
    """
    Prepare a map for planning: memory estimate, cost layer, inflation, planner.

    Parameters
    ----------
    raw : GridMap
        The converted map, before inflation; not modified.
    robot_radius_m : float
        Obstacles grow by this [m], finite and >= 0.
    inflation_radius_m, cost_scaling_factor : float, optional
        The cost gradient around obstacles (Nav2's names) [m], [1/m]; see
        :func:`.inflation.planning_grid`.
    replan_cache_mb : float, optional
        Memory bound of the planner's per-goal replan cache [MB]; 0 caches
        nothing (one plan per map).
    max_planning_memory_mb : float, optional
        Memory budget of one plan [MiB]; unbounded by default.
    config : PlannerConfig, optional
        The configuration the estimate assumes (its ``downsample_factor``).

    Returns
    -------
    PreparedMap

    Raises
    ------
    MemoryBudgetError
        When a plan on this map would need more than ``max_planning_memory_mb``
        (the estimate is in the message and in ``exc.estimate_mb``).  The
        part of the estimate that the map's size alone decides is checked
        before the cost layer and the inflation are built (no large array for
        a map refused by its size); the whole estimate is taken from the free
        cells of the inflated grid, the grid the plans run on.
    InvalidConfigError
        If a radius or the scaling factor is negative or not finite.

    """
    _check_memory(raw, 0, config, max_planning_memory_mb, 'cells')
    grid = planning_grid(raw, robot_radius_m, inflation_radius_m, cost_scaling_factor)
    free_cells = free_cell_count(grid)
    _check_memory(grid, free_cells, config, max_planning_memory_mb, 'map')
    return PreparedMap(raw=raw, grid=grid, planner=Planner(grid, replan_cache_mb, raw_grid=raw),
                       free_cells=free_cells, robot_radius_m=float(robot_radius_m),
                       inflation_radius_m=float(inflation_radius_m),
                       cost_scaling_factor=float(cost_scaling_factor))


def _point(value: Sequence[float], which: str) -> tuple[float, float]:
    """Return a request point as two finite floats, or raise InvalidRequestError."""
    try:
        x_m, y_m = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidRequestError(f'{which} must be an (x, y) pair in metres, got '
                                  f'{value!r}') from None
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        raise InvalidRequestError(f'{which} ({x_m}, {y_m}) m is not finite')
    return x_m, y_m


def plan_request(prepared: PreparedMap, start_xy: Sequence[float], goal_xy: Sequence[float],
                 config: PlannerConfig, *, max_planning_memory_mb: float = math.inf,
                 should_stop: Callable[[], bool] | None = None,
                 budget_s: Callable[[], float] | None = None,
                 pheromone: bool = False) -> RequestOutcome:
    """
    Plan from one world point to another on a prepared map.

    The checks run in this order: both points finite; the start, then the
    goal, inside the map; start and goal not the same point; two points of
    one free cell get the straight segment between them (no search); the
    plan's memory estimate; then the plan, whose polyline is made to start
    and end at the exact points.

    Parameters
    ----------
    prepared : PreparedMap
        From :func:`prepare_map`.
    start_xy, goal_xy : pair of float
        The exact start and goal [m].
    config : PlannerConfig
        The plan's configuration.
    max_planning_memory_mb : float, optional
        Memory budget of this plan [MiB]; unbounded by default.
    should_stop, budget_s : callable, optional
        Passed to :meth:`.planner.Planner.plan` (cancel; the time budget read
        on every look [s]).
    pheromone : bool, optional
        Ask the plan for its pheromone map (``result.pheromone``).

    Returns
    -------
    RequestOutcome
        ``points_xy`` from exactly ``start_xy`` to exactly ``goal_xy`` when
        they lie in the planned start and goal cells (a start that escaped a
        blocked cell, or a goal moved within the tolerance, starts or ends at
        its cell's centre instead); ``length_m`` is its length.

    Raises
    ------
    InvalidRequestError
        A point is not a pair of finite numbers.
    StartOutsideMapError, GoalOutsideMapError
        A point lies outside the map (the message gives the map's extent).
    StartEqualsGoalError
        Start and goal are closer than :data:`SAME_POINT_M`.
    MemoryBudgetError
        The plan's estimate exceeds ``max_planning_memory_mb``.
    StartOccupiedError, GoalOccupiedError, NoPathError
        From the plan (see :func:`.planner.plan`), as are PlanningTimeoutError
        and PlanningCancelledError.

    """
    start = _point(start_xy, 'start')
    goal = _point(goal_xy, 'goal')
    grid = prepared.grid
    start_cell = grid.world_to_cell(*start)
    goal_cell = grid.world_to_cell(*goal)
    if not grid.contains(*start_cell):
        raise StartOutsideMapError(f'start ({metres_text(start[0])}, {metres_text(start[1])}) m '
                                   'is outside the '
                                   f'map ({prepared.bounds_text()})', point_xy_m=start)
    if not grid.contains(*goal_cell):
        raise GoalOutsideMapError(f'goal ({metres_text(goal[0])}, {metres_text(goal[1])}) m '
                                  'is outside the '
                                  f'map ({prepared.bounds_text()})', point_xy_m=goal)
    if math.dist(start, goal) <= SAME_POINT_M:
        raise StartEqualsGoalError(f'start and goal are the same point ({goal[0]:.3f}, '
                                   f'{goal[1]:.3f}) m: nothing to plan', point_xy_m=goal)
    if start_cell == goal_cell and grid.is_free(*start_cell):
        points = np.array([start, goal], dtype=np.float64)
        return RequestOutcome(STATUS_SUCCESS, SAME_CELL_REASON, points,
                              polyline_length_m(points), None)
    _check_memory(grid, prepared.free_cells, config, max_planning_memory_mb, 'request')
    result = prepared.planner.plan(start_cell, goal_cell, config, should_stop=should_stop,
                                   budget_s=budget_s, pheromone=pheromone)
    # The exact start and goal replace the end cell centres where the segment stays clear:
    # no sub-cell hooks.
    points = path_with_exact_ends(grid, result.waypoints_world, start, goal)
    return RequestOutcome(result.status, result.reason, points, polyline_length_m(points),
                          result)
