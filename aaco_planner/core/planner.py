"""
The planner facade: endpoints, A*, colony, smoothing, result.

:func:`plan` is the one entry point the CLI and the ROS node call.  It works
on an already inflated :class:`~aaco_planner.core.grid.GridMap`.
"""

from __future__ import annotations

from dataclasses import replace
import math
import time
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from .astar import astar, path_length
from .colony import build_graph, run_colony
from .config import PlannerConfig, PRESETS
from .errors import (GoalOccupiedError, GoalOutsideMapError, NoPathError,
                     PlanningCancelledError, PlanningTimeoutError, StartOccupiedError,
                     StartOutsideMapError)
from .grid import GridMap
from .inflation import inflate_mask
from .line_of_sight import segment_is_clear
from .result import PlanResult, STATUS_SUCCESS, STATUS_TIMEOUT
from .smoothing import path_is_clear, smooth_path, smooth_paths

__all__ = ['plan', 'plan_world', 'nearest_free_cell', 'effective_config', 'coarsen']

# Colony paths kept for the final smoothed-length comparison (besides A*'s).
_COLONY_CANDIDATES = 6
# How far (coarse cells) a blocked coarse endpoint looks for a visible free one.
_COARSE_ENDPOINT_REACH = 2


def effective_config(config: PlannerConfig) -> PlannerConfig:
    """
    Return the configuration the engine really runs.

    ``algorithm='aco'`` is the paper's traditional ACO: its improvement
    switches are forced off whatever the configuration says, while alpha,
    beta, rho, Q, ants and iterations are kept.
    """
    if config.algorithm == 'aco':
        return config.replace(**PRESETS['traditional'])
    return config


def nearest_free_cell(blocked: NDArray[np.bool_], cell: tuple[int, int],
                      radius_cells: float) -> tuple[int, int] | None:
    """
    Return the free cell nearest ``cell`` (centre distance <= ``radius_cells``).

    ``cell`` itself when it is free; ``None`` when no free cell is that close.
    Ties go to the smaller row, then the smaller column.
    """
    row, col = cell
    if not blocked[row, col]:
        return (row, col)
    reach = int(math.floor(radius_cells + 1e-9))
    if reach < 1:
        return None
    height, width = blocked.shape
    r0, r1 = max(0, row - reach), min(height, row + reach + 1)
    c0, c1 = max(0, col - reach), min(width, col + reach + 1)
    window = blocked[r0:r1, c0:c1]
    rows, cols = np.nonzero(~window)
    if len(rows) == 0:
        return None
    rows = rows + r0
    cols = cols + c0
    d2 = (rows - row) ** 2 + (cols - col) ** 2
    ok = d2 <= radius_cells * radius_cells + 1e-9
    if not ok.any():
        return None
    rows, cols, d2 = rows[ok], cols[ok], d2[ok]
    best = np.lexsort((cols, rows, d2))[0]
    return (int(rows[best]), int(cols[best]))


def coarsen(blocked: NDArray[np.bool_], factor: int) -> NDArray[np.bool_]:
    """
    Return the grid coarser by ``factor``: a coarse cell is blocked when any cell in it is.

    Blocks that stick out past the map edge count as blocked, so every free
    coarse cell lies wholly inside the map.
    """
    height, width = blocked.shape
    coarse_h, coarse_w = -(-height // factor), -(-width // factor)
    padded = np.ones((coarse_h * factor, coarse_w * factor), dtype=bool)
    padded[:height, :width] = blocked
    return padded.reshape(coarse_h, factor, coarse_w, factor).any(axis=(1, 3))


def _check_cell(grid: GridMap, cell: Sequence[int], which: str) -> tuple[int, int]:
    error = StartOutsideMapError if which == 'start' else GoalOutsideMapError
    try:
        row, col = cell
    except (TypeError, ValueError):
        raise error(f'{which} cell must be a (row, col) pair, got {cell!r}') from None
    for value in (row, col):
        if isinstance(value, bool) or not hasattr(value, '__index__'):
            if not (isinstance(value, float) and value.is_integer()):
                raise error(f'{which} cell must be integers (row, col), got {cell!r}')
    row, col = int(row), int(col)
    if not grid.contains(row, col):
        raise error(f'{which} cell (row {row}, col {col}) is outside the {grid.height} x '
                    f'{grid.width} (rows x cols) map')
    return row, col


def _to_fine(cells: NDArray[np.intp], factor: int) -> NDArray[np.intp]:
    return cells * factor + factor // 2


def _coarse_endpoint(fine_blocked: NDArray[np.bool_], coarse: NDArray[np.bool_],
                     cell: tuple[int, int], factor: int) -> tuple[int, int] | None:
    """Return a free coarse cell whose centre the fine ``cell`` sees (nearest first)."""
    base_r, base_c = cell[0] // factor, cell[1] // factor
    options = []
    for dr in range(-_COARSE_ENDPOINT_REACH, _COARSE_ENDPOINT_REACH + 1):
        for dc in range(-_COARSE_ENDPOINT_REACH, _COARSE_ENDPOINT_REACH + 1):
            r, c = base_r + dr, base_c + dc
            if 0 <= r < coarse.shape[0] and 0 <= c < coarse.shape[1] and not coarse[r, c]:
                fr, fc = r * factor + factor // 2, c * factor + factor // 2
                options.append(((fr - cell[0]) ** 2 + (fc - cell[1]) ** 2, r, c, fr, fc))
    for _, r, c, fr, fc in sorted(options):
        if segment_is_clear(fine_blocked, cell, (fr, fc)):
            return (r, c)
    return None


def plan(grid: GridMap, start_cell: Sequence[int], goal_cell: Sequence[int],
         config: PlannerConfig | None = None, *,
         should_stop: Callable[[], bool] | None = None,
         budget_s: Callable[[], float] | None = None) -> PlanResult:
    """
    Plan a collision-free path on an inflated grid.

    Parameters
    ----------
    grid : GridMap
        The map, already inflated by the robot radius.
    start_cell, goal_cell : sequence of int
        ``(row, col)`` cells.
    config : PlannerConfig, optional
        Defaults to ``PlannerConfig()`` (A*-ACO with the paper's parameters).
    should_stop : callable, optional
        Polled during A* and the colony; when it returns True the plan stops
        with :class:`PlanningCancelledError` (a node shutting down uses it).
    budget_s : callable, optional
        Returns the time budget of the whole plan [s] (0 is none), measured
        from the plan's start; called while the plan runs, so a budget changed
        meanwhile applies at once.  Overrides ``config.max_planning_time_s``.

    Returns
    -------
    PlanResult
        Status ``'success'``, or ``'timeout'`` when ``max_planning_time_s``
        ran out (the best path found so far, A*'s at least, is returned).

    Raises
    ------
    StartOutsideMapError, GoalOutsideMapError
        An endpoint is not a cell of the map.
    StartOccupiedError
        The start is blocked and no free cell lies within ``start_escape_m``.
    GoalOccupiedError
        The goal is blocked and no free cell lies within ``goal_tolerance_m``.
    NoPathError
        No path connects them (or no ant of traditional ACO reached the goal).
    PlanningCancelledError
        ``should_stop`` returned True.
    PlanningTimeoutError
        The budget ran out before A* found a path.

    Notes
    -----
    ``algorithm='aaco'``: A* runs first and seeds the pheromone; the colony
    then searches; the A* path and the colony's distinct iteration-best paths
    are each smoothed and the shortest smoothed one is returned, so the result
    is never longer than A* + smoothing.  ``'aco'``: the traditional colony
    alone.  ``'astar'``: A* + smoothing.  With ``downsample_factor`` f > 1 the
    search runs on a grid f times coarser (a coarse cell is blocked when any of
    its cells is), the endpoints connect to it by straight clear segments, and
    a last smoothing pass runs on the full grid; every segment is still clear
    on the full grid.

    """
    t_begin = time.perf_counter()
    config = effective_config(config if config is not None else PlannerConfig())
    requested_start = _check_cell(grid, start_cell, 'start')
    requested_goal = _check_cell(grid, goal_cell, 'goal')
    blocked = grid.blocked
    res = grid.resolution_m
    start = nearest_free_cell(blocked, requested_start, config.start_escape_m / res)
    if start is None:
        raise StartOccupiedError(
            f'start cell (row {requested_start[0]}, col {requested_start[1]}) is blocked and no '
            f'free cell lies within start_escape_m = {config.start_escape_m} m')
    goal = nearest_free_cell(blocked, requested_goal, config.goal_tolerance_m / res)
    if goal is None:
        raise GoalOccupiedError(
            f'goal cell (row {requested_goal[0]}, col {requested_goal[1]}) is blocked and no '
            f'free cell lies within goal_tolerance_m = {config.goal_tolerance_m} m')
    budget = _Budget(t_begin, budget_s if budget_s is not None
                     else (lambda: config.max_planning_time_s))
    deadline = budget if (budget_s is not None or config.max_planning_time_s > 0) else None
    rng = np.random.default_rng(None if config.seed < 0 else config.seed)
    moved = []
    if start != requested_start:
        moved.append(f'start moved to free cell {start}')
    if goal != requested_goal:
        moved.append(f'goal moved to free cell {goal}')

    if start == goal:
        cells = np.array([start], dtype=np.intp)
        return _result(grid, STATUS_SUCCESS, 'start and goal are the same free cell',
                       cells, cells, None, 0, 0, np.zeros(0), 0, (0.0, 0.0, 0.0), t_begin,
                       start, goal, requested_start, requested_goal, 'astar', None, moved)

    factor = config.downsample_factor
    plan_blocked, p_start, p_goal = blocked, start, goal
    if factor > 1:
        coarse = coarsen(blocked, factor)
        c_start = _coarse_endpoint(blocked, coarse, start, factor)
        c_goal = _coarse_endpoint(blocked, coarse, goal, factor)
        if c_start is None or c_goal is None or c_start == c_goal:
            factor = 1  # the coarse grid cannot serve these endpoints: plan at full resolution
            moved.append('planned at full resolution (endpoints do not fit the coarse grid)')
        else:
            plan_blocked, p_start, p_goal = coarse, c_start, c_goal

    t_astar = 0.0
    astar_cells = None
    astar_len = None
    if config.algorithm in ('aaco', 'astar'):
        t0 = time.perf_counter()
        try:
            astar_cells, astar_len = astar(plan_blocked, p_start, p_goal,
                                           should_stop=budget.stop_or_out_of_time(should_stop),
                                           connectivity=config.astar_connectivity)
        except PlanningCancelledError:
            if (should_stop is None or not should_stop()) and budget.exceeded():
                raise PlanningTimeoutError(
                    f'max_planning_time = {budget.current_s():g} s ran out during A*, before '
                    f'any path was found') from None
            raise
        except NoPathError:
            if factor > 1:
                # The coarse grid may close a gap the full grid leaves open.
                result = plan(grid, requested_start, requested_goal,
                              _full_resolution(config, t_begin), should_stop=should_stop,
                              budget_s=budget.remaining_fn())
                return replace(result, reason=f'{result.reason} (the coarse grid closed the way; '
                                              f'planned at full resolution)')
            raise NoPathError(
                f'no path from cell {start} to cell {goal}: they are not connected on the '
                f'inflated map') from None
        t_astar = time.perf_counter() - t0

    t_colony = 0.0
    outcome = None
    graph = None
    if config.algorithm != 'astar':
        t0 = time.perf_counter()
        node_mask = None
        if config.corridor_radius_cells > 0 and astar_cells is not None:
            node_mask = np.zeros(plan_blocked.shape, dtype=bool)
            node_mask[astar_cells[:, 0], astar_cells[:, 1]] = True
            node_mask = inflate_mask(node_mask, float(config.corridor_radius_cells))
        graph = build_graph(plan_blocked, node_mask)
        # The colony names the budget in its stop reason: the one in force now.
        colony_config = config.replace(max_planning_time_s=budget.current_s()) \
            if budget_s is not None else config
        outcome = run_colony(graph, p_start, p_goal, colony_config, rng, astar_cells=astar_cells,
                             deadline=deadline, max_candidates=_COLONY_CANDIDATES,
                             should_stop=should_stop)
        t_colony = time.perf_counter() - t0

    candidates = []
    if astar_cells is not None:
        candidates.append((astar_cells, 'astar', 0))
    if outcome is not None:
        seen = {astar_cells.tobytes()} if astar_cells is not None else set()
        for _, iteration, nodes in outcome.candidates:
            cells = graph.node_cells[nodes]
            if cells.tobytes() not in seen:  # the colony often re-finds the A* path
                seen.add(cells.tobytes())
                candidates.append((cells, 'colony', iteration))
    if not candidates:
        raise NoPathError(
            f'no ant reached the goal cell {goal} from {start} in {outcome.iterations_run} '
            f'iterations ({outcome.dead_ants} dead ants); {outcome.stop_reason}')

    t0 = time.perf_counter()
    smoothed_all = smooth_paths(plan_blocked, [raw for raw, _, _ in candidates],
                                config.smoothing, config.los_sample_step, config.shortcut)
    best = None
    for (raw, source, iteration), smoothed in zip(candidates, smoothed_all):
        if factor > 1:
            raw = _join(start, _to_fine(raw, factor), goal)
            smoothed = smooth_path(blocked, _join(start, _to_fine(smoothed, factor), goal),
                                   config.smoothing, config.los_sample_step, config.shortcut)
        key = (path_length(smoothed), path_length(raw))
        if best is None or key < best[0]:
            best = (key, raw, smoothed, source, iteration)
    t_smooth = time.perf_counter() - t0
    _, raw, smoothed, source, iteration = best
    if config.smoothing != 'sampled' and not path_is_clear(blocked, smoothed):
        # A safety net: by construction this does not happen; if it ever does,
        # the full-resolution plan is the one to trust.
        if factor > 1:
            return plan(grid, requested_start, requested_goal,
                        _full_resolution(config, t_begin), should_stop=should_stop,
                        budget_s=budget.remaining_fn())
        raise NoPathError(f'internal check failed: the path from {start} to {goal} touches a '
                          f'blocked cell; refusing to return it')

    timed_out = outcome is not None and outcome.timed_out
    if outcome is None:
        reason = 'A* path with line-of-sight smoothing'
        history = np.zeros(0)
        iterations_run = dead = 0
    else:
        reason = (f'{outcome.stop_reason}; returned the {source} path'
                  + ('' if source == 'astar' else f' first found at iteration {iteration}'))
        history = outcome.history
        iterations_run, dead = outcome.iterations_run, outcome.dead_ants
    pheromone = None
    if outcome is not None:
        pheromone = np.zeros(plan_blocked.size)
        pheromone[graph.node_cells[:, 0] * plan_blocked.shape[1] + graph.node_cells[:, 1]] = \
            outcome.pheromone
        pheromone = pheromone.reshape(plan_blocked.shape)
        if factor > 1:
            pheromone = np.repeat(np.repeat(pheromone, factor, axis=0), factor, axis=1)
            pheromone = pheromone[:grid.height, :grid.width]
    astar_len_cells = None if astar_len is None else float(
        path_length(_join(start, _to_fine(astar_cells, factor), goal)) if factor > 1
        else astar_len)
    return _result(grid, STATUS_TIMEOUT if timed_out else STATUS_SUCCESS, reason, raw, smoothed,
                   astar_len_cells, iteration, iterations_run, history * factor, dead,
                   (t_astar, t_colony, t_smooth), t_begin, start, goal, requested_start,
                   requested_goal, source, pheromone, moved)


class _Budget:
    """
    The whole plan's time budget, read again on every look (it may change while the plan runs).

    It also stands in for a float deadline: today's colony compares
    ``time.perf_counter() > deadline``, which Python turns into
    ``deadline.__lt__(now)``.
    """

    def __init__(self, t_begin: float, budget_s: Callable[[], float]) -> None:
        self._t_begin = t_begin
        self._budget_s = budget_s

    def current_s(self) -> float:
        """Return the budget now [s] (0: none)."""
        value = float(self._budget_s())
        return value if value > 0.0 else 0.0

    def exceeded(self, now: float | None = None) -> bool:
        """Tell whether the budget has run out."""
        budget = self.current_s()
        now = time.perf_counter() if now is None else now
        return budget > 0.0 and now - self._t_begin > budget

    def __lt__(self, now: float) -> bool:
        return self.exceeded(float(now))

    def __gt__(self, now: float) -> bool:
        return not self.exceeded(float(now))

    def stop_or_out_of_time(self, should_stop: Callable[[], bool] | None) -> Callable[[], bool]:
        """Return a ``should_stop`` that is also true once the budget has run out."""
        return lambda: bool(should_stop is not None and should_stop()) or self.exceeded()

    def remaining_fn(self) -> Callable[[], float]:
        """Return a budget callable for a plan started now: what is left of this one."""
        def remaining() -> float:
            budget = self.current_s()
            if budget <= 0.0:
                return 0.0
            return max(budget - (time.perf_counter() - self._t_begin), 1e-6)
        return remaining


def _full_resolution(config: PlannerConfig, t_begin: float) -> PlannerConfig:
    """Return ``config`` at full resolution, with what is left of its time budget."""
    budget = config.max_planning_time_s
    if budget > 0:
        budget = max(budget - (time.perf_counter() - t_begin), 1e-6)
    return config.replace(downsample_factor=1, max_planning_time_s=budget)


def _join(start: tuple[int, int], cells: NDArray[np.intp],
          goal: tuple[int, int]) -> NDArray[np.intp]:
    out = np.concatenate([np.array([start], dtype=np.intp), cells,
                          np.array([goal], dtype=np.intp)])
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.any(out[1:] != out[:-1], axis=1)
    return out[keep]


def _result(grid, status, reason, raw, smoothed, astar_len, iteration, iterations_run, history,
            dead, times, t_begin, start, goal, requested_start, requested_goal, source,
            pheromone, notes) -> PlanResult:
    length_cells = path_length(smoothed)
    if notes:
        reason = f'{reason} ({"; ".join(notes)})'
    return PlanResult(
        status=status, reason=reason,
        raw_cells=np.asarray(raw, dtype=np.intp),
        waypoints_cells=np.asarray(smoothed, dtype=np.intp),
        waypoints_world=grid.cells_to_world(smoothed),
        length_cells=length_cells, length_m=length_cells * grid.resolution_m,
        raw_length_cells=path_length(raw), astar_length_cells=astar_len,
        iterations=int(iteration), iterations_run=int(iterations_run),
        best_length_per_iteration=np.asarray(history, dtype=np.float64),
        dead_ants=int(dead), time_astar_s=times[0], time_colony_s=times[1],
        time_smoothing_s=times[2], time_total_s=time.perf_counter() - t_begin,
        start_cell=start, goal_cell=goal, requested_start_cell=requested_start,
        requested_goal_cell=requested_goal, source=source, pheromone=pheromone)


def plan_world(grid: GridMap, start_xy_m: Sequence[float], goal_xy_m: Sequence[float],
               config: PlannerConfig | None = None) -> PlanResult:
    """
    Plan between world points [m]; see :func:`plan`.

    Raises
    ------
    StartOutsideMapError, GoalOutsideMapError
        A point is not finite or lies outside the map.

    """
    cells = []
    for which, point, error in (('start', start_xy_m, StartOutsideMapError),
                                ('goal', goal_xy_m, GoalOutsideMapError)):
        try:
            x, y = (float(v) for v in point)
        except (TypeError, ValueError):
            raise error(f'{which} must be an (x, y) pair in metres, got {point!r}') from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise error(f'{which} ({x}, {y}) m is not finite')
        row, col = grid.world_to_cell(x, y)
        if not grid.contains(row, col):
            raise error(f'{which} ({x:.3f}, {y:.3f}) m is outside the map '
                        f'(x {grid.origin_x_m:.3f}..'
                        f'{grid.origin_x_m + grid.width * grid.resolution_m:.3f} m, '
                        f'y {grid.origin_y_m:.3f}..'
                        f'{grid.origin_y_m + grid.height * grid.resolution_m:.3f} m)')
        cells.append((row, col))
    return plan(grid, cells[0], cells[1], config)
