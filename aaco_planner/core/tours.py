"""
Tours: a start, many stops, the best order, one path through all of them.

:func:`plan_tour` plans from a start cell through N stops (optionally ending
at a fixed last stop, a drop-off or the charger) in the order that minimises
the tour's objective, then plans every leg and joins them into one path.
The stages:

1. *stops*: every stop is checked (inside the map; a blocked stop moves to
   the nearest free cell within ``goal_tolerance_m``, a blocked start within
   ``start_escape_m``, as :meth:`.planner.Planner.plan` moves a goal); every
   bad stop is named with its index and why (:class:`BadStopError`);
2. *fields* (:func:`leg_costs`): one exact cost-to-go field
   (:func:`.field.cost_to_go`, with the plan's ``astar_connectivity``, cost
   layer and ``cost_weight``) per distinct stop, computed on ``workers``
   threads at once (the field kernel runs without the GIL).  A field from
   stop ``j`` holds at every cell ``x`` the cost of the cheapest path *from*
   ``x`` *to* ``j``, so it gives the whole column ``j`` of the leg-cost
   matrix: ``matrix[i, j] = field_j[cell_i]`` is the leg from node ``i`` to
   node ``j`` (rows depart, columns arrive).  The start needs no field (it
   is never arrived at).  With ``algorithm='astar'`` legs, a field is kept
   for planning its leg while the kept fields fit ``field_memory_mb`` (a
   float32 field of the Nav2 warehouse is 6.7 MB); the others are computed
   again for their leg (other legs compute their own, below);
3. *order* (:func:`.ordering.solve_order`): exact Held-Karp up to
   ``exact_limit`` free stops, an Ant Colony System with 2-opt and Or-opt
   above it (:mod:`.ordering`), bounded by the time budget;
4. *legs*: every leg is planned as a single plan is: with
   ``algorithm='astar'`` the guide walked down the leg's kept field and the
   plan's smoothing (what :meth:`.planner.Planner.plan` does for
   ``'astar'``, without computing the field again); with the colony on
   (``'aaco'``, ``'aco'``) or a coarse grid, :meth:`.planner.Planner.plan`
   between the two stops.  The legs run on the workers too and are joined
   into one path that passes every stop (the free cells of the stops).

The matrix orders by the raw (8/16-connected) cost ``length + cost_weight *
cost`` [cells] of the optimal leg, not by the smoothed leg and not by
``turn_weight``: smoothing shortens every leg by a few per cent, about
alike.  With today's symmetric step costs the matrix is symmetric up to the
float32 rounding of the fields (``matrix[i, j]`` is read off ``j``'s field,
``matrix[j, i]`` off ``i``'s); the order solvers treat it as asymmetric, so
one-way lanes or direction-dependent costs need no change there.

With a time budget (``budget_s``, else ``config.max_planning_time_s``): if
it runs out while the fields are computed, :class:`.errors.PlanningTimeoutError`
says how many were done; once the matrix is known a tour is always
returned: the colony returns its best order so far, and a leg that finds no
time left is planned as guide + smoothing (status ``'timeout'``).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import math
import os
import time
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from .config import PlannerConfig
from .errors import (PlanningCancelledError, PlanningError, PlanningTimeoutError,
                     StartOccupiedError, StartOutsideMapError)
from .field import cost_to_go, descend
from .objective import path_objective
from .ordering import HELD_KARP_MAX_STOPS, order_cost, OrderResult, solve_order
from .planner import effective_config, nearest_free_cell, Planner
from .result import STATUS_SUCCESS, STATUS_TIMEOUT
from .scratch import ScratchPool
from .smoothing import path_is_clear, smooth_paths
from .stop import StopSignal

__all__ = ['DEFAULT_MAX_STOPS', 'DEFAULT_FIELD_MEMORY_MB', 'BadStopError',
           'StopOutsideMapError', 'StopOccupiedError', 'StopUnreachableError',
           'TooManyStopsError', 'LegCosts', 'TourLeg', 'TourResult', 'leg_costs', 'plan_tour']

#: The most stops (the fixed end included) a tour takes by default.
DEFAULT_MAX_STOPS = 200
#: Memory the kept fields may take by default [MB]: 14 Nav2-warehouse fields, so that a
#: 50-stop tour there peaks below 400 MB (numba and numpy alone take about 170 MB, the
#: map and two field workspaces about 100 MB more).
DEFAULT_FIELD_MEMORY_MB = 100.0
#: The colony's time cap when the tour has no time budget [s].
_ORDER_CAP_S = 2.0


class BadStopError(PlanningError):
    """
    A stop cannot be visited; the message names every bad stop.

    Attributes
    ----------
    index : int or None
        The first bad stop's index in ``stop_cells``; None for the fixed end.
    why : str
        ``'outside_map'``, ``'occupied'`` or ``'unreachable'``.
    problems : tuple of (int or None, str, str)
        Every bad stop: its index, why, and the sentence that says it.

    """

    code = 'bad_stop'

    def __init__(self, message: str, index: int | None, why: str,
                 problems: tuple = ()) -> None:
        super().__init__(message)
        self.index = index
        self.why = why
        self.problems = problems or ((index, why, message),)


class StopOutsideMapError(BadStopError):
    """A stop lies outside the map."""

    code = 'stop_outside_map'


class StopOccupiedError(BadStopError):
    """A stop is blocked and no free cell lies within the goal tolerance."""

    code = 'stop_occupied'


class StopUnreachableError(BadStopError):
    """No path connects the start to a stop."""

    code = 'stop_unreachable'


class TooManyStopsError(PlanningError):
    """More stops than the tour's ``max_stops``."""

    code = 'too_many_stops'


_ERRORS = {'outside_map': StopOutsideMapError, 'occupied': StopOccupiedError,
           'unreachable': StopUnreachableError}


@dataclass(frozen=True, eq=False)
class LegCosts:
    """
    The leg-cost matrix of a tour and the fields kept for its legs.

    Attributes
    ----------
    start_cell : tuple of int
        The free start cell (node 0).
    stop_cells : tuple of tuple of int
        The free cells of the stops, then of the fixed end if any (nodes
        ``1 .. M-1``).
    requested_cells : tuple of tuple of int
        The cells as asked (start first).
    fixed_end : bool
        The last node is a fixed last stop.
    matrix : ndarray, shape (M, M)
        ``matrix[i, j]``: cost of the optimal leg from node ``i`` to node
        ``j`` [cells, weighted by the cost layer]; column 0 is 0 (unused).
    fields : dict
        Node index -> its float32 cost-to-go field, for the nodes kept.
    connectivity : int
        The fields' moves.
    cost_weight : float
        The weight the fields were computed with (0 without a cost layer).
    time_s : float
        Wall time of the fields [s].
    fields_computed : int
        Distinct fields computed.

    """

    start_cell: tuple[int, int]
    stop_cells: tuple[tuple[int, int], ...]
    requested_cells: tuple[tuple[int, int], ...]
    fixed_end: bool
    matrix: NDArray[np.float64]
    fields: dict
    connectivity: int
    cost_weight: float
    time_s: float
    fields_computed: int

    @property
    def field_bytes(self) -> int:
        """Bytes held by the kept fields."""
        return sum(field.nbytes for field in self.fields.values())


@dataclass(frozen=True, eq=False)
class TourLeg:
    """
    One leg of a tour.

    Attributes
    ----------
    from_node, to_node : int
        Matrix nodes (0 the start, ``k`` the stop ``k - 1``, the last the end).
    raw_cells, waypoints_cells : ndarray of intp, shape (K, 2)
        The leg's cell path and its smoothed waypoints.
    length_m : float
        Length of the waypoints [m].
    source : str
        ``'field'`` (guide down the kept or recomputed field + smoothing) or
        the planner's ``source`` (``'astar'``, ``'colony'``).
    status : str
        ``'success'`` or ``'timeout'``.
    field_reused : bool
        The guide came from the field computed for the matrix.
    time_s : float
        Wall time of the leg [s].

    """

    from_node: int
    to_node: int
    raw_cells: NDArray[np.intp]
    waypoints_cells: NDArray[np.intp]
    length_m: float
    source: str
    status: str
    field_reused: bool
    time_s: float


@dataclass(frozen=True, eq=False)
class TourResult:
    """
    A planned tour.

    Attributes
    ----------
    status : str
        ``'success'``, or ``'timeout'`` when the budget cut the colony or a leg.
    reason : str
        What was done, in a sentence.
    order : tuple of int
        Indices of ``stop_cells`` in visiting order (the fixed end not among
        them: it is always last).
    order_exact : bool
        True when the order is proven optimal on the matrix (Held-Karp, or
        at most two orders exist).
    order_method : str
        ``'held_karp'``, ``'colony'`` or ``'trivial'``.
    order_cost : float
        The order's cost on the matrix [cells, weighted].
    colony_iterations : int
        Iterations the order colony ran (0 without it).
    legs : tuple of TourLeg
        In visiting order, the last to the fixed end if any.
    waypoints_cells : ndarray of intp, shape (K, 2)
        The joined path through every stop.
    waypoints_world : ndarray of float, shape (K, 2)
        The same [m].
    stop_waypoint_index : tuple of int
        Where each visited stop (then the end) is in ``waypoints_cells``.
    length_m : float
        Length of the joined path [m].
    objective : float
        J of the joined path [m] (:func:`.objective.path_objective`).
    costs : LegCosts
        The matrix and the kept fields.
    time_fields_s, time_order_s, time_legs_s, time_total_s : float
        Wall time of each stage and of the whole tour [s].

    """

    status: str
    reason: str
    order: tuple[int, ...]
    order_exact: bool
    order_method: str
    order_cost: float
    colony_iterations: int
    legs: tuple[TourLeg, ...]
    waypoints_cells: NDArray[np.intp]
    waypoints_world: NDArray[np.float64]
    stop_waypoint_index: tuple[int, ...]
    length_m: float
    objective: float
    costs: LegCosts
    time_fields_s: float
    time_order_s: float
    time_legs_s: float
    time_total_s: float

    @property
    def matrix(self) -> NDArray[np.float64]:
        """Return the leg-cost matrix, :attr:`LegCosts.matrix`."""
        return self.costs.matrix


def _workers(workers: int | None) -> int:
    if workers is not None:
        if int(workers) < 1:
            raise ValueError(f'workers must be >= 1, got {workers!r}')
        return int(workers)
    affinity = getattr(os, 'sched_getaffinity', None)
    return len(affinity(0)) if affinity is not None else (os.cpu_count() or 1)


def _deadline(budget_s, config: PlannerConfig, t_begin: float):
    """Return a callable giving the absolute deadline (or None) of the tour."""
    def deadline() -> float | None:
        if budget_s is None:
            budget = config.max_planning_time_s
        else:
            budget = budget_s() if callable(budget_s) else float(budget_s)
        return t_begin + budget if budget > 0 else None
    return deadline


def _cell(value) -> tuple[int, int] | None:
    """Return ``value`` as an integer ``(row, col)`` pair, or None when it is not one."""
    try:
        row, col = value
    except (TypeError, ValueError):
        return None
    for v in (row, col):
        if isinstance(v, bool) or not (hasattr(v, '__index__') or (
                isinstance(v, float) and v.is_integer())):
            return None
    return int(row), int(col)


def _checked_stops(planner: Planner, start_cell, stop_cells, end_cell,
                   config: PlannerConfig, max_stops: int):
    """Return the free start, the free stop cells (end last) and the requested cells."""
    grid = planner.grid
    count = len(stop_cells) + (end_cell is not None)
    if count > max_stops:
        raise TooManyStopsError(f'{count} stops (the end included) is more than max_stops = '
                                f'{max_stops}')
    start = _cell(start_cell)
    if start is None or not grid.contains(*start):
        raise StartOutsideMapError(f'start cell {start_cell!r} is not a cell of the '
                                   f'{grid.height} x {grid.width} (rows x cols) map')
    free_start = nearest_free_cell(grid.blocked, start, config.start_escape_m / grid.resolution_m)
    if free_start is None:
        raise StartOccupiedError(f'start cell {start} is blocked and no free cell lies within '
                                 f'start_escape_m = {config.start_escape_m} m')
    asked = list(stop_cells) + ([end_cell] if end_cell is not None else [])
    problems = []
    free, requested = [], [start]
    reach = config.goal_tolerance_m / grid.resolution_m
    for k, value in enumerate(asked):
        index = k if k < len(stop_cells) else None
        name = f'stop {k}' if index is not None else 'the end stop'
        cell = _cell(value)
        if cell is None or not grid.contains(*cell):
            problems.append((index, 'outside_map',
                             f'{name} {value!r} is outside the {grid.height} x {grid.width} '
                             f'(rows x cols) map'))
            continue
        moved = nearest_free_cell(grid.blocked, cell, reach)
        if moved is None:
            problems.append((index, 'occupied',
                             f'{name} {cell} is blocked and no free cell lies within '
                             f'goal_tolerance_m = {config.goal_tolerance_m} m'))
            continue
        free.append(moved)
        requested.append(cell)
    _raise_problems(problems)
    return free_start, tuple(free), tuple(requested)


def _raise_problems(problems: list) -> None:
    if not problems:
        return
    index, why, _ = problems[0]
    text = '; '.join(sentence for _, _, sentence in problems)
    raise _ERRORS[why](f'{len(problems)} bad stop(s): {text}', index, why, tuple(problems))


def leg_costs(planner: Planner, start_cell: Sequence[int],
              stop_cells: Sequence[Sequence[int]], config: PlannerConfig | None = None, *,
              end_cell: Sequence[int] | None = None,
              field_memory_mb: float = DEFAULT_FIELD_MEMORY_MB,
              workers: int | None = None,
              budget_s: float | Callable[[], float] | None = None,
              should_stop: Callable[[], bool] | None = None,
              max_stops: int = DEFAULT_MAX_STOPS) -> LegCosts:
    """
    Return the leg-cost matrix of a tour from one cost-to-go field per stop.

    Parameters
    ----------
    planner : Planner
        On the inflated map (its cost layer is used with ``cost_weight``).
    start_cell : sequence of int
        ``(row, col)``.
    stop_cells : sequence of (row, col)
        The stops, in any order.
    config : PlannerConfig, optional
        ``astar_connectivity``, ``cost_weight``, ``goal_tolerance_m``,
        ``start_escape_m`` and ``max_planning_time_s`` are read.
    end_cell : sequence of int, optional
        A fixed last stop.
    field_memory_mb : float
        Memory the kept fields may take [MB]; 0 keeps none.
    workers : int, optional
        Threads computing fields at once; default the usable cores.
    budget_s : float or callable, optional
        Time budget [s] (a callable is read while the fields run); default
        ``config.max_planning_time_s``; 0 is none.
    should_stop : callable, optional
        True cancels.
    max_stops : int
        The most stops, the end included.

    Returns
    -------
    LegCosts

    Raises
    ------
    StartOutsideMapError, StartOccupiedError
        A bad start.
    StopOutsideMapError, StopOccupiedError, StopUnreachableError
        Bad stops (all of them named; ``index`` is the first).
    TooManyStopsError
        More than ``max_stops``.
    PlanningTimeoutError, PlanningCancelledError
        The budget ran out, or ``should_stop``, before every field was done.

    """
    t_begin = time.perf_counter()
    config = effective_config(config if config is not None else PlannerConfig())
    config.validate()
    start, stops, requested = _checked_stops(planner, start_cell, stop_cells, end_cell,
                                             config, max_stops)
    grid = planner.grid
    weight = float(config.cost_weight) if grid.cost is not None else 0.0
    cost = grid.cost if weight > 0.0 else None
    nodes = (start,) + stops
    distinct = list(dict.fromkeys(stops))
    budget_bytes = int(max(field_memory_mb, 0.0) * 1e6)
    scratch = ScratchPool()

    def field_of(cell):
        with scratch.borrow() as workspace:
            return cost_to_go(grid.blocked, cell, stop=stop, cell_cost=cost, cost_weight=weight,
                              connectivity=config.astar_connectivity, dtype=np.float32,
                              workspace=workspace)

    rows = np.array([n[0] for n in nodes]), np.array([n[1] for n in nodes])
    columns, kept, kept_bytes = {}, {}, 0
    done = 0
    with StopSignal(should_stop, _deadline(budget_s, config, t_begin)) as stop:
        with ThreadPoolExecutor(max_workers=_workers(workers),
                                thread_name_prefix='aaco-tour-field') as pool:
            try:
                stop.check('the leg-cost fields')
                # map() yields in order and lets go of each field once yielded.
                for cell, field in zip(distinct, pool.map(field_of, distinct)):
                    columns[cell] = field[rows].astype(np.float64)
                    if kept_bytes + field.nbytes <= budget_bytes:
                        kept[cell] = field
                        kept_bytes += field.nbytes
                    done += 1
            except (PlanningTimeoutError, PlanningCancelledError) as exc:
                raise type(exc)(f'{exc} (after {done} of {len(distinct)} leg-cost fields)') \
                    from None
    matrix = np.zeros((len(nodes), len(nodes)))
    for j, cell in enumerate(stops, start=1):
        matrix[:, j] = columns[cell]
        matrix[j, j] = 0.0
    problems = []
    for j in range(1, len(nodes)):
        if not math.isfinite(matrix[0, j]):
            index = j - 1 if j <= len(stop_cells) else None
            name = f'stop {index}' if index is not None else 'the end stop'
            problems.append((index, 'unreachable',
                             f'{name} {requested[j]} cannot be reached from the start '
                             f'{start}: no path on the inflated map'))
    _raise_problems(problems)
    fields = {j: kept[cell] for j, cell in enumerate(stops, start=1) if cell in kept}
    return LegCosts(start, stops, requested, end_cell is not None, matrix, fields,
                    config.astar_connectivity, weight, time.perf_counter() - t_begin,
                    len(distinct))


def _leg_from_field(planner: Planner, a, b, field, costs: LegCosts, config: PlannerConfig,
                    should_stop, scratch: ScratchPool) -> tuple[NDArray, NDArray]:
    """Return the guide down ``field`` from ``a`` and its smoothing, as the planner's 'astar'."""
    grid = planner.grid
    weight = costs.cost_weight
    cost = grid.cost if weight > 0.0 else None
    with StopSignal(should_stop) as cancel_only:
        if field is None:
            # A field not kept: computed again, in a workspace the legs share (fresh
            # arrays per leg would grow the heap by their size on every worker).
            with scratch.borrow() as workspace:
                field = cost_to_go(grid.blocked, b, stop=cancel_only, cell_cost=cost,
                                   cost_weight=weight, connectivity=costs.connectivity,
                                   dtype=np.float32, workspace=workspace)
        raw = descend(field, a, blocked=grid.blocked, cell_cost=cost, cost_weight=weight,
                      connectivity=costs.connectivity, stop=cancel_only)
        maps = ({'cost_run': planner.cost_run(), 'costly_cells': planner.costly_cells()}
                if weight > 0.0 else {})
        smoothed = smooth_paths(grid.blocked, [raw], config.smoothing, config.los_sample_step,
                                config.shortcut, cell_cost=cost, cost_weight=weight,
                                stop=cancel_only, **maps)[0]
        cancel_only.check('smoothing a leg')
    return raw, np.asarray(smoothed, dtype=np.intp)


def _plan_leg(planner: Planner, costs: LegCosts, from_node: int, to_node: int,
              config: PlannerConfig, reuse: bool, should_stop, deadline,
              scratch: ScratchPool) -> TourLeg:
    t0 = time.perf_counter()
    nodes = (costs.start_cell,) + costs.stop_cells
    a, b = nodes[from_node], nodes[to_node]
    res = planner.grid.resolution_m
    field = costs.fields.get(to_node)
    status = STATUS_SUCCESS
    if a == b:
        cells = np.array([a], dtype=np.intp)
        return TourLeg(from_node, to_node, cells, cells, 0.0, 'field', status, False,
                       time.perf_counter() - t0)
    if not reuse:
        def budget() -> float:
            # Planner.plan counts its budget from its own start; 0 is none.
            end = deadline()
            return 0.0 if end is None else max(end - t0, 1e-6)
        try:
            result = planner.plan(a, b, config, should_stop=should_stop, budget_s=budget)
            return TourLeg(from_node, to_node, result.raw_cells, result.waypoints_cells,
                           result.length_m, result.source, result.status, False,
                           time.perf_counter() - t0)
        except PlanningTimeoutError:
            status = STATUS_TIMEOUT  # no time left for the guide: guide + smoothing below
    raw, smoothed = _leg_from_field(planner, a, b, field, costs, config, should_stop, scratch)
    if config.smoothing != 'sampled' and not path_is_clear(planner.grid.blocked, smoothed):
        raise PlanningError(f'internal check failed: leg {from_node} -> {to_node} touches a '
                            f'blocked cell')
    length = float(np.hypot(*np.diff(smoothed, axis=0).T).sum()) * res
    return TourLeg(from_node, to_node, raw, smoothed, length, 'field', status,
                   field is not None, time.perf_counter() - t0)


def plan_tour(planner: Planner, start_cell: Sequence[int],
              stop_cells: Sequence[Sequence[int]], config: PlannerConfig | None = None, *,
              end_cell: Sequence[int] | None = None, exact_limit: int = 12,
              budget_s: float | Callable[[], float] | None = None,
              should_stop: Callable[[], bool] | None = None, seed: int | None = None,
              costs: LegCosts | None = None,
              field_memory_mb: float = DEFAULT_FIELD_MEMORY_MB,
              workers: int | None = None, max_stops: int = DEFAULT_MAX_STOPS) -> TourResult:
    """
    Plan a tour from ``start_cell`` through every stop in the best order; see the module notes.

    Parameters
    ----------
    planner : Planner
        On the inflated map.
    start_cell : sequence of int
        ``(row, col)``.
    stop_cells : sequence of (row, col)
        The stops to visit, in any order.
    config : PlannerConfig, optional
        The plan of every leg (``algorithm``, ``cost_weight``, smoothing, ...).
    end_cell : sequence of int, optional
        A fixed last stop, visited after all the others.
    exact_limit : int
        Orders of up to this many free stops are exact (Held-Karp, at most
        :data:`.ordering.HELD_KARP_MAX_STOPS`); the colony above.
    budget_s : float or callable, optional
        Time budget of the whole tour [s]; default ``config.max_planning_time_s``;
        0 is none.
    should_stop : callable, optional
        True cancels (:class:`.errors.PlanningCancelledError`).
    seed : int, optional
        Of the order colony; default ``config.seed`` (-1: a fresh one).
    costs : LegCosts, optional
        A matrix from :func:`leg_costs` for these very stops and the same
        connectivity and ``cost_weight``: the fields are not computed again
        (``time_fields_s`` is then 0; the fields' time is ``costs.time_s``).
    field_memory_mb, workers, max_stops
        As :func:`leg_costs`; ``workers`` plan the legs too.

    Returns
    -------
    TourResult

    Raises
    ------
    StartOutsideMapError, StartOccupiedError, BadStopError, TooManyStopsError
        Bad input (every bad stop named).
    PlanningTimeoutError
        The budget ran out before the matrix was known.
    PlanningCancelledError
        ``should_stop`` returned True.

    Examples
    --------
    >>> import numpy as np
    >>> from aaco_planner.core import GridMap
    >>> planner = Planner(GridMap(np.zeros((9, 9), bool)))
    >>> tour = plan_tour(planner, (0, 0), [(0, 8), (8, 8), (0, 4)],
    ...                  PlannerConfig(seed=1, algorithm='astar'))
    >>> tour.order, tour.order_exact, tour.waypoints_cells.tolist()
    ((2, 0, 1), True, [[0, 0], [0, 4], [0, 8], [8, 8]])

    """
    t_begin = time.perf_counter()
    config = effective_config(config if config is not None else PlannerConfig())
    if not 0 <= exact_limit <= HELD_KARP_MAX_STOPS:
        raise ValueError(f'exact_limit must be in 0..{HELD_KARP_MAX_STOPS}, got {exact_limit!r}')
    deadline = _deadline(budget_s, config, t_begin)

    def left() -> float:
        end = deadline()
        return 0.0 if end is None else max(end - time.perf_counter(), 1e-6)

    # Legs planned by Planner.plan compute their own fields: keep none for them.
    reuse = config.algorithm == 'astar' and config.downsample_factor == 1
    if costs is None:
        costs = leg_costs(planner, start_cell, stop_cells, config, end_cell=end_cell,
                          field_memory_mb=field_memory_mb if reuse else 0.0, workers=workers,
                          budget_s=budget_s,
                          should_stop=should_stop, max_stops=max_stops)
        time_fields = costs.time_s
    else:
        _check_costs(costs, planner, start_cell, stop_cells, end_cell, config)
        time_fields = 0.0
    n_stops = len(stop_cells)
    t_order = time.perf_counter()
    if seed is None:
        seed = config.seed if config.seed >= 0 else None
    # The colony leaves at least half of what is left to the legs.
    order_budget = _ORDER_CAP_S if deadline() is None else min(_ORDER_CAP_S, 0.5 * left())
    solved: OrderResult = solve_order(costs.matrix, fixed_end=costs.fixed_end,
                                      exact_limit=exact_limit, seed=seed,
                                      budget_s=order_budget, should_stop=should_stop)
    if should_stop is not None and should_stop():
        raise PlanningCancelledError('tour cancelled while ordering the stops')
    time_order = time.perf_counter() - t_order
    t_legs = time.perf_counter()
    visit = [0] + [int(node) for node in solved.order]
    scratch = ScratchPool()
    with ThreadPoolExecutor(max_workers=_workers(workers),
                            thread_name_prefix='aaco-tour-leg') as pool:
        legs = tuple(pool.map(
            lambda k: _plan_leg(planner, costs, visit[k], visit[k + 1], config, reuse,
                                should_stop, deadline, scratch),
            range(len(visit) - 1)))
    time_legs = time.perf_counter() - t_legs
    return _joined(planner, costs, solved, legs, config, n_stops, time_fields, time_order,
                   time_legs, t_begin)


def _check_costs(costs: LegCosts, planner: Planner, start_cell, stop_cells, end_cell,
                 config: PlannerConfig) -> None:
    """Refuse a :class:`LegCosts` made for other stops or another field setting."""
    start, stops, _ = _checked_stops(planner, start_cell, stop_cells, end_cell, config,
                                     len(costs.stop_cells))
    weight = float(config.cost_weight) if planner.grid.cost is not None else 0.0
    if (start, stops, end_cell is not None) != (costs.start_cell, costs.stop_cells,
                                                costs.fixed_end) \
            or (config.astar_connectivity, weight) != (costs.connectivity, costs.cost_weight):
        raise ValueError('costs were computed for other stops, another start or another '
                         'connectivity / cost_weight')


def _joined(planner: Planner, costs: LegCosts, solved: OrderResult, legs: tuple,
            config: PlannerConfig, n_stops: int, time_fields: float, time_order: float,
            time_legs: float, t_begin: float) -> TourResult:
    grid = planner.grid
    parts = [legs[0].waypoints_cells] if legs else [np.array([costs.start_cell], np.intp)]
    marks = []
    total = len(parts[0])
    for leg in legs[1:]:
        marks.append(total - 1)
        parts.append(leg.waypoints_cells[1:])
        total += len(leg.waypoints_cells) - 1
    if legs:
        marks.append(total - 1)
    cells = np.concatenate(parts).astype(np.intp)
    world = grid.cells_to_world(cells)
    weight = costs.cost_weight
    objective = path_objective(world, grid, weight, config.turn_weight).objective
    order = tuple(int(node) - 1 for node in solved.order if node <= n_stops)
    timed_out = solved.timed_out or any(leg.status == STATUS_TIMEOUT for leg in legs)
    reused = sum(leg.field_reused for leg in legs)
    method = {'held_karp': 'exact order (Held-Karp)', 'trivial': 'the only order(s)',
              'colony': f'order by the ant colony ({solved.iterations} iterations)'}
    reason = (f'{method.get(solved.method, solved.method)} of {n_stops} stop(s)'
              f'{" and a fixed end" if costs.fixed_end else ""}; {len(legs)} legs, '
              f'{reused} from the matrix fields'
              + ('; the time budget cut the order search or a leg' if timed_out else ''))
    return TourResult(
        status=STATUS_TIMEOUT if timed_out else STATUS_SUCCESS, reason=reason, order=order,
        order_exact=bool(solved.exact), order_method=solved.method,
        order_cost=order_cost(costs.matrix, solved.order),
        colony_iterations=solved.iterations, legs=legs, waypoints_cells=cells,
        waypoints_world=world, stop_waypoint_index=tuple(marks),
        length_m=float(sum(leg.length_m for leg in legs)), objective=float(objective),
        costs=costs, time_fields_s=time_fields, time_order_s=time_order,
        time_legs_s=time_legs, time_total_s=time.perf_counter() - t_begin)
