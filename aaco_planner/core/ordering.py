"""
The order of a tour's stops: exact Held-Karp, an ant colony, nearest neighbour + 2-opt.

All solvers take one cost matrix and solve the same problem, an open
asymmetric travelling salesman path with a fixed first node:

- ``matrix[i, j]`` is the cost of the leg *from* node ``i`` *to* node ``j``
  (rows depart, columns arrive; the matrix need not be symmetric);
- node 0 is the start (never arrived at: column 0 is not read); nodes
  ``1 .. M-1`` are the stops; with ``fixed_end=True`` the last node is the
  fixed last stop (a drop-off, the charger) and is visited last;
- an *order* is the sequence of the node indices ``1 .. M-1`` in visiting
  order; its cost is ``matrix[0, o_0] + sum matrix[o_k, o_k+1]``.  The tour
  does not return to the start (a closed tour is a fixed end at the start).

:func:`held_karp_order` is the exact dynamic programme of Held and Karp
(1962) over subsets, ``O(2^n n^2)`` time and ``O(2^n n)`` memory for ``n``
free stops: a compiled kernel over bitmasks, a few milliseconds at 12
stops, limited here to :data:`HELD_KARP_MAX_STOPS`.

:func:`colony_order` is an Ant Colony System (Dorigo and Gambardella 1997)
with local search, for more stops than the exact limit:

- each of ``ants`` ants starts at node 0 and builds an order; from stop
  ``i`` it goes to the unvisited ``j`` of the candidate list of ``i`` (its
  ``candidates`` cheapest successors) that maximises
  ``tau_ij * eta_ij ** beta`` with probability ``q0``, else draws ``j`` in
  proportion to that product (the *pseudo-random proportional rule*;
  ``eta_ij = 1 / c_ij``); when every candidate is visited, the best of all
  unvisited stops is taken.  Every move lowers its pheromone towards
  ``tau_0`` (local update, ``tau <- (1 - xi) tau + xi tau_0``, with
  ``tau_0 = 1 / (n L_nn)`` and ``L_nn`` the nearest-neighbour order's cost);
- every ant's order is improved by local search to a local optimum of two
  neighbourhoods, both exact for asymmetric costs: *2-opt* (reverse a
  segment; the reversed segment's own legs are priced from prefix sums of
  the backward costs, so a move is evaluated in O(1)) and *Or-opt* (move a
  segment of 1-3 stops elsewhere, as it is or reversed);
- only the best order so far deposits (global update on its legs,
  ``tau <- (1 - rho) tau + rho / L_best``);
- the colony starts from nearest neighbour + the same local search as the
  best so far, so it is never worse than that, and stops after
  ``stagnation`` iterations without improvement, ``max_iterations``, or when
  its time budget or ``stop`` says so.  All random numbers come from one
  seeded ``numpy.random.Generator``: the same seed gives the same order.

:func:`nearest_neighbour_order` is the baseline a user writes by hand:
nearest neighbour, then 2-opt (no Or-opt) to a local optimum.

References
----------
M. Dorigo and L. M. Gambardella, "Ant colony system: a cooperative learning
approach to the traveling salesman problem", IEEE Transactions on
Evolutionary Computation 1(1), 53-66, 1997.

M. Held and R. M. Karp, "A dynamic programming approach to sequencing
problems", Journal of SIAM 10(1), 196-210, 1962.

"""

from __future__ import annotations

from dataclasses import dataclass
import time
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import kernel, register_warm_up

__all__ = ['HELD_KARP_MAX_STOPS', 'OrderResult', 'order_cost', 'held_karp_order',
           'colony_order', 'nearest_neighbour_order', 'solve_order']

#: The most free stops :func:`held_karp_order` accepts (2^16 * 16 states, 8 MB).
HELD_KARP_MAX_STOPS = 16
# Relative improvement below which a local-search move is not taken (float noise).
_EPS = 1e-12


@dataclass(frozen=True)
class OrderResult:
    """
    An order of the stops and how it was found.

    Attributes
    ----------
    order : ndarray of intp
        Node indices ``1 .. M-1`` in visiting order (the fixed end last).
    cost : float
        Its cost on the matrix.
    exact : bool
        True when the order is proven optimal (Held-Karp, or at most two
        orders exist).
    method : str
        ``'held_karp'``, ``'colony'``, ``'nearest_neighbour'`` or ``'trivial'``.
    iterations : int
        Colony iterations run (0 for the others).
    timed_out : bool
        True when the time budget stopped the colony.

    """

    order: NDArray[np.intp]
    cost: float
    exact: bool
    method: str
    iterations: int = 0
    timed_out: bool = False


def _checked(matrix: ArrayLike, fixed_end: bool) -> NDArray[np.float64]:
    cost = np.array(matrix, dtype=np.float64)   # a copy: never write into the input
    if cost.ndim != 2 or cost.shape[0] != cost.shape[1] or cost.shape[0] < 1:
        raise ValueError(f'matrix must be square (M, M) with M >= 1, got shape {cost.shape}')
    if fixed_end and cost.shape[0] < 2:
        raise ValueError('fixed_end needs a matrix with an end node (M >= 2)')
    if np.isnan(cost).any() or (cost < 0).any():
        raise ValueError('matrix must hold non-negative costs (inf for no way), no NaN')
    return cost


def order_cost(matrix: ArrayLike, order: ArrayLike) -> float:
    """
    Return the cost of visiting ``order`` from node 0 on ``matrix``.

    Examples
    --------
    >>> order_cost([[0, 1, 5], [9, 0, 2], [9, 9, 0]], [1, 2])
    3.0

    """
    cost = np.asarray(matrix, dtype=np.float64)
    nodes = np.concatenate([[0], np.asarray(order, dtype=np.intp)])
    return float(cost[nodes[:-1], nodes[1:]].sum())


def _extended(cost: NDArray[np.float64], fixed_end: bool) -> NDArray[np.float64]:
    """
    Return the matrix with a last node that every order ends at.

    With a fixed end that is the end itself; without, a virtual end that
    every stop reaches at cost 0, so the local search can treat both cases as
    a path between two fixed nodes.
    """
    size = cost.shape[0]
    if fixed_end:
        ext = cost.copy()
    else:
        ext = np.zeros((size + 1, size + 1))
        ext[:size, :size] = cost
    # Never arrived at (node 0) or departed from (the end): 0, so that the prefix sums of
    # the local search carry no large unused values.
    ext[:, 0] = 0.0
    ext[-1, :] = 0.0
    return ext


@kernel
def _held_karp_kernel(cost, m, end):
    """
    Return the optimal order of the free nodes ``1 .. m`` from node 0 (then ``end``, if >= 0).

    ``best[mask, j]`` is the cheapest way from node 0 through the free nodes of
    ``mask`` ending at free node ``j + 1``.
    """
    full = 1 << m
    best = np.full((full, m), np.inf)
    parent = np.full((full, m), -1, dtype=np.int8)
    for j in range(m):
        best[1 << j, j] = cost[0, j + 1]
    for mask in range(1, full):
        for j in range(m):
            if not (mask >> j) & 1:
                continue
            here = best[mask, j]
            if here == np.inf:
                continue
            for k in range(m):
                if (mask >> k) & 1:
                    continue
                grown = mask | (1 << k)
                value = here + cost[j + 1, k + 1]
                if value < best[grown, k]:
                    best[grown, k] = value
                    parent[grown, k] = j
    total = np.inf
    last = -1
    for j in range(m):
        value = best[full - 1, j] + (cost[j + 1, end] if end >= 0 else 0.0)
        if value < total:
            total = value
            last = j
    order = np.empty(m, dtype=np.int64)
    mask = full - 1
    j = last
    for pos in range(m - 1, -1, -1):
        order[pos] = j + 1
        if j < 0:
            break  # every order costs inf
        previous = parent[mask, j]
        mask ^= 1 << j
        j = previous
    return order, total


def held_karp_order(matrix: ArrayLike, *, fixed_end: bool = False) -> OrderResult:
    """
    Return the optimal order by Held-Karp dynamic programming.

    Parameters
    ----------
    matrix : array_like, shape (M, M)
        Leg costs, rows depart, columns arrive (module notes); inf for no way.
    fixed_end : bool
        The last node is a fixed last stop.

    Returns
    -------
    OrderResult
        ``exact`` True; cost inf when no order is finite.

    Raises
    ------
    ValueError
        For a malformed matrix, or more than :data:`HELD_KARP_MAX_STOPS` free stops.

    Examples
    --------
    >>> held_karp_order([[0, 5, 1], [0, 0, 1], [0, 1, 0]]).order.tolist()
    [2, 1]

    """
    cost = _checked(matrix, fixed_end)
    free = cost.shape[0] - 1 - int(fixed_end)
    if free > HELD_KARP_MAX_STOPS:
        raise ValueError(f'held_karp_order takes at most {HELD_KARP_MAX_STOPS} free stops, '
                         f'got {free}')
    end = cost.shape[0] - 1 if fixed_end else -1
    if free == 0:
        order = np.array([end] if fixed_end else [], dtype=np.intp)
        return OrderResult(order, order_cost(cost, order), True, 'trivial')
    order, total = _held_karp_kernel(cost, np.int64(free), np.int64(end))
    order = order.astype(np.intp)
    if fixed_end:
        order = np.append(order, end)
    if not np.isfinite(total):
        order = np.arange(1, cost.shape[0], dtype=np.intp)
    # The cost summed as every solver sums it, so equal orders compare equal.
    return OrderResult(order, order_cost(cost, order), True,
                       'held_karp' if free > 1 else 'trivial')


@kernel
def _path_cost(ext, seq):
    total = 0.0
    for k in range(seq.size - 1):
        total += ext[seq[k], seq[k + 1]]
    return total


@kernel
def _two_opt_pass(ext, seq, fwd, bwd):
    """
    Take the best-improving 2-opt move of one scan over ``seq`` (ends fixed); return its gain.

    ``fwd[k]`` / ``bwd[k]`` are prefix sums of the forward / backward costs of
    the legs before position ``k``, so a reversed segment is priced in O(1).
    """
    n = seq.size
    fwd[0] = 0.0
    bwd[0] = 0.0
    for k in range(n - 1):
        fwd[k + 1] = fwd[k] + ext[seq[k], seq[k + 1]]
        bwd[k + 1] = bwd[k] + ext[seq[k + 1], seq[k]]
    best_gain = 0.0
    best_i = -1
    best_j = -1
    for i in range(n - 2):          # reverse positions i+1 .. j
        a, b = seq[i], seq[i + 1]
        for j in range(i + 2, n - 1):
            c, d = seq[j], seq[j + 1]
            before = ext[a, b] + ext[c, d] + (fwd[j] - fwd[i + 1])
            after = ext[a, c] + ext[b, d] + (bwd[j] - bwd[i + 1])
            gain = before - after
            if gain > best_gain + _EPS * before:
                best_gain, best_i, best_j = gain, i, j
    if best_i >= 0:
        lo, hi = best_i + 1, best_j
        while lo < hi:
            seq[lo], seq[hi] = seq[hi], seq[lo]
            lo += 1
            hi -= 1
    return best_gain


@kernel
def _or_opt_pass(ext, seq, work, fwd, bwd):
    """Take the best-improving Or-opt move (a segment of 1-3 moved, maybe reversed)."""
    n = seq.size
    fwd[0] = 0.0
    bwd[0] = 0.0
    for k in range(n - 1):
        fwd[k + 1] = fwd[k] + ext[seq[k], seq[k + 1]]
        bwd[k + 1] = bwd[k] + ext[seq[k + 1], seq[k]]
    best_gain = 0.0
    best = (-1, -1, -1, 0)
    for length in range(1, 4):
        for i in range(1, n - length):      # segment positions i .. i+length-1, ends fixed
            e = i + length - 1
            p, s = seq[i - 1], seq[e + 1]
            first, last = seq[i], seq[e]
            inner_fwd = fwd[e] - fwd[i]
            inner_bwd = bwd[e] - bwd[i]
            removed = ext[p, first] + ext[last, s] - ext[p, s]
            for k in range(n - 1):          # insert between positions k and k+1
                if k >= i - 1 and k <= e:
                    continue
                u, v = seq[k], seq[k + 1]
                gain = removed + ext[u, v] - ext[u, first] - ext[last, v]
                if gain > best_gain + _EPS * (removed + ext[u, v]):
                    best_gain, best = gain, (i, e, k, 0)
                if length > 1:
                    gain = removed + ext[u, v] - ext[u, last] - ext[first, v] \
                        + inner_fwd - inner_bwd
                    if gain > best_gain + _EPS * (removed + ext[u, v]):
                        best_gain, best = gain, (i, e, k, 1)
    i, e, k, reverse = best
    if i < 0:
        return 0.0
    m = 0
    for t in range(n):
        if i <= t <= e:
            continue
        work[m] = seq[t]
        m += 1
        if t == k:
            for q in range(e - i + 1):
                work[m] = seq[e - q] if reverse else seq[i + q]
                m += 1
    for t in range(n):
        seq[t] = work[t]
    return best_gain


@kernel
def _local_search(ext, seq, or_opt):
    """Improve ``seq`` in place by 2-opt (and Or-opt) to a local optimum; return its cost."""
    n = seq.size
    fwd = np.empty(n)
    bwd = np.empty(n)
    work = np.empty(n, dtype=seq.dtype)
    while True:
        gain = _two_opt_pass(ext, seq, fwd, bwd)
        if gain <= 0.0 and or_opt:
            gain = _or_opt_pass(ext, seq, work, fwd, bwd)
        if gain <= 0.0:
            break
    return _path_cost(ext, seq)


@kernel
def _nearest_neighbour(ext):
    """Return the nearest-neighbour sequence 0, ..., end of the extended matrix."""
    size = ext.shape[0]
    seq = np.empty(size, dtype=np.int64)
    seen = np.zeros(size, dtype=np.bool_)
    seq[0], seq[size - 1] = 0, size - 1
    seen[0] = seen[size - 1] = True
    cur = 0
    for pos in range(1, size - 1):
        best = -1
        for j in range(1, size - 1):
            if not seen[j] and (best < 0 or ext[cur, j] < ext[cur, best]):
                best = j
        seq[pos] = best
        seen[best] = True
        cur = best
    return seq


@kernel
def _colony_iteration(ext, cand, tau, eta_beta, q0, xi, tau0, draws, seqs, costs):
    """
    Build one order per ant by ACS's rule (local pheromone update), then local search each.

    ``draws[a, step, 0]`` decides exploit or explore, ``draws[a, step, 1]``
    the roulette: all randomness comes from the caller.
    """
    size = ext.shape[0]
    ants = seqs.shape[0]
    n_cand = cand.shape[1]
    seen = np.zeros(size, dtype=np.bool_)
    weights = np.empty(size)
    for a in range(ants):
        seen[:] = False
        seen[0] = seen[size - 1] = True
        seqs[a, 0], seqs[a, size - 1] = 0, size - 1
        cur = 0
        for pos in range(1, size - 1):
            nxt = -1
            total = 0.0
            count = 0
            for c in range(n_cand):
                j = cand[cur, c]
                if j < 0 or seen[j]:
                    continue
                w = tau[cur, j] * eta_beta[cur, j]
                weights[count] = w
                total += w
                count += 1
            if count == 0:      # every candidate visited: the best of the rest
                best_w = -1.0
                for j in range(1, size - 1):
                    if not seen[j]:
                        w = tau[cur, j] * eta_beta[cur, j]
                        if w > best_w:
                            best_w, nxt = w, j
            elif draws[a, pos, 0] < q0 or total <= 0.0:
                best_w = -1.0
                k = 0
                for c in range(n_cand):
                    j = cand[cur, c]
                    if j < 0 or seen[j]:
                        continue
                    if weights[k] > best_w:
                        best_w, nxt = weights[k], j
                    k += 1
            else:
                target = draws[a, pos, 1] * total
                acc = 0.0
                k = 0
                for c in range(n_cand):
                    j = cand[cur, c]
                    if j < 0 or seen[j]:
                        continue
                    acc += weights[k]
                    nxt = j
                    k += 1
                    if acc >= target:
                        break
            tau[cur, nxt] = (1.0 - xi) * tau[cur, nxt] + xi * tau0
            seqs[a, pos] = nxt
            seen[nxt] = True
            cur = nxt
        costs[a] = _local_search(ext, seqs[a], True)


def _candidate_lists(ext: NDArray[np.float64], count: int) -> NDArray[np.int64]:
    """Return each node's ``count`` cheapest successors among the stops (-1 pads)."""
    size = ext.shape[0]
    stops = np.arange(1, size - 1)
    cand = np.full((size, max(1, min(count, size - 2))), -1, dtype=np.int64)
    for i in range(size - 1):
        others = stops[stops != i]
        nearest = others[np.argsort(ext[i, others], kind='stable')][:cand.shape[1]]
        cand[i, :len(nearest)] = nearest
    return cand


def _order_from_seq(seq: NDArray[np.int64], fixed_end: bool) -> NDArray[np.intp]:
    inner = seq[1:] if fixed_end else seq[1:-1]
    return inner.astype(np.intp)


def nearest_neighbour_order(matrix: ArrayLike, *, fixed_end: bool = False) -> OrderResult:
    """
    Return nearest neighbour from node 0, improved by 2-opt to a local optimum.

    What a user writes by hand; the baseline of the benchmark.  Arguments as
    :func:`held_karp_order`.

    Examples
    --------
    >>> nearest_neighbour_order([[0, 1, 2], [0, 0, 1], [0, 1, 0]]).order.tolist()
    [1, 2]

    """
    cost = _checked(matrix, fixed_end)
    ext = _extended(cost, fixed_end)
    seq = _nearest_neighbour(ext)
    _local_search(ext, seq, False)
    order = _order_from_seq(seq, fixed_end)
    free = cost.shape[0] - 1 - int(fixed_end)
    return OrderResult(order, order_cost(cost, order), free <= 2, 'nearest_neighbour')


def colony_order(matrix: ArrayLike, *, fixed_end: bool = False, seed: int | None = 0,
                 budget_s: float | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 ants: int = 10, q0: float = 0.9, beta: float = 2.0, rho: float = 0.1,
                 xi: float = 0.1, candidates: int = 15, max_iterations: int = 2000,
                 stagnation: int = 100) -> OrderResult:
    """
    Return an order found by the Ant Colony System with 2-opt and Or-opt (module notes).

    Parameters
    ----------
    matrix : array_like, shape (M, M)
        Leg costs, rows depart, columns arrive; inf for no way.
    fixed_end : bool
        The last node is a fixed last stop.
    seed : int or None
        Of the colony's random numbers; None draws a fresh one.
    budget_s : float, optional
        Wall time the colony may take [s]; it returns the best order so far
        when it runs out (at least nearest neighbour + local search).
    should_stop : callable, optional
        True stops the colony after the current iteration.
    ants, q0, beta, rho, xi, candidates : number
        ACS's parameters: ants per iteration, the probability of the greedy
        choice, the heuristic exponent, the global and local evaporation
        rates, the candidate list length.
    max_iterations, stagnation : int
        Stop after this many iterations, or this many without improvement.

    Returns
    -------
    OrderResult
        ``exact`` (and ``method`` ``'held_karp'``) for at most 3 free stops,
        which the colony hands to :func:`held_karp_order`.

    Examples
    --------
    >>> rng = np.random.default_rng(3)
    >>> m = rng.uniform(1, 10, (9, 9))
    >>> colony_order(m, seed=1).cost == held_karp_order(m).cost
    True

    """
    t_begin = time.perf_counter()
    cost = _checked(matrix, fixed_end)
    free = cost.shape[0] - 1 - int(fixed_end)
    ext = _extended(cost, fixed_end)
    # inf legs (no way) become a large finite cost, so sums and comparisons stay exact
    finite = ext[np.isfinite(ext)]
    big = (finite.max() if finite.size else 1.0) * (ext.shape[0] + 1) + 1.0
    ext = np.where(np.isfinite(ext), ext, big)
    best_seq = _nearest_neighbour(ext)
    nn_cost = _path_cost(ext, best_seq)
    best_cost = _local_search(ext, best_seq, True)
    if free <= 3:
        # At most 6 orders: the local search's neighbourhood covers them.
        order = held_karp_order(cost, fixed_end=fixed_end).order if free > 0 else \
            _order_from_seq(best_seq, fixed_end)
        return OrderResult(order, order_cost(cost, order), True, 'trivial' if free <= 1 else
                           'held_karp')
    rng = np.random.default_rng(seed)
    size = ext.shape[0]
    tau0 = 1.0 / (free * max(nn_cost, 1e-12))
    tau = np.full((size, size), tau0)
    eta_beta = (1.0 / np.maximum(ext, 1e-9)) ** beta
    cand = _candidate_lists(ext, candidates)
    seqs = np.empty((ants, size), dtype=np.int64)
    costs = np.empty(ants)
    iteration = last_gain = 0
    timed_out = False
    while iteration < max_iterations and iteration - last_gain < stagnation:
        if budget_s is not None and time.perf_counter() - t_begin >= budget_s:
            timed_out = True
            break
        if should_stop is not None and should_stop():
            break
        draws = rng.random((ants, size, 2))
        _colony_iteration(ext, cand, tau, eta_beta, q0, xi, tau0, draws, seqs, costs)
        iteration += 1
        k = int(np.argmin(costs))
        if costs[k] < best_cost * (1.0 - 1e-12):
            best_cost = float(costs[k])
            best_seq = seqs[k].copy()
            last_gain = iteration
        # Global update: only the best order so far deposits.
        a, b = best_seq[:-1], best_seq[1:]
        tau[a, b] = (1.0 - rho) * tau[a, b] + rho / max(best_cost, 1e-12)
    order = _order_from_seq(best_seq, fixed_end)
    return OrderResult(order, order_cost(cost, order), False, 'colony', iteration, timed_out)


def solve_order(matrix: ArrayLike, *, fixed_end: bool = False, exact_limit: int = 12,
                seed: int | None = 0, budget_s: float | None = None,
                should_stop: Callable[[], bool] | None = None) -> OrderResult:
    """
    Return the exact order up to ``exact_limit`` free stops, the colony's above it.

    Examples
    --------
    >>> solve_order([[0, 4, 1], [0, 0, 1], [0, 1, 0]]).exact
    True

    """
    if not 0 <= exact_limit <= HELD_KARP_MAX_STOPS:
        raise ValueError(f'exact_limit must be in 0..{HELD_KARP_MAX_STOPS}, got {exact_limit!r}')
    size = np.shape(matrix)[0] if np.ndim(matrix) == 2 else 0
    free = size - 1 - int(fixed_end)
    if free <= exact_limit:
        return held_karp_order(matrix, fixed_end=fixed_end)
    return colony_order(matrix, fixed_end=fixed_end, seed=seed, budget_s=budget_s,
                        should_stop=should_stop)


@register_warm_up
def _warm_up() -> None:
    """Compile the order kernels on a 6-node matrix."""
    matrix = np.arange(36, dtype=np.float64).reshape(6, 6) % 7 + 1.0
    held_karp_order(matrix)
    held_karp_order(matrix, fixed_end=True)
    nearest_neighbour_order(matrix)
    colony_order(matrix, max_iterations=1)
