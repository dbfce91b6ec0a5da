"""The result of one plan."""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['PlanResult', 'STATUS_SUCCESS', 'STATUS_TIMEOUT', 'OBJECTIVE_KEYS', 'objective_values']

#: The plan ran to its stopping rule.
STATUS_SUCCESS = 'success'
#: ``max_planning_time_s`` ran out; the best path found so far is returned.
STATUS_TIMEOUT = 'timeout'
#: The objective J, its parts and the path's clearance, under the names ``/diagnostics``
#: and ``aaco_plan --json`` report them (the :class:`PlanResult` attributes).
OBJECTIVE_KEYS = ('objective', 'objective_length_m', 'objective_cost', 'objective_turn',
                  'clearance_min_m', 'clearance_mean_m')


@dataclass(frozen=True, eq=False)
class PlanResult:
    """
    A planned path with its statistics.

    Cells are ``(row, col)`` integer pairs of the grid the plan was made on;
    world points are ``(x, y)`` metres.  A result always carries a path: a
    failed plan raises a :class:`~aaco_planner.core.errors.PlanningError`
    instead.

    Attributes
    ----------
    status : str
        ``'success'`` or ``'timeout'`` (budget ran out, best path so far).
    reason : str
        One human-readable sentence on how the plan ended.
    raw_cells : ndarray of intp, shape (N, 2)
        The chosen 8-connected cell path, start first.  With
        ``downsample_factor`` f > 1 it is the coarse path's cell centres (f
        cells apart) joined to the exact start and goal cells.
    waypoints_cells : ndarray of intp, shape (K, 2)
        The smoothed waypoints (a subsequence of ``raw_cells``).
    waypoints_world : ndarray of float64, shape (K, 2)
        The smoothed waypoints at cell centres [m].
    length_cells, length_m : float
        Length of the smoothed path [cells], [m].
    raw_length_cells : float
        Length of ``raw_cells`` [cells].
    astar_length_cells : float or None
        Cost of the A* path [cells], when A* ran: its length with 8-connected
        moves; with ``astar_connectivity=16`` the cost with knight moves at
        sqrt(5), at most the length of its rasterised cells.
    iterations : int
        The iteration (1-based) at which the returned path's raw best was
        first found; 0 when the A* path was returned.
    iterations_run : int
        Colony iterations executed.
    best_length_per_iteration : ndarray of float64
        Best raw length found so far, after each iteration [cells] (with
        ``downsample_factor`` f > 1: coarse lengths times f).
    dead_ants : int
        Ants that ended without reaching the goal, over all iterations.
    time_astar_s, time_colony_s, time_smoothing_s, time_total_s : float
        Wall time of each stage and of the whole plan [s] (``time_astar_s``
        is the guide's: A*, or the walk down the cost-to-go field).
    start_cell, goal_cell : tuple of int
        The cells planned between (after escape / goal tolerance moves).
    requested_start_cell, requested_goal_cell : tuple of int
        The cells asked for.
    source : str
        ``'astar'`` or ``'colony'``: which candidate was returned.
    pheromone : ndarray of float32, shape (H, W), or None
        Largest outgoing pheromone per cell after the last iteration, when the
        plan was asked for it (``plan(..., pheromone=True)``) and ran the colony.
    ants_total, ants_arrived : int
        Ants that walked, and those that reached the goal, over all iterations.
    time_field_s : float
        Wall time of the cost-to-go field from the goal [s].
    shortcut_fell_back : bool
        ``shortcut='optimal'`` hit its work cap and used greedy shortcuts.
    reused : bool
        The plan reused cached state of its goal (a :class:`Planner` replan).
    objective : float
        J of the returned waypoints [m]: ``objective_length_m + cost_weight *
        objective_cost + turn_weight * objective_turn``
        (:func:`~aaco_planner.core.objective.path_objective`; with no cost
        layer the cost part is 0, with both weights 0 J is the length).
    objective_length_m : float
        Length of the returned waypoints [m].
    objective_cost : float
        Integral of the grid's cost layer along them [m]; 0 without a layer.
    objective_turn : float
        Sum of their absolute heading changes [rad].
    clearance_min_m, clearance_mean_m : float
        Smallest and mean distance [m] from the path to the obstacle cells of
        the raw (uninflated) map, when the planner was given it
        (``raw_grid``); NaN otherwise.

    """

    status: str
    reason: str
    raw_cells: NDArray[np.intp]
    waypoints_cells: NDArray[np.intp]
    waypoints_world: NDArray[np.float64]
    length_cells: float
    length_m: float
    raw_length_cells: float
    astar_length_cells: float | None
    iterations: int
    iterations_run: int
    best_length_per_iteration: NDArray[np.float64]
    dead_ants: int
    time_astar_s: float
    time_colony_s: float
    time_smoothing_s: float
    time_total_s: float
    start_cell: tuple[int, int]
    goal_cell: tuple[int, int]
    requested_start_cell: tuple[int, int]
    requested_goal_cell: tuple[int, int]
    source: str
    pheromone: NDArray[np.float32] | None = field(default=None, repr=False)
    ants_total: int = 0
    ants_arrived: int = 0
    time_field_s: float = 0.0
    shortcut_fell_back: bool = False
    reused: bool = False
    objective: float = float('nan')
    objective_length_m: float = float('nan')
    objective_cost: float = float('nan')
    objective_turn: float = float('nan')
    clearance_min_m: float = float('nan')
    clearance_mean_m: float = float('nan')


def objective_values(result: PlanResult | None) -> dict[str, float]:
    """
    Return the objective J, its parts and the clearance of a result, by :data:`OBJECTIVE_KEYS`.

    Parameters
    ----------
    result : PlanResult or None
        A plan; None (no plan) gives NaN for every key.

    Returns
    -------
    dict
        ``{key: float}``: J [m] and its unweighted parts (length [m], the
        cost integral [m], the turning [rad]) as the plan computed them
        (:func:`.objective.path_objective`), and the clearance [m] from the
        raw map (NaN when the plan had no ``raw_grid``).

    Examples
    --------
    >>> sorted(objective_values(None).items())[0]
    ('clearance_mean_m', nan)

    """
    return {key: float(getattr(result, key)) if result is not None else math.nan
            for key in OBJECTIVE_KEYS}
