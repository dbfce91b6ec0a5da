"""
The ant colony engine: traditional ACO and A*-ACO with one switch per improvement.

The ants walk in a compiled kernel (numba, no GIL) on the padded planning
grid itself: moves are found on the fly (8 neighbours, no corner cutting),
so no node graph is built per plan.  The cells the colony may use (its
*region*: free cells, reachable ones when the cost-to-go field is known,
within the corridor when one is set) get a compact index; pheromone lives on
their 8 outgoing moves in float32 and evaporates lazily (one scale factor, so
an iteration costs what its ants walk, not what the map holds).

Notes
-----
The rules are those of the specification (``docs/ALGORITHM.md``).  For ant k
at node i the next node j is drawn from its allowed set (passable, in the
region, not yet visited, and with pruning only the K allowed moves with the
best pruning key, see :mod:`aaco_planner.core.heuristics`) with probability
proportional to ``tau_ij**alpha * eta**beta``.  After every iteration
``tau <- (1 - rho) tau + sum_k Q / L_k`` over the moves each arrived ant used,
plus ``e Q / L_best`` on the moves of the best path so far (elite).  An ant
with no allowed move is dead and deposits nothing; a walk cannot be longer
than the region, since visited cells are tabu.  Pheromone is read as at least
``TAU_FLOOR`` so that strong evaporation cannot underflow it to zero (ours).

"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .config import PlannerConfig
from .errors import PlanningCancelledError
from .heuristics import HEURISTIC_REGISTRY
from .jit import kernel, register_warm_up
from .line_of_sight import kernel_array
from .moves import path_length, weighted_step
from .objective import cell_path_objective
from .scratch import Scratch
from .smoothing import smooth_paths
from .stop import CANCELLED, OUT_OF_TIME, StopSignal

__all__ = ['ColonyOutcome', 'ColonyRegion', 'make_region',
           'make_region_from_field', 'padded_free', 'run_colony', 'TAU_FLOOR']

#: Smallest pheromone value an ant sees on a move (numerical guard, ours).
TAU_FLOOR = 1e-150
# An improvement smaller than this does not reset the stagnation counter [cells].
_IMPROVEMENT_EPS = 1e-9
# Lazy evaporation: the stored pheromone is rescaled when its factor falls below this.
_RESCALE_BELOW = 1e-15

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)
_STEP = np.array([1.0] * 4 + [math.sqrt(2.0)] * 4)


@dataclass(frozen=True, eq=False)
class ColonyRegion:
    """
    The cells the colony may use, on the grid padded by one blocked cell.

    Attributes
    ----------
    shape : tuple of int
        ``(H, W)`` of the planning grid.
    free : ndarray of uint8, shape ((H + 2) * (W + 2),)
        1 where the padded cell is free (the corner-cutting rule reads it).
    region_of : ndarray of int32, same shape
        Compact index of each padded cell in the region, -1 outside.
    cells : ndarray of int32, shape (N,)
        Padded flat index of each region cell.

    """

    shape: tuple[int, int]
    free: NDArray[np.uint8]
    region_of: NDArray[np.int32]
    cells: NDArray[np.int64]

    @property
    def stride(self) -> int:
        """Row stride of the padded grid [cells]."""
        return self.shape[1] + 2

    def flat(self, cell: tuple[int, int]) -> int:
        """Return the padded flat index of ``(row, col)``."""
        return (int(cell[0]) + 1) * self.stride + int(cell[1]) + 1

    def to_cells(self, flat: NDArray[np.integer]) -> NDArray[np.intp]:
        """Convert padded flat indices to ``(row, col)`` cells."""
        rows, cols = np.divmod(np.asarray(flat, dtype=np.intp), self.stride)
        return np.stack([rows - 1, cols - 1], axis=1)


@kernel
def _region_cells(region_of, count):
    # The padded flat index of each region cell, by its compact index.
    cells = np.empty(count, dtype=np.int32)
    for i in range(region_of.size):
        if region_of[i] >= 0:
            cells[region_of[i]] = i
    return cells


@kernel
def _index_region(free, mask, region_of):
    count = 0
    for i in range(free.size):
        if free[i] and mask[i]:
            region_of[i] = count
            count += 1
        else:
            region_of[i] = -1
    return _region_cells(region_of, count)


@kernel
def _index_region_field(free, field, width, sr, sc, bound, region_of):
    # Padded cell (r + 1, c + 1) is in the region when it is free, reachable and
    # octile(S, cell) + D(cell) <= bound: a lower bound on any path through it.
    stride = width + 2
    height = field.size // width
    for k in range(region_of.size):   # loops compile much faster than slice assignments
        region_of[k] = -1
    diag = math.sqrt(2.0) - 2.0
    count = 0
    for r in range(height):
        dr = abs(r - sr)
        for c in range(width):
            d = field[r * width + c]
            if not d <= bound:
                continue
            i = (r + 1) * stride + c + 1
            if not free[i]:
                continue
            dc = abs(c - sc)
            if d + dr + dc + diag * min(dr, dc) <= bound:
                region_of[i] = count
                count += 1
    return _region_cells(region_of, count)


def make_region(blocked: NDArray[np.bool_], mask: NDArray[np.bool_] | None = None,
                free_padded: NDArray[np.uint8] | None = None) -> ColonyRegion:
    """
    Index the free cells of ``blocked`` (within ``mask`` if given) as the colony's region.

    ``free_padded`` is the padded free mask of ``blocked`` when the caller
    keeps one per map (it is then not rebuilt).
    """
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    if free_padded is None:
        free_padded = padded_free(blocked)
    if mask is None:
        mask_padded = free_padded
    else:
        mask_padded = np.zeros((height + 2, width + 2), dtype=np.uint8)
        mask_padded[1:-1, 1:-1] = np.asarray(mask, dtype=bool)
        mask_padded = mask_padded.reshape(-1)
    region_of = np.empty(free_padded.size, dtype=np.int32)
    cells = _index_region(free_padded, mask_padded, region_of)
    return ColonyRegion((height, width), free_padded, region_of, cells)


def make_region_from_field(blocked: NDArray[np.bool_], field: NDArray[np.floating],
                           start: tuple[int, int], detour: float,
                           free_padded: NDArray[np.uint8] | None = None) -> ColonyRegion:
    """
    Index the cells a path at most ``detour`` (a fraction) longer than the optimum may use.

    ``field`` is the cost-to-go to the goal; a cell j is kept when
    ``octile(start, j) + field[j] <= (1 + detour) * field[start]`` (plus a cell
    of slack), so no such path leaves the region.
    """
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    if free_padded is None:
        free_padded = padded_free(blocked)
    flat = np.ascontiguousarray(field, dtype=np.float32).reshape(-1)
    bound = (1.0 + detour) * float(field[start]) + 1.5
    region_of = np.empty(free_padded.size, dtype=np.int32)
    cells = _index_region_field(free_padded, flat, width, start[0], start[1], bound,
                                region_of)
    return ColonyRegion((height, width), free_padded, region_of, cells)


def padded_free(blocked: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """Return the flat free mask of ``blocked`` padded by one blocked cell all round."""
    blocked = np.asarray(blocked, dtype=bool)
    out = np.zeros((blocked.shape[0] + 2, blocked.shape[1] + 2), dtype=np.uint8)
    out[1:-1, 1:-1] = ~blocked
    return out.reshape(-1)


@kernel
def _node_log_eta(code, r, c, sr, sc, gr, gc, w_start, w_goal, epsilon, gamma):
    d_goal = math.hypot(r - gr, c - gc)
    if code == 0:
        return -math.log(max(d_goal, 0.5))
    d_start = math.hypot(r - sr, c - sc)
    if code == 1:
        return -math.log(max(d_start + d_goal, 0.5))
    return -gamma * math.log(max(w_start * d_start + w_goal * d_goal + epsilon, 1e-9))


@kernel
def _next_random(state):
    # xorshift64*: one state per ant, seeded from the plan's numpy Generator.
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    mixed = (x * np.uint64(2685821657736338717)) >> np.uint64(11)
    return float(mixed) * (1.0 / 9007199254740992.0)


class _AntGrid(NamedTuple):
    """The planning grid as the ants see it: padded, flat, with the region's index."""

    #: 1 where the padded cell is free (:attr:`ColonyRegion.free`).
    free: NDArray[np.uint8]
    #: Compact region index of each padded cell, -1 outside (:attr:`ColonyRegion.region_of`).
    region_of: NDArray[np.int32]
    n_region: int
    #: The flat cost-to-go of the detour heuristic (one element without it).
    field: NDArray[np.float32]
    #: Width of the unpadded grid [cells].
    width: int
    #: The flat cost layer (one element when ``cost_weight`` is 0).
    cost: NDArray[np.float32]
    cost_weight: float


class _AntRules(NamedTuple):
    """The transition rule's parameters (:class:`.config.PlannerConfig`'s names)."""

    heuristic_code: int
    alpha: float
    beta: float
    w_start: float
    w_goal: float
    epsilon: float
    gamma: float
    #: How many of the allowed moves, by pruning key, an ant chooses among.
    prune_k: int


class _AntWork(NamedTuple):
    """Arrays one ant's walk writes, reused by the ants of an iteration."""

    #: The walk's padded flat cells, and the move slot of each step.
    path: NDArray[np.int32]
    slots: NDArray[np.int8]
    #: Flat offset of each move, and of the two side cells of the diagonals.
    offsets8: NDArray[np.int64]
    side_a: NDArray[np.int64]
    side_b: NDArray[np.int64]
    #: The allowed moves of one step: slot, pruning key, weight.
    cand_slot: NDArray[np.int64]
    cand_key: NDArray[np.float64]
    cand_w: NDArray[np.float64]
    #: The ant's random state (:func:`_next_random`).
    random_state: NDArray[np.uint64]


@kernel
def _seen_tau(value, tau_scale):
    """Return the pheromone an ant sees on a move: ``value * tau_scale``, at least the floor."""
    t = value * tau_scale
    if t < 1e-150:
        t = 1e-150
    return t


@kernel
def _detour_weight(step, cost_weight, cost_cur, cost_nb, d_cur, d_nb):
    """Return the detour of a move: its cost plus the field's change, at least 0 [cells]."""
    if cost_weight > 0.0:
        detour = weighted_step(step, cost_weight, cost_cur, cost_nb) + d_nb - d_cur
    else:
        detour = step + d_nb - d_cur
    if detour < 0.0:
        detour = 0.0
    return detour


@kernel
def _linear_weight(t, detour, beta_int):
    """Return ``t / (1 + detour)**beta_int`` by multiplication (alpha 1, an integer beta)."""
    x = 1.0 + detour
    p = 1.0
    for _ in range(beta_int):
        p *= x
    return t / p


@kernel
def _work_arrays(n_region, stride):
    """Return the :class:`_AntWork` of an iteration on a region of ``n_region`` cells."""
    offsets8 = np.empty(8, dtype=np.int64)
    side_a = np.zeros(8, dtype=np.int64)
    side_b = np.zeros(8, dtype=np.int64)
    for m in range(8):
        offsets8[m] = _DR[m] * stride + _DC[m]
        if m >= 4:
            side_a[m] = _DR[m] * stride
            side_b[m] = _DC[m]
    return _AntWork(np.empty(n_region + 1, dtype=np.int32), np.empty(n_region + 1, dtype=np.int8),
                    offsets8, side_a, side_b, np.empty(8, dtype=np.int64),
                    np.empty(8, dtype=np.float64), np.empty(8, dtype=np.float64),
                    np.empty(1, dtype=np.uint64))


@kernel
def _walk_ant(grid, rules, tau, tau_scale, start, goal, stamp, mark, flag, work):
    """
    Walk one ant from ``start``; return ``(steps, length, arrived)``.

    Its cells and move slots are in ``work.path[:steps + 1]`` and
    ``work.slots[:steps]``; it marks the cells it visits with ``mark`` in
    ``stamp``.  With ``cost_weight`` > 0 a move of length L from cell a to
    cell b costs ``L * (1 + cost_weight * (cost[a] + cost[b]) / 2)``, in the
    detour heuristic and in the ant's score, as in the guide's searches.
    """
    free, region_of, field, width = grid.free, grid.region_of, grid.field, grid.width
    cost, cost_weight = grid.cost, grid.cost_weight
    heur_code, alpha, beta, prune_k = (rules.heuristic_code, rules.alpha, rules.beta,
                                       rules.prune_k)
    path, slots, offsets8, side_a, side_b = (work.path, work.slots, work.offsets8, work.side_a,
                                             work.side_b)
    cand_slot, cand_key, cand_w = work.cand_slot, work.cand_key, work.cand_w
    stride = width + 2
    weighted = cost_weight > 0.0
    sr, sc = start // stride, start % stride
    gr, gc = goal // stride, goal % stride
    beta_int = int(beta)
    linear = alpha == 1.0 and heur_code == 3 and beta == beta_int and beta_int <= 32
    cur = start
    r, c = sr, sc
    d_cur = field[(r - 1) * width + (c - 1)] if heur_code == 3 else 0.0
    c_cur = cost[(r - 1) * width + (c - 1)] if weighted else 0.0
    stamp[region_of[cur]] = mark
    path[0] = cur
    n = 0
    length = 0.0
    while cur != goal:
        # The allowed moves, sorted by pruning key (stable in move order).
        base = region_of[cur] * 8
        nc = 0
        for m in range(8):
            nb = cur + offsets8[m]
            if free[nb] == 0:
                continue
            if m >= 4 and (free[cur + side_a[m]] == 0 or free[cur + side_b[m]] == 0):
                continue
            rg = region_of[nb]
            if rg < 0 or stamp[rg] == mark:
                continue
            nr = r + _DR[m]
            ncol = c + _DC[m]
            if heur_code == 3:
                d_nb = field[(nr - 1) * width + (ncol - 1)]
                if not d_nb < np.inf:
                    continue
                c_nb = cost[(nr - 1) * width + (ncol - 1)] if weighted else 0.0
                key = _detour_weight(_STEP[m], cost_weight, c_cur, c_nb, d_cur, d_nb)
                value = key
            else:
                key = math.hypot(nr - gr, ncol - gc)
                value = beta * _node_log_eta(heur_code, nr, ncol, sr, sc, gr, gc,
                                             rules.w_start, rules.w_goal, rules.epsilon,
                                             rules.gamma)
            j = nc
            while j > 0 and cand_key[j - 1] > key:
                cand_slot[j] = cand_slot[j - 1]
                cand_key[j] = cand_key[j - 1]
                cand_w[j] = cand_w[j - 1]
                j -= 1
            cand_slot[j] = m
            cand_key[j] = key
            cand_w[j] = value
            nc += 1
        if nc == 0:
            return n, length, False
        # The first K by key, weighed tau**alpha * eta**beta.
        k = nc if nc < prune_k else prune_k
        total = 0.0
        if linear:
            for j in range(k):
                cand_w[j] = _linear_weight(_seen_tau(tau[base + cand_slot[j]], tau_scale),
                                           cand_w[j], beta_int)
                total += cand_w[j]
        if not (total > 0.0 and total < np.inf):
            # Log space: any alpha and beta without overflow or underflow.
            top = -np.inf
            for j in range(k):
                t = _seen_tau(tau[base + cand_slot[j]], tau_scale)
                le = -beta * math.log1p(cand_key[j]) if heur_code == 3 else cand_w[j]
                cand_w[j] = alpha * math.log(t) + le
                if cand_w[j] > top:
                    top = cand_w[j]
            total = 0.0
            for j in range(k):
                cand_w[j] = math.exp(cand_w[j] - top)
                total += cand_w[j]
        # Roulette-wheel choice, then the move.
        u = _next_random(work.random_state) * total
        pick = k - 1
        acc = 0.0
        for j in range(k):
            acc += cand_w[j]
            if u < acc:
                pick = j
                break
        m = cand_slot[pick]
        slots[n] = m
        cur = cur + offsets8[m]
        r += _DR[m]
        c += _DC[m]
        if heur_code == 3:
            d_cur = field[(r - 1) * width + (c - 1)]
        if weighted:
            c_nb = cost[(r - 1) * width + (c - 1)]
            length += weighted_step(_STEP[m], cost_weight, c_cur, c_nb)
            c_cur = c_nb
        else:
            length += _STEP[m]
        n += 1
        path[n] = cur
        stamp[region_of[cur]] = mark
        if not n & 1023 and flag[0] != 0:
            return n, length, False
    return n, length, True


@kernel
def _append_path(out_cells, out_slots, used, path, slots, n):
    """Append a walk of ``n`` steps at ``used``; return the arrays (grown if need be)."""
    need = used + n + 1
    if need > out_cells.size:
        cap = out_cells.size
        while cap < need:
            cap *= 2
        grown = np.empty(cap, dtype=np.int32)
        grown_s = np.empty(cap, dtype=np.int8)
        for k in range(used):
            grown[k] = out_cells[k]
            grown_s[k] = out_slots[k]
        out_cells = grown
        out_slots = grown_s
    for s in range(n + 1):
        out_cells[used + s] = path[s]
        out_slots[used + s] = slots[s] if s < n else -1
    return out_cells, out_slots


@kernel
def _walk_ants(grid, rules, tau, tau_scale, start, goal, seeds, stamp, stamp_base, flag):
    """
    Walk every ant of one iteration (:func:`_walk_ant`); return the arrived ants' paths.

    Returns ``(cells, slots, offsets, lengths, walked, status)``: ant k's
    cells are ``cells[offsets[k]:offsets[k + 1]]``, the slot of each step
    beside them (-1 at the end); ``walked`` ants walked before ``flag``
    (``status``) stopped them.
    """
    n_ants = seeds.size
    work = _work_arrays(grid.n_region, grid.width + 2)
    out_cells = np.empty(1024, dtype=np.int32)
    out_slots = np.empty(1024, dtype=np.int8)
    out_offsets = np.zeros(n_ants + 1, dtype=np.int64)
    out_lengths = np.empty(n_ants, dtype=np.float64)
    n_out = 0
    used = 0
    walked = 0
    status = 0
    for a in range(n_ants):
        if flag[0] != 0:
            status = flag[0]
            break
        walked += 1
        work.random_state[0] = seeds[a]
        n, length, arrived = _walk_ant(grid, rules, tau, tau_scale, start, goal, stamp,
                                       stamp_base + a, flag, work)
        if arrived:
            out_cells, out_slots = _append_path(out_cells, out_slots, used, work.path,
                                                work.slots, n)
            used += n + 1
            out_lengths[n_out] = length
            n_out += 1
            out_offsets[n_out] = used
        if flag[0] != 0:
            status = flag[0]
            break
    return (out_cells[:used], out_slots[:used], out_offsets[:n_out + 1], out_lengths[:n_out],
            walked, status)


@kernel
def _deposit(tau, touched, region_of, cells, slots, offsets, which, amounts):
    # ``touched`` marks the region cells whose moves got pheromone of their own.
    for p in range(which.size):
        k = which[p]
        amount = amounts[p]
        for s in range(offsets[k], offsets[k + 1] - 1):
            cell = region_of[cells[s]]
            tau[cell * 8 + slots[s]] += amount
            touched[cell] = 1


@kernel
def _seed_path(tau, touched, region_of, cells, slots, value, at_least):
    for s in range(cells.size - 1):
        cell = region_of[cells[s]]
        i = cell * 8 + slots[s]
        touched[cell] = 1
        if not at_least or tau[i] < value:
            tau[i] = value


@kernel
def _cells_to_moves(flat, width, dr, dc):
    """Return the move slot of each step of a padded flat 8-connected path (-1: none)."""
    stride = width + 2
    slots = np.full(flat.size, -1, dtype=np.int8)
    for s in range(flat.size - 1):
        d = flat[s + 1] - flat[s]
        for m in range(8):
            if dr[m] * stride + dc[m] == d:
                slots[s] = m
                break
    return slots


@kernel
def _pheromone_map(tau, touched, untouched, cells, scale, out):
    # A cell no deposit reached holds ``untouched`` on all its moves: its 8 values
    # need not be read (most of a large region: the colony's paths are thin).
    plain = max(untouched * scale, 0.0)
    for i in range(cells.size):
        if touched[i] == 0:
            out[cells[i]] = plain
            continue
        best = 0.0
        for m in range(8):
            v = tau[i * 8 + m] * scale
            if v > best:
                best = v
        out[cells[i]] = best


@dataclass(frozen=True, eq=False)
class ColonyOutcome:
    """
    What a colony run found.

    Attributes
    ----------
    best_cells : ndarray of intp or None
        ``(row, col)`` path of the best scored ant, start to goal.
    best_length : float
        Its score [cells] (raw length, or smoothed with
        ``deposit_length='smoothed'``); ``inf`` when no ant arrived.
    best_iteration : int
        Iteration (1-based) at which it was first found; 0 if never.
    candidates : list of (float, int, ndarray)
        Distinct iteration-best paths as ``(score, iteration, cells)``, best first.
    history : ndarray of float64
        Best score so far after each iteration.
    ants_total, ants_arrived : int
        Ants that walked, and those that reached the goal, over all iterations.
    iterations_run : int
        Iterations executed.
    timed_out : bool
        The time budget stopped the run.
    stop_reason : str
        Why the run stopped.
    pheromone : ndarray of float32, shape (H, W), or None
        Largest outgoing pheromone of each region cell at the end (0 elsewhere);
        None unless asked for (``pheromone_map``).
    tau : ndarray of float32, shape (N * 8,), or None
        The final pheromone of every region move (with ``keep_tau``).
    warm_started : bool
        The run started from ``initial_tau``.

    """

    best_cells: NDArray[np.intp] | None
    best_length: float
    best_iteration: int
    candidates: list
    history: NDArray[np.float64]
    ants_total: int
    ants_arrived: int
    iterations_run: int
    timed_out: bool
    stop_reason: str
    pheromone: NDArray[np.float32] | None
    tau: NDArray[np.float32] | None = None
    warm_started: bool = False

    @property
    def dead_ants(self) -> int:
        """Ants that did not reach the goal."""
        return self.ants_total - self.ants_arrived


def run_colony(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int],
               config: PlannerConfig, rng: np.random.Generator, *,
               region: ColonyRegion | None = None,
               field: NDArray[np.float64] | None = None,
               guide_cells: NDArray[np.intp] | None = None,
               stop: StopSignal | None = None, max_candidates: int = 8,
               should_stop: Callable[[], bool] | None = None,
               initial_tau: NDArray[np.float32] | None = None,
               keep_tau: bool = False,
               cell_cost: NDArray[np.floating] | None = None,
               resolution_m: float = 1.0, per_iteration: int = 1,
               pheromone_map: bool = True,
               scratch: Scratch | None = None,
               cost_run: NDArray[np.uint8] | None = None,
               costly_cells: NDArray[np.bool_] | None = None) -> ColonyOutcome:
    """
    Run the colony from ``start`` to ``goal`` (``(row, col)`` cells of the region).

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        The planning grid.
    start, goal : tuple of int
        Cells; both must lie in the region.
    config : PlannerConfig
        Colony parameters and improvement switches (use the effective
        configuration: :func:`aaco_planner.core.planner.effective_config`).
    rng : numpy.random.Generator
        The only source of randomness.
    region : ColonyRegion, optional
        The cells the colony may use; default all free cells of ``blocked``.
    field : ndarray of float32, shape (H, W), optional
        The exact cost-to-go to ``goal``; required by the ``detour`` heuristic.
    guide_cells : ndarray, optional
        The guide (A*) path, 8-connected; with ``config.astar_init`` its moves
        start at ``tau_astar`` instead of ``tau_base``.
    stop : StopSignal, optional
        Polled by the walk; cancellation raises :class:`PlanningCancelledError`,
        the time budget ends the run with the best paths so far.
    max_candidates : int
        How many distinct iteration-best paths to keep for smoothing.
    should_stop : callable, optional
        For callers without a StopSignal (one is made for the run).
    initial_tau : ndarray of float32, shape (N * 8,), optional
        Pheromone to start from (a warm start: the last plan's to the same goal
        on the same region), mapped linearly onto ``tau_base`` (none) ..
        ``tau_astar`` (its strongest move); the guide's moves are then raised
        to at least ``tau_astar``.
    keep_tau : bool
        Return the final pheromone in :attr:`ColonyOutcome.tau`.
    pheromone_map : bool
        Make :attr:`ColonyOutcome.pheromone` (a full-map array: 0.1-0.3 s on
        16 M cells); None without it.
    scratch : Scratch, optional
        Arrays to reuse for the pheromone and the ant marks (their memory
        is already paged in); fresh ones without it.
    cell_cost : ndarray of float, shape (H, W), optional
        The cost layer of the planning grid, in [0, 1).  With
        ``config.cost_weight`` > 0 a move costs its length times ``1 +
        cost_weight * (mean cost of its two cells)`` (then ``field`` must be
        the cost-to-go with the same weighting), ants score by that additive
        cost of their raw path, or with ``deposit_length='smoothed'`` by the
        objective J of their cost-aware smoothed path (turns included) [cells].
    resolution_m : float
        Cell size of the planning grid [m]: ``config.turn_weight`` [m/rad]
        is ``turn_weight / resolution_m`` cells per radian.
    per_iteration : int
        How many of each iteration's best distinct paths become candidates
        (1: the iteration-best only).
    cost_run, costly_cells : ndarray, optional
        The smoothing's maps of ``blocked`` and ``cell_cost``
        (:func:`.smoothing.smooth_paths`), kept per map by a planner; made
        at each scoring when None.

    """
    if stop is None:
        with StopSignal(should_stop) as own:
            return run_colony(blocked, start, goal, config, rng, region=region, field=field,
                              guide_cells=guide_cells, stop=own,
                              max_candidates=max_candidates, initial_tau=initial_tau,
                              keep_tau=keep_tau, cell_cost=cell_cost,
                              resolution_m=resolution_m, per_iteration=per_iteration,
                              pheromone_map=pheromone_map, scratch=scratch, cost_run=cost_run,
                              costly_cells=costly_cells)
    blocked = np.asarray(blocked, dtype=bool)
    heuristic = HEURISTIC_REGISTRY[config.heuristic]
    if heuristic.needs_field and field is None:
        raise ValueError(f'heuristic {config.heuristic!r} needs the cost-to-go field')
    if region is None:
        region = make_region(blocked)
    s_flat, g_flat = region.flat(start), region.flat(goal)
    if region.region_of[s_flat] < 0 or region.region_of[g_flat] < 0:
        raise ValueError(f'start {start} and goal {goal} must lie in the colony region')
    grid = _ant_grid(region, field, cell_cost, float(config.cost_weight))
    if grid.cost_weight == 0.0:
        cell_cost = None
    rules = _AntRules(heuristic.code, float(config.alpha), float(config.beta),
                      float(config.w_start), float(config.w_goal),
                      float(config.heuristic_epsilon), float(config.gamma),
                      config.pruning_k if config.pruning_k < 8 else 8)
    pheromone = _Pheromone.start(config, region, initial_tau, scratch, guide_cells)
    scorer = _Scorer(blocked, region, config, cell_cost, grid.cost_weight,
                     float(config.turn_weight) / float(resolution_m), cost_run, costly_cells)
    best = _BestPaths(region, per_iteration)
    history, ants_total, ants_arrived, iteration, timed_out = _iterate(
        config, rng, stop, grid, rules, (s_flat, g_flat), pheromone, scorer, best,
        _AntMarks(grid.n_region, scratch))
    stop_reason = f'reached max_iterations = {config.max_iterations}'
    if best.stagnant_stop:
        stop_reason = (f'best length unchanged for stagnation_limit = '
                       f'{config.stagnation_limit} iterations')
    if timed_out:
        stop_reason = 'the planning time budget (max_planning_time) ran out'
    if ants_arrived == 0:
        stop_reason = (f'no ant reached the goal ({ants_total} ants in {iteration} '
                       f'iterations); {stop_reason}')
    return ColonyOutcome(best.cells, best.length, best.iteration,
                         best.kept(max_candidates), np.asarray(history, dtype=np.float64),
                         ants_total, ants_arrived, iteration, timed_out, stop_reason,
                         pheromone.cell_map(region) if pheromone_map else None,
                         pheromone.final(scratch) if keep_tau else None, pheromone.warm)


def _iterate(config: PlannerConfig, rng: np.random.Generator, stop: StopSignal,
             grid: _AntGrid, rules: _AntRules, ends: tuple[int, int], pheromone: _Pheromone,
             scorer: _Scorer, best: _BestPaths, marks: _AntMarks) -> tuple:
    """
    Run the colony's iterations: walk, score, evaporate, deposit, keep the best.

    Returns ``(history, ants_total, ants_arrived, iterations, timed_out)``;
    ``best.stagnant_stop`` tells whether the stagnation limit ended the run.

    Raises
    ------
    PlanningCancelledError
        When the stop signal says so.

    """
    region_of = grid.region_of
    s_flat, g_flat = ends
    history = []
    ants_total = ants_arrived = 0
    timed_out = False
    iteration = 0
    for iteration in range(1, config.max_iterations + 1):
        stamp_base = marks.next_base(config.ant_count)
        seeds = rng.integers(1, 2**63 - 1, size=config.ant_count, dtype=np.int64)
        cells, slots, offsets, lengths, walked, status = _walk_ants(
            grid, rules, pheromone.tau, pheromone.scale, s_flat, g_flat, seeds.view(np.uint64),
            marks.stamp, stamp_base, stop.flag)
        if status == CANCELLED:
            raise PlanningCancelledError(f'colony cancelled in iteration {iteration}')
        ants_total += int(walked)
        arrived = len(lengths)
        ants_arrived += arrived
        if status == OUT_OF_TIME and not arrived:
            timed_out = True
            history.append(best.length)
            break
        paths = [cells[offsets[k]:offsets[k + 1]] for k in range(arrived)]
        scores = scorer.scores(paths, lengths) if arrived else lengths
        pheromone.evaporate(config.rho)
        if arrived:
            pheromone.deposit(region_of, cells, slots, offsets, np.arange(arrived),
                              config.q / np.maximum(scores, 1e-12))
        best.take(iteration, paths, slots, offsets, scores)
        if config.elite_weight > 0.0 and best.flat is not None:
            pheromone.deposit(region_of, best.flat, best.slots, np.array([0, len(best.flat)]),
                              np.zeros(1, dtype=np.int64),
                              np.array([config.elite_weight * config.q / best.length]))
        history.append(best.length)
        if status == OUT_OF_TIME:
            timed_out = True
            break
        if config.stagnation_limit and best.stagnant >= config.stagnation_limit:
            best.stagnant_stop = True
            break
        state = stop.poll()
        if state == CANCELLED:
            raise PlanningCancelledError(f'colony cancelled after iteration {iteration}')
        if state == OUT_OF_TIME:
            timed_out = True
            break
    return history, ants_total, ants_arrived, iteration, timed_out


def _ant_grid(region: ColonyRegion, field: NDArray[np.floating] | None,
              cell_cost: NDArray[np.floating] | None, cost_weight: float) -> _AntGrid:
    """Return the region, the field and the cost layer as the walk kernel reads them."""
    height, width = region.shape
    field_flat = (np.ascontiguousarray(field, dtype=np.float32).reshape(-1)
                  if field is not None else np.zeros(1, dtype=np.float32))
    if cell_cost is not None and cost_weight > 0.0:
        cost_flat = kernel_array(cell_cost, np.float32).reshape(-1)
        if cost_flat.size != height * width:
            raise ValueError(f'cell_cost has {cost_flat.size} cells, the grid {height * width}')
    else:
        cost_flat = np.zeros(1, dtype=np.float32)
        cost_weight = 0.0
    return _AntGrid(region.free, region.region_of, len(region.cells), field_flat, width,
                    cost_flat, cost_weight)


@dataclass
class _Pheromone:
    """
    The pheromone of the region's moves, evaporated lazily.

    The true value of a move is ``tau * scale``; ``untouched`` is the stored
    value of every move no deposit or seeding reached (those of the cells
    ``touched`` is 0 for).
    """

    tau: NDArray[np.float32]
    touched: NDArray[np.uint8]
    untouched: np.float32
    warm: bool
    scale: float = 1.0

    @classmethod
    def start(cls, config: PlannerConfig, region: ColonyRegion,
              initial_tau: NDArray[np.float32] | None, scratch: Scratch | None,
              guide_cells: NDArray[np.intp] | None) -> _Pheromone:
        """Return the starting pheromone: ``tau_base``, a warm start's, the guide's seeding."""
        n_region = len(region.cells)
        warm = initial_tau is not None and initial_tau.shape == (n_region * 8,)
        if warm:
            # The cached pattern on the A* seeding's scale: tau_base where the last colony
            # left nothing, tau_astar on its strongest moves.
            top = float(initial_tau.max())
            spread = (config.tau_astar - config.tau_base) / top if top > 0 else 0.0
            tau = (np.float32(config.tau_base) + initial_tau * np.float32(spread)).astype(
                np.float32)
        elif scratch is not None:
            tau = scratch.array('tau', n_region * 8, np.float32, config.tau_base)
        else:
            tau = np.full(n_region * 8, config.tau_base, dtype=np.float32)
        touched = np.zeros(n_region, dtype=np.uint8)
        if warm:
            touched[np.flatnonzero(initial_tau) // 8] = 1
        if config.astar_init and guide_cells is not None and len(guide_cells) > 1:
            flat = _flat_path(region, guide_cells)
            if flat is not None and np.all(region.region_of[flat] >= 0):
                _seed_path(tau, touched, region.region_of, flat,
                           _cells_to_moves(flat, region.shape[1], _DR, _DC),
                           np.float32(config.tau_astar), warm)
        return cls(tau, touched, np.float32(config.tau_base), warm)

    def evaporate(self, rho: float) -> None:
        """Evaporate by ``rho``: one factor; the stored values are rescaled only when tiny."""
        if rho >= 1.0:
            self.tau.fill(0.0)
            self.untouched = np.float32(0.0)
            self.scale = 1.0
        else:
            self.scale *= 1.0 - rho
            if self.scale < _RESCALE_BELOW:
                self.tau *= np.float32(self.scale)
                self.untouched = np.float32(self.untouched * np.float32(self.scale))
                self.scale = 1.0

    def deposit(self, region_of: NDArray[np.int32], cells, slots, offsets, which,
                amounts: NDArray[np.float64]) -> None:
        """Add ``amounts`` (true values) on the moves of the paths ``which``."""
        _deposit(self.tau, self.touched, region_of, cells, slots, offsets, which,
                 amounts / self.scale)

    def cell_map(self, region: ColonyRegion) -> NDArray[np.float32]:
        """Return the largest outgoing pheromone of each cell, shape (H, W) (0 outside)."""
        height, width = region.shape
        out = np.zeros((height + 2) * (width + 2), dtype=np.float32)
        _pheromone_map(self.tau, self.touched, float(self.untouched), region.cells, self.scale,
                       out)
        return out.reshape(height + 2, width + 2)[1:-1, 1:-1]

    def final(self, scratch: Scratch | None) -> NDArray[np.float32]:
        """Return the true pheromone; a copy when ``tau`` is the scratch's (reused next run)."""
        if self.scale != 1.0 or scratch is not None:
            return self.tau * np.float32(self.scale)
        return self.tau


class _AntMarks:
    """The ``stamp`` array: ant ``a`` of an iteration marks its cells ``base + a``."""

    def __init__(self, n_region: int, scratch: Scratch | None) -> None:
        self.stamp = (scratch.array('stamp', n_region, np.int32, -1) if scratch is not None
                      else np.full(n_region, -1, dtype=np.int32))
        self._base = 0

    def next_base(self, ant_count: int) -> int:
        """Return the base of the next iteration's marks (all cleared before int32 wraps)."""
        if self._base > 2**31 - 2 * ant_count - 2:
            self.stamp.fill(-1)
            self._base = 0
        base = self._base
        self._base += ant_count
        return base


class _Scorer:
    """Ants' scores: their raw lengths, or with ``deposit_length='smoothed'`` the smoothed."""

    def __init__(self, blocked, region, config, cell_cost, cost_weight, turn_cells, cost_run,
                 costly_cells) -> None:
        self.smoothed = config.deposit_length == 'smoothed' and config.smoothing != 'none'
        self._arguments = (blocked, region, config)
        self._options = dict(cell_cost=cell_cost, cost_weight=cost_weight,
                             turn_weight_cells=turn_cells, cost_run=cost_run,
                             costly_cells=costly_cells)
        self._cache: dict[bytes, float] = {}

    def scores(self, paths: list[NDArray[np.int32]],
               lengths: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the scores of the arrived ants' ``paths`` of raw ``lengths``."""
        if not self.smoothed:
            return lengths
        blocked, region, config = self._arguments
        return _smoothed_scores(blocked, region, paths, config, self._cache, **self._options)


class _BestPaths:
    """The best path so far, the stagnation count and the candidates for the smoothing."""

    def __init__(self, region: ColonyRegion, per_iteration: int) -> None:
        self._region = region
        self._per_iteration = per_iteration
        self.cells: NDArray[np.intp] | None = None
        self.flat = self.slots = None
        self.length = math.inf
        self.iteration = 0
        self.stagnant = 0
        #: The stagnation limit ended the run.
        self.stagnant_stop = False
        self._candidates: dict[bytes, tuple[float, int, NDArray[np.intp]]] = {}

    def _keep(self, path, score: float, iteration: int) -> bytes:
        key = path.tobytes()
        if key not in self._candidates:
            self._candidates[key] = (score, iteration, self._region.to_cells(path))
        return key

    def take(self, iteration: int, paths: list, slots, offsets,
             scores: NDArray[np.float64]) -> None:
        """Take an iteration's arrived paths: keep its best ones, and the best so far."""
        if not paths:
            self.stagnant += 1
            return
        it_best = int(np.argmin(scores))
        it_score = float(scores[it_best])
        key = self._keep(paths[it_best], it_score, iteration)
        if self._per_iteration > 1:
            # More of this iteration's best paths, for the final smoothed comparison.
            for k in np.argsort(scores, kind='stable')[1:self._per_iteration]:
                self._keep(paths[int(k)], float(scores[k]), iteration)
        if it_score < self.length - _IMPROVEMENT_EPS:
            self.length, self.iteration = it_score, iteration
            self.flat = paths[it_best]
            self.slots = slots[offsets[it_best]:offsets[it_best + 1]]
            self.cells = self._candidates[key][2]
            self.stagnant = 0
        else:
            self.stagnant += 1

    def kept(self, max_candidates: int) -> list:
        """Return the best ``max_candidates`` candidates as ``(score, iteration, cells)``."""
        return sorted(self._candidates.values(),
                      key=lambda item: (item[0], item[1]))[:max_candidates]


def _flat_path(region: ColonyRegion, cells: NDArray[np.intp]) -> NDArray[np.int64] | None:
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    steps = np.abs(np.diff(cells, axis=0))
    if len(steps) and steps.max() > 1:
        return None  # not 8-connected
    return (cells[:, 0] + 1) * region.stride + cells[:, 1] + 1


def _smoothed_scores(blocked: NDArray[np.bool_], region: ColonyRegion,
                     paths: list[NDArray[np.int64]], config: PlannerConfig,
                     cache: dict[bytes, float], cell_cost: NDArray[np.floating] | None = None,
                     cost_weight: float = 0.0,
                     turn_weight_cells: float = 0.0, cost_run=None,
                     costly_cells=None) -> NDArray[np.float64]:
    """
    Score each path by its greedy-smoothed length (one batch for the new ones).

    With a cost weight or a turn weight, by the objective J [cells] of the
    cost-aware greedy-smoothed path (:func:`.objective.cell_path_objective`).
    """
    weighted = cost_weight > 0.0 or turn_weight_cells > 0.0
    keys = [p.tobytes() for p in paths]
    todo: dict[bytes, NDArray[np.int64]] = {}
    for key, p in zip(keys, paths):
        if key not in cache:
            todo.setdefault(key, p)
    if todo:
        smoothed = smooth_paths(blocked, [region.to_cells(p) for p in todo.values()],
                                config.smoothing, config.los_sample_step, 'greedy',
                                cell_cost=cell_cost, cost_weight=cost_weight,
                                cost_run=cost_run, costly_cells=costly_cells)
        for key, points in zip(todo, smoothed):
            cache[key] = (cell_path_objective(points, cell_cost, cost_weight, turn_weight_cells)
                          if weighted else path_length(points))
    return np.array([cache[key] for key in keys], dtype=np.float64)


@register_warm_up
def _warm_up() -> None:
    blocked = np.zeros((4, 4), dtype=bool)
    config = PlannerConfig(heuristic='goal', max_iterations=1, stagnation_limit=1,
                           ant_count=2, seed=0, smoothing='none')
    run_colony(blocked, (0, 0), (3, 3), config, np.random.default_rng(0))
    rows, cols = np.mgrid[0:4, 0:4]
    dr, dc = 3 - rows, 3 - cols
    field = (np.maximum(dr, dc) + (math.sqrt(2.0) - 1.0) * np.minimum(dr, dc)).astype(
        np.float32)  # the octile distance: the cost-to-go of an empty grid
    config = config.replace(heuristic='detour')
    region = make_region_from_field(blocked, field, (0, 0), 0.25)
    run_colony(blocked, (0, 0), (3, 3), config, np.random.default_rng(0), field=field,
               region=region, guide_cells=np.array([(0, 0), (1, 1), (2, 2), (3, 3)]))
