"""
The ant colony engine: traditional ACO and A*-ACO with one switch per improvement.

All ants of an iteration advance together, one vectorised numpy step for the
whole colony.  Per-plan tables (each node's neighbours sorted by distance to
the goal, ``eta**beta``) are computed once per plan.

Notes
-----
The rules are those of the specification (``ALGORITHM.md``) of the paper
"An A*-Guided Improved Ant Colony Optimization Algorithm for Mobile Robot Path
Planning".  For ant ``k`` at node ``i`` the next node
``j`` is drawn from its allowed set (passable, not yet visited, and with
pruning only the ``K`` allowed neighbours nearest the goal ``E``) with
probability proportional to ``tau_ij**alpha * eta_j**beta``.  Pheromone
lives on directed edges, 8 per node; after every iteration
``tau <- (1 - rho) tau + sum_k Q / L_k`` over the edges each arrived ant used,
plus ``e Q / L_best`` on the edges of the best path so far (elite).
An ant with no allowed move, or still walking after ``H * W`` steps, is dead
and deposits nothing.  Pheromone is kept above ``TAU_FLOOR`` so that long
runs with strong evaporation cannot underflow to zero (ours).

"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .astar import NEIGHBOUR_OFFSETS, path_length, STEP_COSTS
from .config import PlannerConfig
from .errors import PlanningCancelledError
from .smoothing import smooth_paths

__all__ = ['ColonyGraph', 'ColonyOutcome', 'build_graph', 'heuristic_eta', 'heuristic_log_eta',
           'run_colony',
           'TAU_FLOOR']

#: Smallest pheromone value kept on an edge (numerical guard, ours).
TAU_FLOOR = 1e-150
# An improvement smaller than this does not reset the stagnation counter [cells].
_IMPROVEMENT_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class ColonyGraph:
    """
    The free cells of a grid as nodes with their 8-neighbour table.

    Attributes
    ----------
    shape : tuple of int
        ``(H, W)`` of the grid.
    node_cells : ndarray of intp, shape (N, 2)
        ``(row, col)`` of each node.
    node_of : ndarray of int32, shape (H * W,)
        Node index of each flat cell, -1 where the cell is not a node.
    neighbours : ndarray of int32, shape (N, 8)
        Node index reached by each move of :data:`NEIGHBOUR_OFFSETS`, -1
        where the move is not passable (blocked, off the map, outside the node
        set, or a diagonal that would cut a corner).

    """

    shape: tuple[int, int]
    node_cells: NDArray[np.intp]
    node_of: NDArray[np.int32]
    neighbours: NDArray[np.int32]

    def node(self, cell: tuple[int, int]) -> int:
        """Return the node index of ``(row, col)``, -1 if it is not a node."""
        return int(self.node_of[cell[0] * self.shape[1] + cell[1]])


def build_graph(blocked: NDArray[np.bool_],
                node_mask: NDArray[np.bool_] | None = None) -> ColonyGraph:
    """
    Build the node graph of the free cells (within ``node_mask`` if given).

    Corner cutting is judged on ``blocked`` alone: a diagonal move between two
    nodes needs both side cells free, whether or not they are nodes.
    """
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    free = ~blocked
    nodes = free if node_mask is None else free & np.asarray(node_mask, dtype=bool)
    padded_nodes = np.zeros((height + 2, width + 2), dtype=bool)
    padded_nodes[1:-1, 1:-1] = nodes
    padded_free = np.zeros((height + 2, width + 2), dtype=bool)
    padded_free[1:-1, 1:-1] = free
    flat_nodes = np.flatnonzero(nodes)
    node_of = np.full(height * width, -1, dtype=np.int32)
    node_of[flat_nodes] = np.arange(len(flat_nodes), dtype=np.int32)
    rows, cols = np.divmod(flat_nodes, width)
    neighbours = np.full((len(flat_nodes), 8), -1, dtype=np.int32)
    for d, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        nr, nc = rows + dr, cols + dc
        ok = padded_nodes[nr + 1, nc + 1]
        if dr and dc:
            ok &= padded_free[rows + dr + 1, cols + 1] & padded_free[rows + 1, cols + dc + 1]
        target = np.where(ok, np.clip(nr, 0, height - 1) * width + np.clip(nc, 0, width - 1), 0)
        neighbours[:, d] = np.where(ok, node_of[target], -1)
    node_cells = np.stack([rows, cols], axis=1).astype(np.intp)
    return ColonyGraph((height, width), node_cells, node_of, neighbours)


def heuristic_log_eta(node_cells: NDArray[np.intp], start: tuple[int, int],
                      goal: tuple[int, int], config: PlannerConfig) -> NDArray[np.float64]:
    """
    Return ``log(eta_j)`` of every node for ``config.heuristic``.

    ``goal``: ``1 / d(j, E)``, with the goal itself taken as half a cell away
    (ours: ``1 / 0`` has no value).  ``bidirectional``:
    ``1 / (d(S, j) + d(j, E))``.  ``bidirectional_enhanced``:
    ``1 / (w_start d(S, j) + w_goal d(j, E) + epsilon)**gamma``, with the base
    kept above 1e-9 cells for the same reason.  Distances are Euclidean [cells].
    Logarithms, because ``eta**beta`` can overflow or underflow float64 within
    the allowed parameter ranges while the ratios that decide a move cannot.
    """
    cells = node_cells.astype(np.float64)
    d_goal = np.hypot(cells[:, 0] - goal[0], cells[:, 1] - goal[1])
    d_start = np.hypot(cells[:, 0] - start[0], cells[:, 1] - start[1])
    if config.heuristic == 'goal':
        return -np.log(np.maximum(d_goal, 0.5))
    if config.heuristic == 'bidirectional':
        return -np.log(np.maximum(d_start + d_goal, 0.5))
    base = config.w_start * d_start + config.w_goal * d_goal + config.heuristic_epsilon
    return -config.gamma * np.log(np.maximum(base, 1e-9))


def heuristic_eta(node_cells: NDArray[np.intp], start: tuple[int, int], goal: tuple[int, int],
                  config: PlannerConfig) -> NDArray[np.float64]:
    """Return the heuristic ``eta_j`` of every node; see :func:`heuristic_log_eta`."""
    return np.exp(heuristic_log_eta(node_cells, start, goal, config))


@dataclass(frozen=True, eq=False)
class ColonyOutcome:
    """
    What a colony run found.

    Attributes
    ----------
    best_nodes : ndarray of int32 or None
        Node sequence of the shortest path found, start to goal.
    best_length : float
        Its length [cells] as scored (raw, or smoothed with
        ``deposit_length='smoothed'``); ``inf`` when no ant arrived.
    best_iteration : int
        Iteration (1-based) at which it was first found; 0 if never.
    candidates : list of (float, int, ndarray)
        Distinct iteration-best paths as ``(length, iteration, nodes)``,
        shortest first.
    history : ndarray of float64
        Best length so far after each iteration.
    dead_ants : int
        Ants that did not reach the goal, over all iterations.
    iterations_run : int
        Iterations executed.
    timed_out : bool
        The deadline stopped the run.
    stop_reason : str
        Why the run stopped.
    pheromone : ndarray of float64, shape (N,)
        Largest outgoing pheromone of each node at the end.

    """

    best_nodes: NDArray[np.int32] | None
    best_length: float
    best_iteration: int
    candidates: list
    history: NDArray[np.float64]
    dead_ants: int
    iterations_run: int
    timed_out: bool
    stop_reason: str
    pheromone: NDArray[np.float64]


def run_colony(graph: ColonyGraph, start: tuple[int, int], goal: tuple[int, int],
               config: PlannerConfig, rng: np.random.Generator, *,
               astar_cells: NDArray[np.intp] | None = None,
               deadline: float | None = None, max_candidates: int = 8,
               should_stop: Callable[[], bool] | None = None) -> ColonyOutcome:
    """
    Run the colony from ``start`` to ``goal`` (``(row, col)`` nodes of ``graph``).

    Parameters
    ----------
    graph : ColonyGraph
        Nodes and moves.
    start, goal : tuple of int
        Cells; both must be nodes.
    config : PlannerConfig
        Colony parameters and improvement switches.
    rng : numpy.random.Generator
        The only source of randomness.
    astar_cells : ndarray, optional
        The A* path; with ``config.astar_init`` its edges start at
        ``tau_astar`` instead of ``tau_base``.
    deadline : float, optional
        ``time.perf_counter()`` value after which the run stops with the best
        path so far.
    max_candidates : int
        How many distinct iteration-best paths to keep for smoothing.
    should_stop : callable, optional
        Polled every iteration and every 8 steps; True stops the run with
        :class:`PlanningCancelledError`.

    """
    s_node, g_node = graph.node(start), graph.node(goal)
    # Scored by smoothed length: the smoothing sees only the colony's nodes
    # (a corridor's outside counts as blocked), which can only lengthen a score.
    score_smoothed = config.deposit_length == 'smoothed' and config.smoothing != 'none'
    score_blocked = (graph.node_of < 0).reshape(graph.shape) if score_smoothed else None
    score_cache: dict[bytes, float] = {}
    if s_node < 0 or g_node < 0:
        raise ValueError(f'start {start} and goal {goal} must be nodes of the graph')
    n_nodes = len(graph.node_cells)
    ants = config.ant_count
    max_steps = graph.shape[0] * graph.shape[1]

    # Per-plan tables: neighbour slots sorted by the neighbour's goal distance,
    # so pruning keeps the first K allowed slots.
    cells = graph.node_cells.astype(np.float64)
    d_goal = np.hypot(cells[:, 0] - goal[0], cells[:, 1] - goal[1])
    nbr = graph.neighbours
    valid = nbr >= 0
    key = np.where(valid, d_goal[np.where(valid, nbr, 0)], np.inf)
    order = np.argsort(key, axis=1, kind='stable')
    nbr_s = np.take_along_axis(nbr, order, axis=1)
    valid_s = nbr_s >= 0
    cost_s = STEP_COSTS[order]
    # eta_j**beta per slot, scaled so each node's best slot is 1: only ratios
    # within a node's row matter to the roulette wheel, and this keeps them finite.
    log_heur = config.beta * heuristic_log_eta(graph.node_cells, start, goal, config)
    log_heur_s = np.where(valid_s, log_heur[np.where(valid_s, nbr_s, 0)], -np.inf)
    row_max = log_heur_s.max(axis=1, keepdims=True)
    row_max[~np.isfinite(row_max)] = 0.0
    heur_s = np.exp(log_heur_s - row_max)
    prune_k = config.pruning_k if config.pruning_k < 8 else 0

    tau = np.full((n_nodes, 8), config.tau_base, dtype=np.float64)
    if config.astar_init and astar_cells is not None and len(astar_cells) > 1:
        path_nodes = graph.node_of[astar_cells[:, 0] * graph.shape[1] + astar_cells[:, 1]]
        if np.all(path_nodes >= 0):
            u, v = path_nodes[:-1], path_nodes[1:]
            slot = np.argmax(nbr_s[u] == v[:, None], axis=1)
            tau[u, slot] = config.tau_astar
    alpha = config.alpha
    rho = config.rho
    q = config.q

    # Tabu lists, flat: ant a may still enter node j when free_to_enter[a * stride + j].
    # Impassable slots point at a sentinel node (index n_nodes) that no ant may
    # ever enter, so one lookup answers "passable and not yet visited".
    stride = n_nodes + 1
    nbr_t = np.where(valid_s, nbr_s, n_nodes).astype(np.int64)
    free_to_enter = np.ones(ants * stride, dtype=bool)
    ant_offset = np.arange(ants, dtype=np.int64) * stride
    free_to_enter[ant_offset + n_nodes] = False
    all_ants = np.arange(ants)
    slot_rows = np.arange(ants)
    best_nodes = None
    best_from = best_slot = None
    best_length = math.inf
    best_iteration = 0
    candidates: dict[bytes, tuple[float, int, NDArray[np.int32]]] = {}
    history = []
    dead_total = 0
    stagnant = 0
    timed_out = False
    stop_reason = f'reached max_iterations = {config.max_iterations}'
    iteration = 0
    for iteration in range(1, config.max_iterations + 1):
        # tau only changes between iterations, so the move weights are fixed within one.
        weight = heur_s * (tau if alpha == 1.0 else tau ** alpha)
        free_to_enter[ant_offset + s_node] = False
        arrived = np.zeros(ants, dtype=bool)
        act = all_ants
        act_offset = ant_offset
        c = np.full(ants, s_node, dtype=np.int64)
        rec_ant, rec_from, rec_slot, rec_to = [], [], [], []
        steps = 0
        while len(act):
            cand = nbr_t[c]
            allowed = free_to_enter[act_offset[:, None] + cand]
            if prune_k:
                allowed &= allowed.cumsum(1) <= prune_k
            w = weight[c]
            w *= allowed
            cw = w.cumsum(1)
            total = cw[:, -1]
            if not total.all():
                stuck_w = (total <= 0.0) & allowed.any(axis=1)
                if stuck_w.any():  # weights underflowed: choose uniformly among allowed
                    cw[stuck_w] = np.cumsum(allowed[stuck_w], axis=1)
                    total = cw[:, -1]
                moving = total > 0.0
                dead_total += int((~moving).sum())
                act, act_offset, c, cand, cw, total = (
                    act[moving], act_offset[moving], c[moving], cand[moving], cw[moving],
                    total[moving])
                if not len(act):
                    break
            r = rng.random(len(act))
            r *= total
            # u * total can round up to total (subnormal weights); stay below it so
            # the wheel always lands on a slot of positive weight.
            np.minimum(r, np.nextafter(total, 0.0), out=r)
            choice = (cw <= r[:, None]).sum(1)
            np.minimum(choice, 7, out=choice)
            nxt = cand[slot_rows[:len(act)], choice]
            free_to_enter[act_offset + nxt] = False
            rec_ant.append(act)
            rec_from.append(c)
            rec_slot.append(choice)
            rec_to.append(nxt)
            reached = nxt == g_node
            if reached.any():
                arrived[act[reached]] = True
                keep = ~reached
                act, act_offset, nxt = act[keep], act_offset[keep], nxt[keep]
            c = nxt
            steps += 1
            if steps >= max_steps:
                dead_total += len(act)
                break
            # Every 8 steps: one step is tens of microseconds alone, but on a loaded
            # machine a thread waiting for the GIL can make it milliseconds.
            if not steps & 7:
                if should_stop is not None and should_stop():
                    raise PlanningCancelledError(f'colony cancelled in iteration {iteration}')
                if deadline is not None and time.perf_counter() > deadline:
                    timed_out = True
                    dead_total += len(act)
                    break
        if rec_ant:
            rec_ant_a = np.concatenate(rec_ant)
            rec_from_a = np.concatenate(rec_from)
            rec_slot_a = np.concatenate(rec_slot)
            rec_to_a = np.concatenate(rec_to)
            free_to_enter[ant_offset[rec_ant_a] + rec_to_a] = True
            length = np.bincount(rec_ant_a, weights=cost_s[rec_from_a, rec_slot_a],
                                 minlength=ants)
        else:
            rec_ant_a = rec_from_a = rec_slot_a = rec_to_a = np.zeros(0, dtype=np.int64)
            length = np.zeros(ants)
        if timed_out and not arrived.any():
            history.append(best_length)
            break
        if score_smoothed and arrived.any():
            length = _smoothed_lengths(graph, score_blocked, g_node, arrived, rec_ant_a,
                                       rec_from_a, length, config, score_cache)

        tau *= 1.0 - rho
        if arrived.any():
            used = arrived[rec_ant_a]
            np.add.at(tau, (rec_from_a[used], rec_slot_a[used]), q / length[rec_ant_a[used]])
            it_best = int(np.flatnonzero(arrived)[np.argmin(length[arrived])])
            it_len = float(length[it_best])
            mine = rec_ant_a == it_best
            it_nodes = np.append(rec_from_a[mine], g_node).astype(np.int32)
            key_bytes = it_nodes.tobytes()
            if key_bytes not in candidates:
                candidates[key_bytes] = (it_len, iteration, it_nodes)
            if it_len < best_length - _IMPROVEMENT_EPS:
                best_length, best_iteration, best_nodes = it_len, iteration, it_nodes
                best_from, best_slot = rec_from_a[mine], rec_slot_a[mine]
                stagnant = 0
            else:
                stagnant += 1
        else:
            stagnant += 1
        if config.elite_weight > 0.0 and best_from is not None:
            tau[best_from, best_slot] += config.elite_weight * q / best_length
        np.maximum(tau, TAU_FLOOR, out=tau)
        history.append(best_length)
        if timed_out:
            break
        if config.stagnation_limit \
                and stagnant >= config.stagnation_limit:
            stop_reason = (f'best length unchanged for stagnation_limit = '
                           f'{config.stagnation_limit} iterations')
            break
        if deadline is not None and time.perf_counter() > deadline:
            timed_out = True
            break
        if should_stop is not None and should_stop():
            raise PlanningCancelledError(f'colony cancelled after iteration {iteration}')
    if timed_out:
        stop_reason = f'max_planning_time_s = {config.max_planning_time_s} ran out'
    kept = sorted(candidates.values(), key=lambda item: (item[0], item[1]))[:max_candidates]
    return ColonyOutcome(best_nodes, best_length, best_iteration, kept,
                         np.asarray(history, dtype=np.float64), dead_total, iteration,
                         timed_out, stop_reason, tau.max(axis=1))


def _smoothed_lengths(graph: ColonyGraph, blocked: NDArray[np.bool_], g_node: int,
                      arrived: NDArray[np.bool_], rec_ant: NDArray[np.int64],
                      rec_from: NDArray[np.int64], length: NDArray[np.float64],
                      config: PlannerConfig, cache: dict[bytes, float]) -> NDArray[np.float64]:
    """
    Return ``length`` with each arrived ant's entry replaced by its smoothed length.

    One batched greedy smoothing for the iteration's distinct new paths;
    ``cache`` (path bytes to length) spares re-found paths over the run.
    """
    ants = np.flatnonzero(arrived)
    used = arrived[rec_ant]
    owner = rec_ant[used]
    order = np.argsort(owner, kind='stable')  # each ant's moves, in step order
    owner = owner[order]
    visited = rec_from[used][order]
    lo = np.searchsorted(owner, ants, 'left')
    hi = np.searchsorted(owner, ants, 'right')
    goal_cell = graph.node_cells[g_node][None, :]
    paths = [np.vstack([graph.node_cells[visited[a:b]], goal_cell]) for a, b in zip(lo, hi)]
    keys = [p.tobytes() for p in paths]
    todo = {}
    for key, p in zip(keys, paths):
        if key not in cache:
            todo.setdefault(key, p)
    if todo:
        smoothed = smooth_paths(blocked, list(todo.values()), config.smoothing,
                                config.los_sample_step, 'greedy')
        for key, points in zip(todo, smoothed):
            cache[key] = path_length(points)
    out = length.copy()
    out[ants] = [cache[key] for key in keys]
    return out
