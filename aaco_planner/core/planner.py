"""
The planner facade: endpoints, planning grid, guide, colony, selection, result.

:class:`Planner` plans between two cells and keeps what depends on the map
alone between plans; :func:`plan` is a one-off call of it.  Both work on an
already inflated :class:`~aaco_planner.core.grid.GridMap`.  The CLI and the
ROS node reach the planner through :mod:`.request`, which answers requests in
world coordinates.

The stages of a plan, each in its own function below:

1. *endpoints*: check the cells, move a blocked start or goal to the nearest
   free cell within ``start_escape_m`` / ``goal_tolerance_m``;
2. *planning grid*: the map, or a coarser one (``downsample_factor``);
3. *guide*: the exact cost-to-go field from the goal (for the ``detour``
   heuristic) and the guide path: a walk down that field, or A* (always for
   ``astar_connectivity`` 16, a corridor or the paper's heuristics);
4. *colony*: the ants, seeded with the guide;
5. *selection*: the guide and the colony's distinct iteration-best paths are
   smoothed and the shortest is returned, so the result is never longer than
   guide + smoothing.  With ``shortcut='optimal'`` all are smoothed greedily
   first and only the guide and the best colony path by that length are
   smoothed optimally (optimal shortcutting costs tens of milliseconds on a
   long path); the guide is always among them.

``max_planning_time_s`` (or the caller's ``budget_s``) bounds every stage:
when it runs out in the colony, the best paths so far are smoothed and the
best returned (status ``timeout``); when it runs out before the guide exists,
:class:`~aaco_planner.core.errors.PlanningTimeoutError` is raised.  The final
smoothing itself always completes (milliseconds; it stops only on cancel).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
import math
import threading
import time
from typing import Callable, NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

from .astar import astar, path_length
from .colony import (ColonyOutcome, make_region, make_region_from_field, padded_free,
                     run_colony)
from .config import PlannerConfig, PRESETS
from .errors import (cell_text, GoalOccupiedError, GoalOutsideMapError, InvalidMapError,
                     NoAntArrivedError, NoPathError, PlanningError,
                     StartOccupiedError, StartOutsideMapError)
from .field import cost_to_go, descend
from .grid import GridMap
from .heuristics import HEURISTIC_REGISTRY
from .inflation import inflate_mask
from .line_of_sight import clear_run, segment_is_clear
from .objective import cell_path_objective, path_clearance, path_objective
from .result import PlanResult, STATUS_SUCCESS, STATUS_TIMEOUT
from .scratch import ScratchPool
from .smoothing import OptimalProgramme, path_is_clear, smooth_path, smooth_paths
from .stop import StopSignal

__all__ = ['Planner', 'ReplanCache', 'plan', 'nearest_free_cell',
           'effective_config', 'coarsen', 'coarsen_cost']

# What algorithm='aco' forces off (the paper's baseline); its colony parameters stay.
_TRADITIONAL_SWITCHES = ('algorithm', 'astar_init', 'heuristic', 'elite_weight', 'pruning_k',
                         'stagnation_limit', 'smoothing')
# Colony paths kept for the final smoothed-length comparison (besides the guide's).
_COLONY_CANDIDATES = 6
# With cost_weight or turn_weight: colony candidates kept, and from each iteration (16
# found the same J as 8 on the 22 warehouse pairs, and their greedy ranking took longer).
_WEIGHTED_CANDIDATES = 8
_WEIGHTED_PER_ITERATION = 4
# A replan keeps the rest of the last path when its start is this close to it [cells].
_LAST_PATH_REACH = 3.0
# ... or the raw path when its nearest cell is this close [cells].
_LAST_RAW_REACH = 20.0
# ... and joins it at the first of this many next points it sees, or by an A* inside
# the two points' bounding box grown by this many cells.
_LOCAL_MARGIN = 10
_LAST_PATH_JOINS = 16
# With optimal shortcuts: colony candidates smoothed optimally (besides the guide), the
# best by their greedy-smoothed length (one: on a 16 M-cell map two cost 0.3 s more for
# no shorter path, measured).
_OPTIMAL_FINALISTS = 1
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
        return config.replace(**{name: value for name, value in PRESETS['traditional'].items()
                                 if name in _TRADITIONAL_SWITCHES})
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


def coarsen_cost(cost: NDArray[np.floating], factor: int) -> NDArray[np.float32]:
    """
    Return the cost layer coarser by ``factor``: a coarse cell costs the most of its cells.

    Cells past the map edge cost 0 (the coarse cells they fall in are
    blocked anyway, see :func:`coarsen`).
    """
    height, width = cost.shape
    coarse_h, coarse_w = -(-height // factor), -(-width // factor)
    padded = np.zeros((coarse_h * factor, coarse_w * factor), dtype=np.float32)
    padded[:height, :width] = cost
    return padded.reshape(coarse_h, factor, coarse_w, factor).max(axis=(1, 3))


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
                    f'{grid.width} (rows x cols) map', cell=(row, col))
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


class _Endpoints(NamedTuple):
    start: tuple[int, int]
    goal: tuple[int, int]
    requested_start: tuple[int, int]
    requested_goal: tuple[int, int]


class _PlanningGrid(NamedTuple):
    blocked: NDArray[np.bool_]
    start: tuple[int, int]
    goal: tuple[int, int]
    factor: int
    #: The cost layer of the planning grid when the plan weighs it (cost_weight > 0).
    cost: NDArray[np.float32] | None = None
    #: ``cost_weight`` as the plan applies it (0 without a cost layer).
    cost_weight: float = 0.0


class _Guide(NamedTuple):
    cells: NDArray[np.intp] | None
    cost: float | None
    field: NDArray[np.float64] | None
    region_mask: NDArray[np.bool_] | None
    #: The cached state used, or the one to fill (None when not cacheable).
    state: _GoalState | None = None
    reused: bool = False
    #: The requested goal when the plan ran to a cached goal one step from it.
    tail: tuple[int, int] | None = None


@dataclass(eq=False)
class _GoalState:
    """What a plan to one goal leaves for the next plans to it."""

    field: NDArray[np.float32]
    #: The last returned waypoints to this goal (planning-grid cells), or None.
    last_path: NDArray[np.intp] | None = None
    #: The raw cell path those waypoints smooth.
    last_raw: NDArray[np.intp] | None = None
    #: The last colony's pheromone, sparse: moves as padded cell * 8 + move slot
    #: (regions differ between starts), and values (warm_start).
    tau_index: NDArray[np.int64] | None = None
    tau_value: NDArray[np.float32] | None = None
    #: The optimal-shortcut programme of the last guide, smoothed from the goal
    #: backwards (a replan's guide ends on the same cells).
    programme: OptimalProgramme | None = None

    @property
    def nbytes(self) -> int:
        total = self.field.nbytes
        for part in (self.last_path, self.last_raw, self.tau_index, self.tau_value,
                     self.programme):
            if part is not None:
                total += part.nbytes
        return total

    def keep_tau(self, tau: NDArray[np.float32] | None, region) -> None:
        """Keep the moves the colony marked (above the untouched level), sparsely."""
        if tau is None or not len(tau):
            self.tau_index = self.tau_value = None
            return
        marked = np.flatnonzero(tau > tau.min() * (1.0 + 1e-3))
        self.tau_index = region.cells[marked // 8].astype(np.int64) * 8 + marked % 8
        self.tau_value = tau[marked]

    def dense_tau(self, region) -> NDArray[np.float32] | None:
        """Return the kept pheromone on ``region``'s moves (0 where none was kept)."""
        if self.tau_index is None:
            return None
        tau = np.zeros(len(region.cells) * 8, dtype=np.float32)
        where = region.region_of[self.tau_index // 8]
        inside = where >= 0
        tau[where[inside].astype(np.int64) * 8 + self.tau_index[inside] % 8] = \
            self.tau_value[inside]
        return tau


class ReplanCache:
    """
    Per-goal planning state, bounded in memory, least recently used out.

    The cost-to-go field from a goal does not depend on the start, so a replan
    to the same goal (the robot on its way, Nav2 replanning once a second)
    needs no search: the guide is a walk down the cached field, the rest of
    the last path to that goal (from the point nearest the new start) is a
    candidate too, and with ``warm_start`` the colony starts from the last
    colony's pheromone (kept sparse: the moves it marked).  Keys
    are the goal cell of the planning grid plus everything the field depends
    on besides the map (the downsample factor); a :class:`Planner` belongs to
    one map, so a new map or a changed robot radius means a new planner and an
    empty cache.  A goal within one cell of a cached goal uses it.

    Parameters
    ----------
    max_mb : float
        Memory bound [MB] of the cached arrays; 0 caches nothing.

    """

    def __init__(self, max_mb: float) -> None:
        self.max_bytes = int(max_mb * 1e6)
        self._entries: OrderedDict[tuple, _GoalState] = OrderedDict()

    @property
    def nbytes(self) -> int:
        """Bytes held by the cached arrays."""
        return sum(state.nbytes for state in self._entries.values())

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        """Forget every entry."""
        self._entries.clear()

    def lookup(self, rest: tuple,
               goal: tuple[int, int]) -> tuple[tuple[int, int], _GoalState] | None:
        """Return ``(cached goal, state)`` for ``goal`` or a goal one cell from it."""
        for dr, dc in ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1),
                       (1, 1)):
            key = (goal[0] + dr, goal[1] + dc) + rest
            state = self._entries.get(key)
            if state is not None:
                self._entries.move_to_end(key)
                return (goal[0] + dr, goal[1] + dc), state
        return None

    def store(self, rest: tuple, goal: tuple[int, int], state: _GoalState) -> None:
        """Keep ``state`` for ``goal``, dropping the least recently used to fit the bound."""
        key = tuple(goal) + rest
        self._entries.pop(key, None)
        if state.nbytes > self.max_bytes:
            return
        self._entries[key] = state
        total = self.nbytes
        while total > self.max_bytes and self._entries:
            _, old = self._entries.popitem(last=False)
            total -= old.nbytes


class Planner:
    """
    Plans on one inflated grid, keeping what depends on the map alone.

    Parameters
    ----------
    grid : GridMap
        The map, already inflated by the robot radius.
    replan_cache_mb : float
        Memory bound of the per-goal :class:`ReplanCache` [MB]; 0 (the
        default) caches nothing.
    raw_grid : GridMap, optional
        The map before inflation (same shape and geometry): when given, the
        results carry the path's clearance (``clearance_min_m``,
        ``clearance_mean_m``), the distance to its obstacle cells.

    Notes
    -----
    The cost layer is ``grid.cost`` (see :func:`.costs.cost_layer`); with
    ``cost_weight`` or ``turn_weight`` > 0 every stage works on the one
    objective J of :func:`.objective.path_objective` (module notes of
    :func:`plan`).

    Examples
    --------
    >>> import numpy as np
    >>> planner = Planner(GridMap(np.zeros((5, 5), bool)))
    >>> planner.plan((0, 0), (4, 4), PlannerConfig(seed=1)).waypoints_cells.tolist()
    [[0, 0], [4, 4]]

    """

    def __init__(self, grid: GridMap, replan_cache_mb: float = 0.0, *,
                 raw_grid: GridMap | None = None) -> None:
        self.grid = grid
        self.raw_grid = self._checked_raw(raw_grid)
        self._free_padded: NDArray[np.uint8] | None = None
        self._cost_run: NDArray[np.uint8] | None = None
        self._costly_cells: NDArray[np.bool_] | None = None
        self.cache = ReplanCache(replan_cache_mb)
        # Plans may run on several threads at once; the cache is shared.
        self._cache_lock = threading.Lock()
        # The field's and the colony's big arrays, reused from plan to plan (one set per
        # running plan): fresh memory costs its page faults on every plan.
        self._scratch = ScratchPool()

    def free_padded(self) -> NDArray[np.uint8]:
        """Return the padded free mask of the full-resolution grid (made once)."""
        if self._free_padded is None:
            self._free_padded = padded_free(self.grid.blocked)
        return self._free_padded

    def cost_run(self) -> NDArray[np.uint8]:
        """Return :func:`.line_of_sight.clear_run` of the full-resolution grid (made once)."""
        if self._cost_run is None:
            self._cost_run = clear_run(self.grid.blocked, self.grid.cost)
        return self._cost_run

    def costly_cells(self) -> NDArray[np.bool_]:
        """Return where the full-resolution grid is blocked or has cost (made once)."""
        if self._costly_cells is None:
            self._costly_cells = self.cost_run() == 0
        return self._costly_cells

    def _checked_raw(self, raw_grid: GridMap | None) -> GridMap | None:
        if raw_grid is None:
            return None
        grid = self.grid
        if raw_grid.shape != grid.shape or (raw_grid.resolution_m, raw_grid.origin_x_m,
                                            raw_grid.origin_y_m) != (
                grid.resolution_m, grid.origin_x_m, grid.origin_y_m):
            raise InvalidMapError(
                f'raw_grid ({raw_grid.height} x {raw_grid.width} at {raw_grid.resolution_m} m, '
                f'origin ({raw_grid.origin_x_m}, {raw_grid.origin_y_m})) does not match the '
                f'planning grid ({grid.height} x {grid.width} at {grid.resolution_m} m, '
                f'origin ({grid.origin_x_m}, {grid.origin_y_m}))')
        return raw_grid

    def plan(self, start_cell: Sequence[int], goal_cell: Sequence[int],
             config: PlannerConfig | None = None, *,
             should_stop: Callable[[], bool] | None = None,
             budget_s: Callable[[], float] | None = None,
             raw_grid: GridMap | None = None, pheromone: bool = False) -> PlanResult:
        """Plan from ``start_cell`` to ``goal_cell``; see :func:`plan`."""
        t_begin = time.perf_counter()
        raw = self._checked_raw(raw_grid) if raw_grid is not None else self.raw_grid
        config = effective_config(config if config is not None else PlannerConfig())

        def deadline() -> float | None:
            budget = budget_s() if budget_s is not None else config.max_planning_time_s
            return t_begin + budget if budget > 0 else None

        with StopSignal(should_stop, deadline) as stop:
            result = self._plan(start_cell, goal_cell, config, stop, t_begin, should_stop,
                                budget_s, pheromone)
        if raw is not None and math.isnan(result.clearance_min_m):
            low, mean = path_clearance(result.waypoints_world, raw)
            result = replace(result, clearance_min_m=low, clearance_mean_m=mean,
                             time_total_s=time.perf_counter() - t_begin)
        return result

    def _cost_weight(self, config: PlannerConfig) -> float:
        """Return ``cost_weight`` as the plan applies it: 0 without a cost layer."""
        return float(config.cost_weight) if self.grid.cost is not None else 0.0

    def _candidate_options(self, config: PlannerConfig) -> dict:
        # Length-only: the iteration-best paths; weighted: more of them, since the ants'
        # raw score (the additive part of J) ranks the smoothed J less well than length.
        if self._weighs(config):
            return {'max_candidates': _WEIGHTED_CANDIDATES,
                    'per_iteration': _WEIGHTED_PER_ITERATION}
        return {'max_candidates': _COLONY_CANDIDATES}

    def _smoothing_maps(self, pgrid: _PlanningGrid) -> dict:
        """Return the per-map arrays of the cost-aware smoothing (full resolution only)."""
        if pgrid.cost_weight > 0.0 and pgrid.factor == 1:
            return {'cost_run': self.cost_run(), 'costly_cells': self.costly_cells()}
        return {}

    def _weighs(self, config: PlannerConfig) -> bool:
        """Tell whether the plan ranks by J rather than by length alone."""
        return self._cost_weight(config) > 0.0 or config.turn_weight > 0.0

    def _plan(self, start_cell, goal_cell, config: PlannerConfig, stop: StopSignal,
              t_begin: float, should_stop, budget_s, pheromone: bool) -> PlanResult:
        notes: list[str] = []
        ends = self._endpoints(start_cell, goal_cell, config, notes)
        if ends.start == ends.goal:
            cells = np.array([ends.start], dtype=np.intp)
            return self._result(config, ends, notes, status=STATUS_SUCCESS,
                                reason='start and goal are the same free cell', raw=cells,
                                smoothed=cells, t_begin=t_begin)
        stop.check('endpoint checks')
        pgrid = self._planning_grid(ends, config, notes)
        times: dict[str, float] = {}
        try:
            guide, pgrid = self._guide(pgrid, config, stop, times)
        except NoPathError:
            if pgrid.factor > 1:
                # The coarse grid may close a gap the full grid leaves open.
                result = self.plan(ends.requested_start, ends.requested_goal,
                                   _full_resolution(config, t_begin),
                                   should_stop=should_stop, budget_s=_rest(budget_s, t_begin),
                                   pheromone=pheromone)
                return replace(result, reason=f'{result.reason} (the coarse grid closed the '
                                              f'way; planned at full resolution)')
            raise NoPathError(
                f'no path from cell {cell_text(ends.start, self.grid)} to cell '
                f'{cell_text(ends.goal, self.grid)}: they are not connected on the inflated map',
                start_cell=ends.start, goal_cell=ends.goal) from None
        outcome = self._colony(pgrid, guide, config, stop, times, pheromone)
        return self._select(ends, pgrid, guide, outcome, config, notes, times, t_begin,
                            should_stop, budget_s, pheromone)

    # -- stages ----------------------------------------------------------

    def _endpoints(self, start_cell, goal_cell, config: PlannerConfig,
                   notes: list[str]) -> _Endpoints:
        grid = self.grid
        requested_start = _check_cell(grid, start_cell, 'start')
        requested_goal = _check_cell(grid, goal_cell, 'goal')
        res = grid.resolution_m
        start = nearest_free_cell(grid.blocked, requested_start, config.start_escape_m / res)
        if start is None:
            raise StartOccupiedError(
                f'start cell {cell_text(requested_start, grid)} is blocked and no free cell '
                f'lies within start_escape_m = {config.start_escape_m} m',
                cell=requested_start, radius_m=config.start_escape_m)
        goal = nearest_free_cell(grid.blocked, requested_goal, config.goal_tolerance_m / res)
        if goal is None:
            raise GoalOccupiedError(
                f'goal cell {cell_text(requested_goal, grid)} is blocked and no free cell '
                f'lies within goal_tolerance_m = {config.goal_tolerance_m} m',
                cell=requested_goal, radius_m=config.goal_tolerance_m)
        if start != requested_start:
            notes.append(f'start moved to free cell {cell_text(start, grid)}')
        if goal != requested_goal:
            notes.append(f'goal moved to free cell {cell_text(goal, grid)}')
        return _Endpoints(start, goal, requested_start, requested_goal)

    def _planning_grid(self, ends: _Endpoints, config: PlannerConfig,
                       notes: list[str]) -> _PlanningGrid:
        blocked = self.grid.blocked
        factor = config.downsample_factor
        weight = self._cost_weight(config)
        cost = self.grid.cost if weight > 0.0 else None
        if factor > 1:
            coarse = coarsen(blocked, factor)
            c_start = _coarse_endpoint(blocked, coarse, ends.start, factor)
            c_goal = _coarse_endpoint(blocked, coarse, ends.goal, factor)
            if c_start is not None and c_goal is not None and c_start != c_goal:
                return _PlanningGrid(coarse, c_start, c_goal, factor,
                                     None if cost is None else coarsen_cost(cost, factor), weight)
            notes.append('planned at full resolution (endpoints do not fit the coarse grid)')
        return _PlanningGrid(blocked, ends.start, ends.goal, 1, cost, weight)

    def _guide(self, pgrid: _PlanningGrid, config: PlannerConfig, stop: StopSignal,
               times: dict[str, float]) -> tuple[_Guide, _PlanningGrid]:
        """
        Return the cost-to-go field (when needed) and the guide path (aaco, astar).

        The planning grid comes back with the goal the guide plans to: a cached
        goal one cell from the requested one, which ``tail`` then names.
        """
        heuristic_field = HEURISTIC_REGISTRY[config.heuristic].needs_field
        wants_guide = config.algorithm in ('aaco', 'astar')
        corridor = config.corridor_radius_cells > 0 and config.algorithm == 'aaco'
        # The field (8- or 16-connected, as astar_connectivity says) serves the colony's
        # heuristic and, without a corridor, gives the guide too: a walk down it is an
        # optimal path; 'astar' (guide + smoothing) takes the same guide as 'aaco', so
        # A*-ACO is never longer than it.
        field_guide = heuristic_field and config.corridor_radius_cells == 0
        wants_field = heuristic_field and (config.algorithm == 'aaco' or (
            config.algorithm == 'astar' and field_guide))
        cells = cost = field = mask = None
        state = None
        tail = None
        reused = False
        rest = _cache_rest(pgrid, config)
        cacheable = wants_field and not corridor and self.cache.max_bytes > 0
        if cacheable:
            with self._cache_lock:
                hit = self.cache.lookup(rest, pgrid.goal)
            if hit is not None and hit[0] != pgrid.goal \
                    and not _is_move(pgrid.blocked, hit[0], pgrid.goal):
                hit = None
            if hit is not None:
                cached_goal, state = hit
                reused = True
                if cached_goal != pgrid.goal:
                    tail = pgrid.goal
                    pgrid = pgrid._replace(goal=cached_goal)
        t0 = time.perf_counter()
        # A* runs when the guide cannot come from the field: a corridor (the field is then
        # computed inside it) or no field at all.
        if wants_guide and not (field_guide and wants_field):
            cells, cost = astar(pgrid.blocked, pgrid.start, pgrid.goal, stop=stop,
                                connectivity=config.astar_connectivity,
                                cell_cost=pgrid.cost, cost_weight=pgrid.cost_weight)
            if pgrid.cost_weight > 0.0:
                cost = path_length(cells)
            times['astar'] = time.perf_counter() - t0
        if corridor and cells is not None:
            mask = np.zeros(pgrid.blocked.shape, dtype=bool)
            mask[cells[:, 0], cells[:, 1]] = True
            mask = inflate_mask(mask, float(config.corridor_radius_cells))
        if wants_field:
            t1 = time.perf_counter()
            if state is None:
                # float32: half the memory, and what the cache keeps (cold and reused
                # plans see the same field).
                with self._scratch.borrow() as workspace:
                    field = cost_to_go(pgrid.blocked, pgrid.goal, stop=stop, node_mask=mask,
                                       connectivity=config.astar_connectivity,
                                       cell_cost=pgrid.cost, cost_weight=pgrid.cost_weight,
                                       dtype=np.float32, workspace=workspace)
                if cacheable:
                    state = _GoalState(field)
            else:
                field = state.field
            times['field'] = time.perf_counter() - t1
            if not np.isfinite(field[pgrid.start]):
                raise NoPathError('the start is not connected to the goal')
            mask = None  # the region comes from the field itself
            if cells is None and wants_guide:
                t1 = time.perf_counter()
                cells = descend(field, pgrid.start, blocked=pgrid.blocked,
                                connectivity=config.astar_connectivity,
                                cell_cost=pgrid.cost, cost_weight=pgrid.cost_weight)
                cost = path_length(cells)
                times['astar'] = time.perf_counter() - t1
        return _Guide(cells, cost, field, mask, state, reused, tail), pgrid

    def _colony(self, pgrid: _PlanningGrid, guide: _Guide, config: PlannerConfig,
                stop: StopSignal, times: dict[str, float],
                pheromone: bool) -> ColonyOutcome | None:
        if config.algorithm == 'astar':
            return None
        t0 = time.perf_counter()
        state = guide.state
        if guide.reused:
            # A replan: the cached field already says where the goal is; a few iterations
            # (warm-started, with warm_start) re-find the corridor.
            if config.replan_iterations == 0:
                return None
            iterations = min(config.max_iterations, config.replan_iterations)
            config = config.replace(max_iterations=iterations,
                                    stagnation_limit=min(config.stagnation_limit, iterations))
        free = self.free_padded() if pgrid.factor == 1 else None
        if guide.field is not None:
            region = make_region_from_field(pgrid.blocked, guide.field, pgrid.start,
                                            config.region_detour, free_padded=free)
        else:
            region = make_region(pgrid.blocked, guide.region_mask, free_padded=free)
        goal = pgrid.goal
        rng = np.random.default_rng(None if config.seed < 0 else config.seed)
        warm = state is not None and config.warm_start
        initial_tau = state.dense_tau(region) if warm and guide.reused else None
        with self._scratch.borrow() as scratch:
            outcome = run_colony(pgrid.blocked, pgrid.start, goal, config, rng,
                                 region=region, field=guide.field, guide_cells=guide.cells,
                                 stop=stop, initial_tau=initial_tau, keep_tau=warm,
                                 cell_cost=pgrid.cost,
                                 resolution_m=self.grid.resolution_m * pgrid.factor,
                                 pheromone_map=pheromone, scratch=scratch,
                                 **self._smoothing_maps(pgrid),
                                 **self._candidate_options(config))
        if warm:
            state.keep_tau(outcome.tau, region)
        times['colony'] = time.perf_counter() - t0
        return outcome

    def _select(self, ends: _Endpoints, pgrid: _PlanningGrid, guide: _Guide,
                outcome: ColonyOutcome | None, config: PlannerConfig, notes: list[str],
                times: dict[str, float], t_begin: float, should_stop,
                budget_s, pheromone: bool) -> PlanResult:
        candidates = self._candidates(ends, pgrid, guide, outcome, notes)
        t0 = time.perf_counter()
        # The final smoothing completes even when the budget has run out; only a
        # cancellation stops it.
        with StopSignal(should_stop) as cancel_only:
            candidates, smoothed_all, fell_back = self._smooth_candidates(
                pgrid, guide, candidates, config, cancel_only)
            raw, smoothed, source, iteration, fell = self._best_candidate(
                ends, pgrid, candidates, smoothed_all, fell_back, config, cancel_only)
            cancel_only.check('smoothing')
        times['smoothing'] = time.perf_counter() - t0
        if config.smoothing == 'exact':
            # Not for the sampled test: a merged segment has other sample points, and a
            # thin obstacle its two pieces' samples saw may fall between them.
            smoothed = _drop_collinear(smoothed)
        self._remember(pgrid, guide, config, raw, smoothed)
        factor = pgrid.factor
        if config.smoothing != 'sampled' and not path_is_clear(self.grid.blocked, smoothed):
            # A safety net: by construction this does not happen; if it ever does,
            # the full-resolution plan is the one to trust.
            if factor > 1:
                return self.plan(ends.requested_start, ends.requested_goal,
                                 _full_resolution(config, t_begin), should_stop=should_stop,
                                 budget_s=_rest(budget_s, t_begin), pheromone=pheromone)
            raise NoPathError(f'internal check failed: the path from '
                              f'{cell_text(ends.start, self.grid)} to '
                              f'{cell_text(ends.goal, self.grid)} touches a blocked cell; '
                              f'refusing to return it',
                              start_cell=ends.start, goal_cell=ends.goal)
        if fell:
            notes.append(f'shortcut {config.shortcut} hit its work cap and fell back to greedy')
        timed_out = outcome is not None and outcome.timed_out
        guide_len = None
        if guide.cells is not None:
            guide_len = float(path_length(_join(ends.start, _to_fine(guide.cells, factor),
                                                ends.goal)) if factor > 1 else guide.cost)
        history = outcome.history * factor if outcome is not None else np.zeros(0)
        return self._result(
            config, ends, notes, status=STATUS_TIMEOUT if timed_out else STATUS_SUCCESS,
            reason=_reason(outcome, guide, source, iteration), raw=raw, smoothed=smoothed,
            t_begin=t_begin, times=times, astar_len=guide_len, iteration=iteration,
            outcome=outcome, history=history, source=source,
            pheromone=self._full_pheromone_map(outcome, factor), shortcut_fell_back=fell,
            reused=guide.reused)

    def _candidates(self, ends: _Endpoints, pgrid: _PlanningGrid, guide: _Guide,
                    outcome: ColonyOutcome | None, notes: list[str]) -> list[tuple]:
        """Return the raw paths to smooth as ``(cells, source, iteration)``, the guide's first."""
        candidates = []
        if guide.cells is not None:
            candidates.append((guide.cells, 'astar', 0))
        if outcome is not None:
            seen = {guide.cells.tobytes()} if guide.cells is not None else set()
            for _, iteration, cells in outcome.candidates:
                if cells.tobytes() not in seen:  # the colony often re-finds the guide
                    seen.add(cells.tobytes())
                    candidates.append((cells, 'colony', iteration))
        state = guide.state
        if guide.reused and state.last_path is not None and pgrid.factor == 1:
            rest = _rest_of_last_path(pgrid.blocked, state.last_path, pgrid.start)
            if rest is None:
                rest = _rest_of_last_raw(pgrid.blocked, state.last_raw, pgrid.start)
            if rest is not None:
                candidates.append((rest, 'last_plan', 0))
        if guide.tail is not None:
            # Planned to a cached goal one move away: the move to the asked goal closes it.
            tail = np.array([guide.tail], dtype=np.intp)
            candidates = [(np.vstack([raw, tail]), source, iteration)
                          for raw, source, iteration in candidates]
            notes.append(f'reused the cached state of goal {cell_text(pgrid.goal)}')
        elif guide.reused:
            notes.append('reused the cached cost-to-go field of this goal')
        if outcome is not None and outcome.warm_started:
            notes.append('colony warm-started from the cached pheromone')
        if not candidates:
            raise NoAntArrivedError(
                f'no ant reached the goal cell {cell_text(ends.goal, self.grid)} from '
                f'{cell_text(ends.start, self.grid)}: {outcome.stop_reason}',
                start_cell=ends.start, goal_cell=ends.goal)
        return candidates

    def _smooth_candidates(self, pgrid: _PlanningGrid, guide: _Guide, candidates: list[tuple],
                           config: PlannerConfig, cancel_only: StopSignal) -> tuple:
        """
        Smooth the candidates on the planning grid; return ``(candidates, smoothed, fell_back)``.

        All greedily; with ``shortcut='optimal'`` only the guide and the best
        few colony paths by their greedy-smoothed J, then optimally (those
        are the candidates returned).
        """
        weight = pgrid.cost_weight
        weighs = self._weighs(config)
        turn_cells = config.turn_weight / (self.grid.resolution_m * pgrid.factor)

        def rank(points: NDArray[np.intp]) -> float:
            # J on the planning grid [cells]; the length when nothing is weighed.
            if not weighs:
                return path_length(points)
            return cell_path_objective(points, pgrid.cost, weight, turn_cells)

        raws = [raw for raw, _, _ in candidates]
        # The cost walks jump across cost-free cells (the run made once per map).
        maps = self._smoothing_maps(pgrid)
        run, costly = maps.get('cost_run'), maps.get('costly_cells')
        smoothed_all, fell_back = smooth_paths(
            pgrid.blocked, raws, config.smoothing, config.los_sample_step, 'greedy',
            cell_cost=pgrid.cost, cost_weight=weight, stop=cancel_only,
            return_fallback=True, cost_run=run, costly_cells=costly)
        if config.shortcut != 'optimal':
            return candidates, smoothed_all, fell_back
        # Optimal shortcutting costs tens of ms a long path: rank the colony's
        # candidates by their greedy-smoothed length (J), then smooth the guide
        # and the best few optimally.
        order = sorted(range(1 if guide.cells is not None else 0, len(candidates)),
                       key=lambda k: rank(smoothed_all[k]))
        finalists = ([0] if guide.cells is not None else []) + order[:_OPTIMAL_FINALISTS]
        candidates = [candidates[k] for k in finalists]
        paths = [raws[k] for k in finalists]
        # With a cache, the guide is smoothed from the goal backwards: the next
        # plan to this goal descends the same field, its guide ends on the cells
        # this one ends on, and the programme over them is kept and reused.
        state = guide.state
        backwards = (state is not None and pgrid.factor == 1 and guide.cells is not None)
        if backwards:
            paths[0] = paths[0][::-1]
        smoothed_all, fell_back, programmes = smooth_paths(
            pgrid.blocked, paths, config.smoothing, config.los_sample_step,
            'optimal', cell_cost=pgrid.cost, cost_weight=weight, stop=cancel_only,
            return_fallback=True,
            programme=state.programme if backwards else None,
            return_programmes=True, cost_run=run, costly_cells=costly)
        if backwards:
            smoothed_all[0] = smoothed_all[0][::-1]
            if programmes[0] is not None:
                state.programme = programmes[0]
        return candidates, smoothed_all, fell_back

    def _best_candidate(self, ends: _Endpoints, pgrid: _PlanningGrid, candidates: list[tuple],
                        smoothed_all: list, fell_back: list, config: PlannerConfig,
                        cancel_only: StopSignal) -> tuple:
        """
        Return ``(raw, smoothed, source, iteration, fell_back)`` of the best candidate.

        On a coarse planning grid each is first brought to full resolution and
        smoothed there.  Best by J of the returned waypoints (or their length
        when nothing is weighed), then by the raw path's length.
        """
        factor = pgrid.factor
        weight = pgrid.cost_weight
        blocked = self.grid.blocked
        fine_cost = self.grid.cost if weight > 0.0 else None
        weighs = self._weighs(config)
        best = None
        for (raw, source, iteration), smoothed, fb in zip(candidates, smoothed_all, fell_back):
            if factor > 1:
                raw = _join(ends.start, _to_fine(raw, factor), ends.goal)
                smoothed, fb2 = smooth_path(
                    blocked, _join(ends.start, _to_fine(smoothed, factor), ends.goal),
                    config.smoothing, config.los_sample_step, config.shortcut,
                    cell_cost=fine_cost, cost_weight=weight, stop=cancel_only,
                    return_fallback=True)
                fb = fb or fb2
            if weighs:
                # The one objective J [m] of the returned waypoints.
                objective = path_objective(self.grid.cells_to_world(smoothed), self.grid,
                                           weight, config.turn_weight).objective
                key = (objective, path_length(raw))
            else:
                key = (path_length(smoothed), path_length(raw))
            if best is None or key < best[0]:
                best = (key, raw, smoothed, source, iteration, fb)
        return best[1:]

    def _remember(self, pgrid: _PlanningGrid, guide: _Guide, config: PlannerConfig,
                  raw: NDArray[np.intp], smoothed: NDArray[np.intp]) -> None:
        """Keep the goal's state (with the path, for the next replan) in the cache."""
        state = guide.state
        if state is None:
            return
        if pgrid.factor == 1 and guide.tail is None:
            state.last_path = np.asarray(smoothed, dtype=np.int32)
            state.last_raw = np.asarray(raw, dtype=np.int32)
        with self._cache_lock:
            self.cache.store(_cache_rest(pgrid, config), pgrid.goal, state)

    def _full_pheromone_map(self, outcome: ColonyOutcome | None,
                            factor: int) -> NDArray[np.float32] | None:
        """Return the colony's pheromone map at the map's resolution (None without one)."""
        if outcome is None or outcome.pheromone is None:
            return None
        if factor == 1:
            return outcome.pheromone
        return np.repeat(np.repeat(outcome.pheromone, factor, axis=0), factor,
                         axis=1)[:self.grid.height, :self.grid.width]

    def _result(self, config: PlannerConfig, ends: _Endpoints, notes: list[str], *,
                status: str, reason: str, raw, smoothed, t_begin: float,
                times: dict[str, float] | None = None, astar_len: float | None = None,
                iteration: int = 0, outcome: ColonyOutcome | None = None,
                history=None, source: str = 'astar', pheromone=None,
                shortcut_fell_back: bool = False, reused: bool = False) -> PlanResult:
        grid = self.grid
        times = times or {}
        length_cells = path_length(smoothed)
        if notes:
            reason = f'{reason} ({"; ".join(notes)})'
        world = grid.cells_to_world(smoothed)
        objective = path_objective(world, grid, self._cost_weight(config), config.turn_weight)
        return PlanResult(
            status=status, reason=reason,
            raw_cells=np.asarray(raw, dtype=np.intp),
            waypoints_cells=np.asarray(smoothed, dtype=np.intp),
            waypoints_world=world,
            length_cells=length_cells, length_m=length_cells * grid.resolution_m,
            raw_length_cells=path_length(raw), astar_length_cells=astar_len,
            iterations=int(iteration),
            iterations_run=outcome.iterations_run if outcome is not None else 0,
            best_length_per_iteration=np.asarray(
                history if history is not None else np.zeros(0), dtype=np.float64),
            dead_ants=outcome.dead_ants if outcome is not None else 0,
            ants_total=outcome.ants_total if outcome is not None else 0,
            ants_arrived=outcome.ants_arrived if outcome is not None else 0,
            time_astar_s=times.get('astar', 0.0), time_field_s=times.get('field', 0.0),
            time_colony_s=times.get('colony', 0.0),
            time_smoothing_s=times.get('smoothing', 0.0),
            time_total_s=time.perf_counter() - t_begin,
            start_cell=ends.start, goal_cell=ends.goal,
            requested_start_cell=ends.requested_start,
            requested_goal_cell=ends.requested_goal, source=source, pheromone=pheromone,
            shortcut_fell_back=shortcut_fell_back, reused=reused,
            objective=objective.objective, objective_length_m=objective.length_m,
            objective_cost=objective.cost, objective_turn=objective.turn)


def _reason(outcome: ColonyOutcome | None, guide: _Guide, source: str, iteration: int) -> str:
    """Return why the plan returned what it did."""
    if outcome is None and guide.reused:
        return (f'replan: the guide down the cached field and the rest of the last path, '
                f'smoothed; returned the {source} path')
    if outcome is None:
        return 'guide path (A*) with line-of-sight smoothing'
    return (f'{outcome.stop_reason}; returned the {source} path'
            + ('' if source == 'astar' else f' first found at iteration {iteration}'))


def _cache_rest(pgrid: _PlanningGrid, config: PlannerConfig) -> tuple:
    """Return what a cached field depends on besides the map and the goal."""
    return (pgrid.factor, pgrid.cost_weight, config.astar_connectivity)


def plan(grid: GridMap, start_cell: Sequence[int], goal_cell: Sequence[int],
         config: PlannerConfig | None = None, *,
         should_stop: Callable[[], bool] | None = None,
         budget_s: Callable[[], float] | None = None,
         raw_grid: GridMap | None = None, pheromone: bool = False) -> PlanResult:
    """
    Plan a collision-free path on an inflated grid.

    Parameters
    ----------
    grid : GridMap
        The map, already inflated by the robot radius.
    start_cell, goal_cell : sequence of int
        ``(row, col)`` cells.
    config : PlannerConfig, optional
        Defaults to ``PlannerConfig()`` (the measured best A*-ACO).
    should_stop : callable, optional
        Polled during every stage; when it returns True the plan stops with
        :class:`PlanningCancelledError` (a node shutting down uses it).
    budget_s : callable, optional
        Returns the current time budget [s] (0 is none), read while the plan
        runs, so a changed budget applies at once; default
        ``config.max_planning_time_s``.
    raw_grid : GridMap, optional
        The map before inflation (same geometry as ``grid``): the result then
        carries the path's clearance; NaN without it.
    pheromone : bool
        Fill :attr:`PlanResult.pheromone` with the colony's pheromone map (a
        full-map array, 0.1-0.3 s on 16 M cells); None without it.

    Returns
    -------
    PlanResult
        Status ``'success'``, or ``'timeout'`` when the budget ran out in the
        colony (the best path found so far, the guide's at least, is returned).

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
    PlanningTimeoutError
        The budget ran out before any path was found.
    PlanningCancelledError
        ``should_stop`` returned True.

    Notes
    -----
    See the module notes for the stages.  With ``downsample_factor`` f > 1
    the search runs on a grid f times coarser (a coarse cell is blocked when
    any of its cells is), the endpoints connect to it by straight clear
    segments, and a last smoothing pass runs on the full grid; every segment
    is still clear on the full grid.

    With ``cost_weight`` > 0 (and a cost layer ``grid.cost``) or
    ``turn_weight`` > 0 the plan optimises J = length + cost_weight *
    integral of cost ds + turn_weight * turning
    (:func:`.objective.path_objective`): the guide and the cost-to-go field
    weigh each step by ``1 + cost_weight * mean cost`` of its cells, so do
    the ants' moves and the detour heuristic; smoothing takes a shortcut only
    when it does not raise length + cost_weight * cost; the candidate with
    the lowest J is returned (the guide + the same smoothing among them).
    With both weights 0 the plan is the length-only one, exactly.  On a
    coarse grid a coarse cell costs the most of its cells.

    """
    return Planner(grid).plan(start_cell, goal_cell, config, should_stop=should_stop,
                              budget_s=budget_s, raw_grid=raw_grid, pheromone=pheromone)


def _rest(budget_s, t_begin: float):
    """Return the budget callable for a re-plan that started at ``t_begin``."""
    if budget_s is None:
        return None

    def rest() -> float:
        budget = budget_s()
        return max(budget - (time.perf_counter() - t_begin), 1e-6) if budget > 0 else 0.0
    return rest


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


def _rest_of_last_path(blocked: NDArray[np.bool_], last: NDArray[np.integer],
                       start: tuple[int, int]) -> NDArray[np.intp] | None:
    """
    Return ``start`` joined to the rest of the last path to this goal, or None.

    The rest begins after the segment of ``last`` nearest ``start`` (a robot on
    its way is on or near it, at most ``_LAST_PATH_REACH`` cells off); the
    joining segment goes to the first of the next few points it sees (exact test).
    """
    pts = np.asarray(last, dtype=np.float64)
    if len(pts) < 2:
        return None
    a, b = pts[:-1], pts[1:]
    d = b - a
    p = np.asarray(start, dtype=np.float64)
    t = np.clip(((p - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-12), 0.0, 1.0)
    dist = np.hypot(*(a + t[:, None] * d - p).T)
    i = int(np.argmin(dist))
    if dist[i] > _LAST_PATH_REACH:
        return None
    rest = np.asarray(last[i + 1:], dtype=np.intp)
    for k in range(min(len(rest), _LAST_PATH_JOINS)):
        if tuple(rest[k]) == tuple(start):
            return rest[k:]
        if segment_is_clear(blocked, start, rest[k]):
            return np.vstack([np.array([start], dtype=np.intp), rest[k:]])
    # No straight join (the start rounds off the segment it is on): a short A* to the
    # next waypoint, in a window around the two.
    join = _local_astar(blocked, start, tuple(rest[0]))
    if join is None:
        return None
    return np.vstack([join[:-1], rest])


def _local_astar(blocked: NDArray[np.bool_], a: tuple[int, int],
                 b: tuple[int, int]) -> NDArray[np.intp] | None:
    """Return an A* path from ``a`` to ``b`` inside their bounding box plus a margin, or None."""
    height, width = blocked.shape
    r0 = max(0, min(a[0], b[0]) - _LOCAL_MARGIN)
    r1 = min(height, max(a[0], b[0]) + _LOCAL_MARGIN + 1)
    c0 = max(0, min(a[1], b[1]) - _LOCAL_MARGIN)
    c1 = min(width, max(a[1], b[1]) + _LOCAL_MARGIN + 1)
    try:
        cells, _ = astar(blocked[r0:r1, c0:c1], (a[0] - r0, a[1] - c0), (b[0] - r0, b[1] - c0))
    except PlanningError:
        return None
    return cells + np.array([r0, c0], dtype=np.intp)


def _rest_of_last_raw(blocked: NDArray[np.bool_], raw: NDArray[np.integer] | None,
                      start: tuple[int, int]) -> NDArray[np.intp] | None:
    """
    Return ``start`` joined to the rest of the last raw cell path, or None.

    The join is a short A* from ``start`` to the raw path's cell nearest it (at
    most ``_LAST_RAW_REACH`` cells away), so the candidate is a valid cell path.
    """
    if raw is None or len(raw) < 2:
        return None
    cells = np.asarray(raw, dtype=np.intp)
    dist = np.hypot(cells[:, 0] - start[0], cells[:, 1] - start[1])
    j = int(np.argmin(dist))
    if dist[j] > _LAST_RAW_REACH:
        return None
    if dist[j] == 0:
        return cells[j:]
    join = _local_astar(blocked, start, tuple(cells[j]))
    if join is None:
        return None
    return np.vstack([join[:-1], cells[j:]])


def _drop_collinear(points: NDArray[np.intp]) -> NDArray[np.intp]:
    """
    Drop waypoints that lie on the segment between their neighbours.

    Optimal shortcutting may keep such points (equal lengths tie); the segment
    through them touches exactly the cells its two pieces touch, so the path
    and its clearance are unchanged.
    """
    pts = np.asarray(points, dtype=np.intp)
    if len(pts) < 3:
        return pts
    keep = [0]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[keep[-1]], pts[k], pts[k + 1]
        ab, bc = b - a, c - b
        straight = ab[0] * bc[1] - ab[1] * bc[0] == 0 and ab[0] * bc[0] + ab[1] * bc[1] > 0
        if not straight:
            keep.append(k)
    keep.append(len(pts) - 1)
    return pts[keep]


def _is_move(blocked: NDArray[np.bool_], a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Tell whether ``a`` -> ``b`` is one legal 8-connected move (no corner cutting)."""
    dr, dc = b[0] - a[0], b[1] - a[1]
    if max(abs(dr), abs(dc)) != 1 or blocked[b] or blocked[a]:
        return False
    return not (dr and dc) or not (blocked[a[0] + dr, a[1]] or blocked[a[0], a[1] + dc])
