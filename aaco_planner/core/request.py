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
   with the polyline's length;
3. :func:`plan_tour_request`, a tour from a start through many stops in the
   best order (:func:`.tours.plan_tour`): the same checks for every point,
   every bad stop named with its index and why, the stop cap, the memory and
   time budgets, and one polyline through every exact stop.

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
from .tours import (BadStopError, DEFAULT_FIELD_MEMORY_MB, DEFAULT_MAX_STOPS, plan_tour,
                    TooManyStopsError, TourResult)

__all__ = ['PreparedMap', 'RequestOutcome', 'TourOutcome', 'prepare_map', 'plan_request',
           'plan_tour_request', 'bounds_text', 'metres_text', 'check_map_size',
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


class TourOutcome(NamedTuple):
    """
    The answer to one tour request (a failure raises instead).

    Attributes
    ----------
    code : str
        ``'success'`` or ``'timeout'`` (the budget cut the order search or a
        leg; the tour still passes every stop).
    reason : str
        How the tour was planned, one sentence.
    points_xy : ndarray of float64, shape (N, 2)
        The polyline from the exact start through every exact stop, in
        visiting order, to the exact end [m].
    length_m : float
        Its length [m].
    order : tuple of int
        Indices of the requested stops in visiting order (the fixed end,
        always last, not among them).
    stop_point_index : tuple of int
        Where each visited stop (then the end) is in ``points_xy``.
    tour : TourResult
        The core's tour: the legs, the matrix, the times of the stages.

    """

    code: str
    reason: str
    points_xy: NDArray[np.float64]
    length_m: float
    order: tuple[int, ...]
    stop_point_index: tuple[int, ...]
    tour: TourResult


def _stop_name(index: int | None) -> str:
    return f'stop {index}' if index is not None else 'the end stop'


def _reworded_stop_error(exc: BadStopError, points: list[tuple[float, float]],
                         start: tuple[float, float], prepared: PreparedMap,
                         config: PlannerConfig) -> BadStopError:
    """Return ``exc`` with every bad stop said in metres (the core's tour says cells)."""
    problems = []
    for index, why, sentence in exc.problems:
        x_m, y_m = points[index if index is not None else -1]
        at = f'{_stop_name(index)} ({x_m:.3f}, {y_m:.3f}) m'
        if why == 'outside_map':
            sentence = f'{at} is outside the map'
        elif why == 'occupied':
            sentence = (f'{at} is blocked and no free cell lies within goal_tolerance = '
                        f'{config.goal_tolerance_m:g} m')
        elif why == 'unreachable':
            sentence = (f'{at} cannot be reached from the start ({start[0]:.3f}, '
                        f'{start[1]:.3f}) m: no path on the inflated map')
        problems.append((index, why, sentence))
    text = '; '.join(sentence for _, _, sentence in problems)
    if any(why == 'outside_map' for _, why, _ in problems):
        text += f' (the map: {prepared.bounds_text()})'
    return type(exc)(f'{len(problems)} bad stop(s): {text}', exc.index, exc.why,
                     tuple(problems))


def plan_tour_request(prepared: PreparedMap, start_xy: Sequence[float],
                      stops_xy: Sequence[Sequence[float]], config: PlannerConfig, *,
                      end_xy: Sequence[float] | None = None,
                      max_stops: int = DEFAULT_MAX_STOPS,
                      max_planning_memory_mb: float = math.inf,
                      should_stop: Callable[[], bool] | None = None,
                      budget_s: Callable[[], float] | float | None = None,
                      seed: int | None = None,
                      workers: int | None = None) -> TourOutcome:
    """
    Plan a tour from one world point through many stops, in the best order.

    The checks run in this order: the stop count (at least one, at most
    ``max_stops`` with the end); every point finite; the start inside the
    map; the memory estimate of a plan on this map; then, in
    :func:`.tours.plan_tour`, every stop (then the end) inside the map and
    free or within ``goal_tolerance_m`` of a free cell, all the bad ones
    named in one error (in metres here, with the map's extent when one is
    outside), then every stop reachable from the start.  The stops are then
    ordered (exact up to ``config.tour_exact_limit`` stops), the legs
    planned and joined.  Each leg's
    polyline starts and ends at its exact points
    (:func:`.endpoints.path_with_exact_ends`), and the legs are joined at
    them.

    Parameters
    ----------
    prepared : PreparedMap
        From :func:`prepare_map`.
    start_xy : pair of float
        The exact start [m].
    stops_xy : sequence of (x, y)
        The stops [m], in any order; the answer's ``order`` indexes them.
    config : PlannerConfig
        The plan of every leg, ``tour_exact_limit``, ``goal_tolerance_m``
        (a blocked stop moves to a free cell within it), the seed.
    end_xy : pair of float, optional
        A fixed last stop [m] (a drop-off, the charger).
    max_stops : int, optional
        The most stops, the end included (the node's ``max_tour_stops``).
    max_planning_memory_mb : float, optional
        Memory budget [MiB]: a plan's estimate must fit it, and the cost-to-go
        fields kept for the legs take at most what is left of it (and at
        most :data:`.tours.DEFAULT_FIELD_MEMORY_MB`).
    should_stop : callable, optional
        True cancels.
    budget_s : float or callable, optional
        Time budget of the whole tour [s]; default
        ``config.max_planning_time_s``; 0 is none.
    seed : int, optional
        Of the order colony; default ``config.seed``.
    workers : int, optional
        Threads for the fields and the legs; default the usable cores.

    Returns
    -------
    TourOutcome

    Raises
    ------
    InvalidRequestError
        No stop, or a point that is not a pair of finite numbers.
    TooManyStopsError
        More than ``max_stops`` stops.
    StartOutsideMapError
        The start lies outside the map (the message gives the map's extent).
    StopOutsideMapError, StopOccupiedError, StopUnreachableError
        Every bad stop named, with its index and why (``exc.problems``).
    StartOccupiedError, MemoryBudgetError, PlanningTimeoutError, PlanningCancelledError
        A blocked start with no free cell near; over the memory budget; the
        time budget ran out before the leg costs were known; cancelled.

    """
    stops_xy = list(stops_xy)
    count = len(stops_xy) + (end_xy is not None)
    if not stops_xy:
        raise InvalidRequestError('a tour needs at least one stop')
    if count > max_stops:
        raise TooManyStopsError(f'{count} stops (the end included) is more than '
                                f'max_tour_stops = {max_stops}')
    start = _point(start_xy, 'start')
    points = [_point(value, _stop_name(k)) for k, value in enumerate(stops_xy)]
    if end_xy is not None:
        points.append(_point(end_xy, 'the end stop'))
    grid = prepared.grid
    start_cell = grid.world_to_cell(*start)
    if not grid.contains(*start_cell):
        raise StartOutsideMapError(f'start ({start[0]:.3f}, {start[1]:.3f}) m is outside the '
                                   f'map ({prepared.bounds_text()})', point_xy_m=start)
    cells = [grid.world_to_cell(*point) for point in points]
    _check_memory(grid, prepared.free_cells, config, max_planning_memory_mb, 'request')
    estimate = estimate_plan_memory_mb(grid.height, grid.width, prepared.free_cells, config)
    field_memory_mb = max(0.0, min(DEFAULT_FIELD_MEMORY_MB, max_planning_memory_mb - estimate))
    try:
        tour = plan_tour(prepared.planner, start_cell, cells[:len(stops_xy)], config,
                         end_cell=cells[-1] if end_xy is not None else None,
                         exact_limit=config.tour_exact_limit, budget_s=budget_s,
                         should_stop=should_stop, seed=seed, field_memory_mb=field_memory_mb,
                         workers=workers, max_stops=max_stops)
    except BadStopError as exc:
        raise _reworded_stop_error(exc, points, start, prepared, config) from None
    visit = [start] + [points[k] for k in tour.order] + points[len(stops_xy):]
    parts, marks = [], []
    for k, leg in enumerate(tour.legs):
        leg_points = path_with_exact_ends(grid, grid.cells_to_world(leg.waypoints_cells),
                                          visit[k], visit[k + 1])
        parts.append(leg_points if k == 0 else leg_points[1:])
        marks.append(sum(len(part) for part in parts) - 1)
    joined = np.concatenate(parts).astype(np.float64)
    # Joined at the exact stops: drop a repeated point (a stop in its start's cell).
    keep = np.ones(len(joined), dtype=bool)
    keep[1:] = np.any(np.diff(joined, axis=0) != 0.0, axis=1)
    index_after = np.cumsum(keep) - 1
    marks = tuple(int(index_after[mark]) for mark in marks)
    joined = joined[keep]
    return TourOutcome(tour.status, tour.reason, joined, polyline_length_m(joined), tour.order,
                       marks, tour)
