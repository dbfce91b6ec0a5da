"""
The exact cost-to-go field from a goal, and the walk down it.

:func:`cost_to_go` runs one Dijkstra from the goal over the 8-connected moves
of :mod:`.moves` (no corner cutting), or the 16-connected ones with
``connectivity=16`` (knight moves too), with the same symmetric step costs as
:func:`.astar.astar`, so the value at a cell is the cost of the cheapest path
from that cell to the goal.  The field does not depend on the start: it is the
colony's heuristic and, walked down with :func:`descend`, the optimal path
from any start.

The queue is a ring of buckets one cost unit wide.  Every step costs at least
1, so all cells in the lowest non-empty bucket are final and can be taken in
any order: exact, with no heap.

A 16-connected field walked down with ``descend(..., connectivity=16)`` gives
the 16-connected A*'s optimal path, rasterised to 8-connected cells as
:func:`.astar.astar` rasterises its own.  Every 8-connected move is also a
16-connected move of the same cost, so ``c_ij + D_j - D_i >= 0`` holds for
every allowed 8-connected move i -> j on a 16-connected field D too (up to
float32 rounding).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import DTypeLike, NDArray

from .costs import padded_cost_layer
from .errors import NoPathError
from .jit import kernel, register_warm_up
from .line_of_sight import kernel_array
from .moves import CONNECTIVITIES, KNIGHT_COSTS, KNIGHT_CROSSED, KNIGHT_OFFSETS, move_table
from .moves import NEIGHBOUR_OFFSETS, SQRT2, SQRT5, STEP_COSTS, weighted_knight_step
from .moves import weighted_step
from .scratch import Scratch
from .stop import raise_if_stopped, StopSignal

__all__ = ['cost_to_go', 'descend']

_NO_PATH, _GROW = 3, 4
#: Values of the field kernel's cell array.
_BLOCKED, _FREE, _NODE, _DONE = 0, 1, 2, 3
#: Cells between two reads of the stop flag (a power of two, minus one).
_POLL_MASK = 1023


class _FieldSearch(NamedTuple):
    """The arrays of one field search, on the padded flat grid."""

    #: uint8, one of _BLOCKED, _FREE, _NODE, _DONE per cell (see :func:`_field_kernel`).
    cells: NDArray[np.uint8]
    #: float32 cost layer (one element when ``cost_weight`` is 0).
    cost: NDArray[np.float32]
    cost_weight: float
    #: Row length of the padded grid [cells].
    stride: np.int64
    #: The stop flag (:class:`.stop.StopSignal`).
    flag: NDArray[np.int8]
    #: float64 cost to the goal per cell, filled by the search.
    dist: NDArray[np.float64]


class _MoveTable(NamedTuple):
    """Flat offsets and lengths of the moves, as :func:`.moves.move_table` returns them."""

    offsets: NDArray[np.int64]
    lengths: NDArray[np.float64]
    cross_a: NDArray[np.int64]
    cross_b: NDArray[np.int64]


class _BucketQueue(NamedTuple):
    """
    The ring of buckets: linked lists of entries from one pool.

    ``state = [bucket, live entries, entries used, first recycled entry,
    settled cells]`` carries the queue between calls of the run kernels.
    """

    head: NDArray[np.int32]
    entry_node: NDArray[np.int32]
    entry_next: NDArray[np.int32]
    state: NDArray[np.int64]


@kernel(inline='always')
def _push(queue, node, distance, free_entry, used):
    """Queue ``node`` in the bucket of ``distance``; return ``(free_entry, used)``."""
    if free_entry != -1:
        entry = free_entry    # a recycled entry
        free_entry = queue.entry_next[entry]
    else:
        entry = used
        used += 1
    slot = np.int64(distance) & (queue.head.size - 1)
    queue.entry_node[entry] = node
    queue.entry_next[entry] = queue.head[slot]
    queue.head[slot] = entry
    return free_entry, used


@kernel
def _field_run(search, moves, queue):
    """
    Settle cells until the queue is empty, the flag is up or the entry pool is full.

    The moves are any table of :func:`.moves.move_table` whose side cells
    need only be free (the 8 moves; 16 runs :func:`_field_run16`).

    Returns 0 done, the flag's value, or :data:`_GROW` (the caller grows the
    pool and calls again); no array is reallocated in here, which keeps the
    loop fast.
    """
    cells, cost, cost_weight, dist = search.cells, search.cost, search.cost_weight, search.dist
    head, entry_node, entry_next, state = queue
    n_moves = moves.offsets.size
    weighted = cost_weight > 0.0
    ring_mask = head.size - 1
    capacity = entry_node.size
    bucket, live, used, free_entry, settled = state[0], state[1], state[2], state[3], state[4]
    status = 0
    while live > 0:
        if free_entry == -1 and used + n_moves > capacity:
            status = _GROW
            break
        slot = bucket & ring_mask
        e = head[slot]
        if e == -1:
            bucket += 1
            continue
        cur = np.int64(entry_node[e])
        if cells[cur] != _DONE and (settled & _POLL_MASK) == 0 and search.flag[0] != 0:
            status = np.int64(search.flag[0])
            break
        head[slot] = entry_next[e]
        entry_next[e] = free_entry
        free_entry = e
        live -= 1
        if cells[cur] == _DONE:
            continue  # settled from an earlier entry
        cells[cur] = _DONE
        settled += 1
        d_cur = dist[cur]
        cost_cur = cost[cur] if weighted else 0.0
        for m in range(n_moves):
            nxt = cur + moves.offsets[m]
            if cells[nxt] != _NODE or cells[cur + moves.cross_a[m]] == _BLOCKED \
                    or cells[cur + moves.cross_b[m]] == _BLOCKED:
                continue
            step = moves.lengths[m]
            if weighted:
                step = weighted_step(step, cost_weight, cost_cur, cost[nxt])
            d_new = d_cur + step
            if d_new < dist[nxt]:
                dist[nxt] = d_new
                free_entry, used = _push(queue, nxt, d_new, free_entry, used)
                live += 1
    state[0], state[1], state[2], state[3], state[4] = bucket, live, used, free_entry, settled
    return status


@kernel
def _field_run16(search, queue):
    """
    :func:`_field_run` for the 16 moves, with the move rules unrolled.

    The eight neighbours' cell values are read once per settled cell: they are
    the targets of the straight and diagonal moves, the side cells of the
    diagonals (free) and the crossed cells of the knight moves (nodes, see
    :func:`cost_to_go`); a knight move's target is read only when both its
    crossed cells are nodes and the diagonal one is not yet settled.  The
    moves that pass go to a short list, which one loop relaxes.  (Helpers that
    take the arrays would make it three times slower: a call passes arrays
    with reference counting, even inlined.)
    """
    cells, cost, cost_weight, dist = search.cells, search.cost, search.cost_weight, search.dist
    stride = search.stride
    head, entry_node, entry_next, state = queue
    weighted = cost_weight > 0.0
    ring_mask = head.size - 1
    capacity = entry_node.size
    targets = np.empty(16, dtype=np.int64)
    lengths = np.empty(16)
    bucket, live, used, free_entry, settled = state[0], state[1], state[2], state[3], state[4]
    status = 0
    while live > 0:
        if free_entry == -1 and used + 16 > capacity:
            status = _GROW
            break
        slot = bucket & ring_mask
        e = head[slot]
        if e == -1:
            bucket += 1
            continue
        cur = np.int64(entry_node[e])
        if cells[cur] != _DONE and (settled & _POLL_MASK) == 0 and search.flag[0] != 0:
            status = np.int64(search.flag[0])
            break
        head[slot] = entry_next[e]
        entry_next[e] = free_entry
        free_entry = e
        live -= 1
        if cells[cur] == _DONE:
            continue  # settled from an earlier entry
        cells[cur] = _DONE
        settled += 1
        up, down = cur - stride, cur + stride
        cost_cur = cost[cur] if weighted else 0.0
        v_n, v_s, v_w, v_e = cells[up], cells[down], cells[cur - 1], cells[cur + 1]
        v_nw, v_ne = cells[up - 1], cells[up + 1]
        v_sw, v_se = cells[down - 1], cells[down + 1]
        k = 0
        # Straight moves.
        if v_n == _NODE:
            targets[k], lengths[k] = up, 1.0
            k += 1
        if v_s == _NODE:
            targets[k], lengths[k] = down, 1.0
            k += 1
        if v_w == _NODE:
            targets[k], lengths[k] = cur - 1, 1.0
            k += 1
        if v_e == _NODE:
            targets[k], lengths[k] = cur + 1, 1.0
            k += 1
        # Diagonals: both side cells free.
        if v_nw == _NODE and v_n != _BLOCKED and v_w != _BLOCKED:
            targets[k], lengths[k] = up - 1, SQRT2
            k += 1
        if v_ne == _NODE and v_n != _BLOCKED and v_e != _BLOCKED:
            targets[k], lengths[k] = up + 1, SQRT2
            k += 1
        if v_sw == _NODE and v_s != _BLOCKED and v_w != _BLOCKED:
            targets[k], lengths[k] = down - 1, SQRT2
            k += 1
        if v_se == _NODE and v_s != _BLOCKED and v_e != _BLOCKED:
            targets[k], lengths[k] = down + 1, SQRT2
            k += 1
        n_straight = k      # the knight moves after these come weighed already
        # Knight moves: (d_row, 2 d_col) crosses (0, d_col) and (d_row, d_col);
        # (2 d_row, d_col) crosses (d_row, 0) and (d_row, d_col).  Both must be nodes.
        # A knight move whose diagonal cell b is settled is skipped: b (settled from
        # this bucket or a lower one, so D_b < D_cur + 1) has relaxed the target t, a
        # straight step away, with D_b + 1 + w (c_b + c_t) / 2, which is below the
        # knight's D_cur + sqrt(5) (1 + w (c_cur + c_x + c_b + c_t) / 4) whatever the
        # costs (2 < sqrt(5) and 1/2 < sqrt(5)/4).  That skips about half the knight
        # moves (those pointing back at the goal).  With costs a knight move weighs
        # the four cells it passes (weighted_knight_step).
        if v_nw == _NODE:
            if v_w >= _NODE and cells[up - 2] == _NODE:
                targets[k] = up - 2
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[cur - 1], cost[up - 1], cost[up - 2])
                k += 1
            if v_n >= _NODE and cells[up - stride - 1] == _NODE:
                targets[k] = up - stride - 1
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[up], cost[up - 1], cost[up - stride - 1])
                k += 1
        if v_ne == _NODE:
            if v_e >= _NODE and cells[up + 2] == _NODE:
                targets[k] = up + 2
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[cur + 1], cost[up + 1], cost[up + 2])
                k += 1
            if v_n >= _NODE and cells[up - stride + 1] == _NODE:
                targets[k] = up - stride + 1
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[up], cost[up + 1], cost[up - stride + 1])
                k += 1
        if v_sw == _NODE:
            if v_w >= _NODE and cells[down - 2] == _NODE:
                targets[k] = down - 2
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[cur - 1], cost[down - 1], cost[down - 2])
                k += 1
            if v_s >= _NODE and cells[down + stride - 1] == _NODE:
                targets[k] = down + stride - 1
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[down], cost[down - 1], cost[down + stride - 1])
                k += 1
        if v_se == _NODE:
            if v_e >= _NODE and cells[down + 2] == _NODE:
                targets[k] = down + 2
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[cur + 1], cost[down + 1], cost[down + 2])
                k += 1
            if v_s >= _NODE and cells[down + stride + 1] == _NODE:
                targets[k] = down + stride + 1
                lengths[k] = SQRT5 if not weighted else weighted_knight_step(
                    cost_weight, cost_cur, cost[down], cost[down + 1], cost[down + stride + 1])
                k += 1
        d_cur = dist[cur]
        for i in range(k):
            nxt = targets[i]
            step = lengths[i]
            if weighted and i < n_straight:
                step = weighted_step(step, cost_weight, cost_cur, cost[nxt])
            d_new = d_cur + step
            if d_new < dist[nxt]:
                dist[nxt] = d_new
                free_entry, used = _push(queue, nxt, d_new, free_entry, used)
                live += 1
    state[0], state[1], state[2], state[3], state[4] = bucket, live, used, free_entry, settled
    return status


@kernel
def _field_kernel(search, moves, goal):
    """
    Dijkstra from flat ``goal`` over the padded flat grid into ``search.dist``; return the status.

    ``search.cells`` (uint8) holds 0 for blocked, 1 for free cells the search
    may not use (outside the node mask; the corner rule still sees them as
    free), 2 for the cells it may use; it marks settled cells 3.  With 16
    moves (``moves`` of 16) the grid is padded by two cells and
    :func:`_field_run16` settles them.  Status 0 done, 1 cancelled, 2 out of
    time.
    The queue is a ring of linked lists of entries from one pool; popped
    entries are recycled, so the pool stays about the size of the frontier.
    """
    knight = moves.offsets.size > 8
    dist = search.dist
    for k in range(dist.size):
        dist[k] = np.inf
    # A step costs in [1, max_step); a cell settled from bucket k lands in
    # k + 1 ... k + 1 + int(max_step), so this many buckets never wrap onto live ones.
    max_step = moves.lengths.max() * (1.0 + search.cost_weight)
    n_buckets = 4
    while n_buckets < max_step + 3.0:
        n_buckets *= 2  # a power of two: the slot is a mask, not a division
    head = np.full(n_buckets, -1, dtype=np.int32)
    capacity = 1 << 14
    entry_node = np.empty(capacity, dtype=np.int32)
    entry_next = np.empty(capacity, dtype=np.int32)
    entry_node[0], entry_next[0] = goal, -1
    head[0] = 0
    dist[goal] = 0.0
    state = np.array([0, 1, 1, -1, 0], dtype=np.int64)
    while True:
        queue = _BucketQueue(head, entry_node, entry_next, state)
        if knight:
            status = _field_run16(search, queue)
        else:
            status = _field_run(search, moves, queue)
        if status != _GROW:
            return np.int64(status)
        used = state[2]
        capacity *= 2
        grown_node = np.empty(capacity, dtype=np.int32)
        grown_next = np.empty(capacity, dtype=np.int32)
        for k in range(used):   # loops compile much faster than slice assignments
            grown_node[k] = entry_node[k]
            grown_next[k] = entry_next[k]
        entry_node, entry_next = grown_node, grown_next


def cost_to_go(blocked: NDArray[np.bool_], goal: tuple[int, int], *,
               stop: StopSignal | None = None,
               cell_cost: NDArray[np.floating] | None = None,
               cost_weight: float = 0.0,
               node_mask: NDArray[np.bool_] | None = None,
               connectivity: int = 8,
               dtype: DTypeLike = np.float64,
               workspace: Scratch | None = None) -> NDArray[np.floating]:
    """
    Return the exact cost of the cheapest 8- (or 16-) connected path from every cell to ``goal``.

    The moves are those of :func:`.astar.astar` with the same ``connectivity``
    (:mod:`.moves`): straight steps, diagonals whose two side cells are free
    and, with 16, knight moves at sqrt(5) whose two crossed cells are free.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.  Not modified.
    goal : tuple of int
        ``(row, col)``, inside the grid, free and inside ``node_mask``.
    stop : StopSignal, optional
        Its flag is read every 1024 settled cells; the caller runs it (``with``).
    cell_cost : ndarray of float, shape (H, W), optional
        A cost per cell in [0, 1); steps cost as in :func:`.astar.astar`.
    cost_weight : float
        Weight of ``cell_cost`` (>= 0).
    node_mask : ndarray of bool, shape (H, W), optional
        The cells the search may use (e.g. a corridor).  The side cells of a
        diagonal need only be free (the corner rule looks at ``blocked``
        only); the two cells a knight move crosses must be inside the mask
        too, since the rasterised path (:func:`descend`) passes through them.
    connectivity : {8, 16}
        8 moves, or 16 with the knight moves.
    dtype : numpy dtype
        Of the returned field (float32 halves a cached field's memory).
    workspace : Scratch, optional
        Arrays to search in, reused from an earlier search (their memory is
        paged in already); fresh ones without it.  The returned field is
        always a new array, so the workspace may be reused at once.

    Returns
    -------
    ndarray, shape (H, W)
        Cost to the goal [cells, weighted by the cost layer]; 0 at the goal,
        ``inf`` where unreachable, blocked or outside ``node_mask``.

    Raises
    ------
    NoPathError
        When the goal is outside the grid, blocked or outside ``node_mask``.
    PlanningCancelledError, PlanningTimeoutError
        When the stop flag says so.
    ValueError
        For a connectivity other than 8 or 16, or a mask or cost layer of
        the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> field = cost_to_go(np.zeros((2, 3), bool), (0, 0))
    >>> field.round(3).tolist()
    [[0.0, 1.0, 2.0], [1.0, 1.414, 2.414]]
    >>> cost_to_go(np.zeros((2, 3), bool), (0, 0), connectivity=16).round(3).tolist()
    [[0.0, 1.0, 2.0], [1.0, 1.414, 2.236]]

    """
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f'connectivity must be 8 or 16, got {connectivity!r}')
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    nodes = ~blocked
    if node_mask is not None:
        node_mask = np.asarray(node_mask, dtype=bool)
        if node_mask.shape != blocked.shape:
            raise ValueError(f'node_mask has shape {node_mask.shape}, the grid '
                             f'{blocked.shape}')
        nodes &= node_mask
    row, col = int(goal[0]), int(goal[1])
    if not (0 <= row < height and 0 <= col < width and nodes[row, col]):
        raise NoPathError(f'goal {tuple(goal)} is outside the grid, blocked or outside '
                          'the node mask')
    pad = 1 if connectivity == 8 else 2  # knight moves reach two cells out
    stride = width + 2 * pad
    size = (height + 2 * pad) * stride
    if workspace is None:
        workspace = Scratch()
    padded = workspace.array('field_cells', size, np.uint8, 0).reshape(height + 2 * pad, stride)
    inner = padded[pad:pad + height, pad:pad + width]
    inner[...] = ~blocked   # _FREE
    inner += nodes          # _NODE where the search may go
    cost, weight = padded_cost_layer(cell_cost, cost_weight, blocked.shape, pad)
    offsets, lengths, cross_a, cross_b = move_table(connectivity, stride)
    if stop is not None:
        stop.poll()
    flag = stop.flag if stop is not None else np.zeros(1, dtype=np.int8)
    dist = workspace.array('field_dist', size, np.float64)  # the search fills it
    search = _FieldSearch(padded.ravel(), cost, weight, np.int64(stride), flag, dist)
    status = _field_kernel(search, _MoveTable(offsets, lengths, cross_a, cross_b),
                           np.int64((row + pad) * stride + col + pad))
    raise_if_stopped(int(status), 'the cost-to-go field')
    return dist.reshape(height + 2 * pad, stride)[pad:pad + height, pad:pad + width] \
        .astype(dtype)


@kernel
def _descend_kernel(field, blocked, cost, cost_weight, start_row, start_col,
                    d_rows, d_cols, lengths, crossed, rasterise, flag):
    """
    Walk down ``field``; return ``(status, rows, cols)`` (status 3: stuck).

    ``crossed[m]`` holds the two cells move ``m`` needs free, relative to its
    source (unused for the straight moves 0-3); from move 8 on (knight
    moves) they must have a finite field value too, and with ``rasterise``
    the walk returns the cells a knight move passes, as :func:`.astar.astar`.
    """
    height, width = field.shape
    n_moves = d_rows.size
    weighted = cost_weight > 0.0
    capacity = 1024
    rows = np.empty(capacity, dtype=np.int64)
    cols = np.empty(capacity, dtype=np.int64)
    r, c = start_row, start_col
    rows[0], cols[0] = r, c
    n = 1
    steps = 0
    while field[r, c] > 0.0:
        here = field[r, c]
        best = np.inf
        best_m = -1
        for m in range(n_moves):
            nr, nc = r + d_rows[m], c + d_cols[m]
            if nr < 0 or nr >= height or nc < 0 or nc >= width or blocked[nr, nc]:
                continue
            there = field[nr, nc]
            if not there < here:
                continue  # only downhill, so the walk always ends
            if m >= 4:
                ar, ac = r + crossed[m, 0, 0], c + crossed[m, 0, 1]
                br, bc = r + crossed[m, 1, 0], c + crossed[m, 1, 1]
                if blocked[ar, ac] or blocked[br, bc]:
                    continue  # a cut corner (the cells lie between r, c and nr, nc)
                if m >= 8 and not (np.isfinite(field[ar, ac])
                                   and np.isfinite(field[br, bc])):
                    continue  # a knight move over cells outside the field's node mask
            step = lengths[m]
            if weighted and m >= 8:
                step = weighted_knight_step(cost_weight, cost[r, c], cost[ar, ac], cost[br, bc],
                                            cost[nr, nc])
            elif weighted:
                step = weighted_step(step, cost_weight, cost[r, c], cost[nr, nc])
            if step + there < best:
                best = step + there
                best_m = m
        if best_m < 0:
            return np.int64(_NO_PATH), rows[:n], cols[:n]
        if n + 3 > capacity:
            capacity *= 2
            grown_rows = np.empty(capacity, dtype=np.int64)
            grown_cols = np.empty(capacity, dtype=np.int64)
            for k in range(n):
                grown_rows[k] = rows[k]
                grown_cols[k] = cols[k]
            rows, cols = grown_rows, grown_cols
        nr, nc = r + d_rows[best_m], c + d_cols[best_m]
        if rasterise and best_m >= 8:
            ar, ac = crossed[best_m, 0, 0], crossed[best_m, 0, 1]
            br, bc = crossed[best_m, 1, 0], crossed[best_m, 1, 1]
            # As 8-connected steps (the rule of the 16-connected A*): a straight and a
            # diagonal step where the diagonal's other side cell is free, else a
            # diagonal and a straight step, else three straight steps.
            if not blocked[nr - (br - ar), nc - (bc - ac)]:
                rows[n], cols[n] = r + ar, c + ac
                n += 1
            elif not blocked[r + (br - ar), c + (bc - ac)]:
                rows[n], cols[n] = r + br, c + bc
                n += 1
            else:
                rows[n], cols[n] = r + ar, c + ac
                rows[n + 1], cols[n + 1] = r + br, c + bc
                n += 2
        r, c = nr, nc
        rows[n], cols[n] = r, c
        n += 1
        steps += 1
        if (steps & _POLL_MASK) == 0 and flag[0] != 0:
            return np.int64(flag[0]), rows[:n], cols[:n]
    return np.int64(0), rows[:n], cols[:n]


def _descent_moves(connectivity: int):
    """Return ``(d_rows, d_cols, lengths, crossed)`` of the descent kernel's moves."""
    crossed = np.zeros((len(NEIGHBOUR_OFFSETS), 2, 2), dtype=np.int64)
    for m, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS.tolist()):
        if dr and dc:
            crossed[m] = [(dr, 0), (0, dc)]
    moves, lengths = NEIGHBOUR_OFFSETS, STEP_COSTS
    if connectivity == 16:
        moves = np.concatenate([moves, KNIGHT_OFFSETS])
        lengths = np.concatenate([lengths, KNIGHT_COSTS])
        crossed = np.concatenate([crossed, KNIGHT_CROSSED])
    return (moves[:, 0].copy(), moves[:, 1].copy(), np.ascontiguousarray(lengths),
            np.ascontiguousarray(crossed))


_DESCENT_MOVES = {connectivity: _descent_moves(connectivity) for connectivity in CONNECTIVITIES}


def descend(field: NDArray[np.floating], start: tuple[int, int], *,
            blocked: NDArray[np.bool_],
            cell_cost: NDArray[np.floating] | None = None,
            cost_weight: float = 0.0,
            connectivity: int = 8,
            rasterise: bool = True,
            stop: StopSignal | None = None) -> NDArray[np.intp]:
    """
    Walk from ``start`` down a cost-to-go field to its goal.

    Each step takes the allowed move to ``j`` that minimises
    ``step_cost + field[j]``, among the 8 (or 16) moves of :func:`cost_to_go`:
    ``j`` free with a lower field value, a diagonal's side cells free, a
    knight move's two crossed cells free and of finite field value (inside
    the field's node mask, as :func:`cost_to_go` requires).  On an exact
    field (:func:`cost_to_go` with the same ``cell_cost``, ``cost_weight``
    and ``connectivity``) that is an optimal path, of cost ``field[start]``.

    Parameters
    ----------
    field : ndarray of float, shape (H, W)
        Cost to the goal, 0 at the goal, ``inf`` where unreachable.
    start : tuple of int
        ``(row, col)`` inside the grid.
    blocked : ndarray of bool, shape (H, W)
        The mask the field was computed on.
    cell_cost : ndarray of float, shape (H, W), optional
        The cost layer the field was computed with.
    cost_weight : float
        Its weight.
    connectivity : {8, 16}
        The moves the field was computed with.
    rasterise : bool
        With 16: return each knight move as the two or three 8-connected steps
        through the cells it crosses, exactly as :func:`.astar.astar` does
        (True), or the move's end cells only (False: the path's cost is then
        the sum of its step costs).  No effect with 8.
    stop : StopSignal, optional
        Its flag is read every 1024 moves.

    Returns
    -------
    ndarray of intp, shape (N, 2)
        ``(row, col)`` from ``start`` to the goal, both included.

    Raises
    ------
    NoPathError
        When ``start`` is outside the grid or unreachable (``inf``), or the
        walk meets a cell with no downhill neighbour (not a cost-to-go field).
    ValueError
        For a connectivity other than 8 or 16, or ``blocked`` of another shape.

    """
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f'connectivity must be 8 or 16, got {connectivity!r}')
    field = np.asarray(field)
    if field.dtype not in (np.float32, np.float64):
        field = field.astype(np.float64)
    # Writable, as the warm-up compiled it (a read-only map would compile the walk again).
    blocked = kernel_array(blocked, np.bool_)
    if blocked.shape != field.shape:
        raise ValueError(f'blocked has shape {blocked.shape}, the field {field.shape}')
    height, width = field.shape
    row, col = int(start[0]), int(start[1])
    if not (0 <= row < height and 0 <= col < width) or not np.isfinite(field[row, col]):
        raise NoPathError(f'start {tuple(start)} is outside the grid or cannot reach the '
                          "field's goal")
    cost, weight = padded_cost_layer(cell_cost, cost_weight, field.shape, 0)
    if weight > 0.0:
        cost = cost.reshape(field.shape)
    else:
        cost = np.zeros((1, 1), dtype=np.float32)
    flag = stop.flag if stop is not None else np.zeros(1, dtype=np.int8)
    d_rows, d_cols, lengths, crossed = _DESCENT_MOVES[connectivity]
    status, rows, cols = _descend_kernel(field, blocked, cost, weight, np.int64(row),
                                         np.int64(col), d_rows, d_cols, lengths, crossed,
                                         bool(rasterise), flag)
    raise_if_stopped(int(status), 'the walk down the field', f'{len(rows)} cells')
    if status == _NO_PATH:
        raise NoPathError(f'the walk from {tuple(start)} stopped at '
                          f'{(int(rows[-1]), int(cols[-1]))}: no lower neighbour')
    return np.stack([rows, cols], axis=1).astype(np.intp)


@register_warm_up
def _warm_up_field() -> None:
    """Compile the field and descent kernels on a 4x4 grid, for the planner's float32 fields."""
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 1] = True
    cost = np.full((4, 4), 0.25, dtype=np.float32)
    # Both move sets run the same compiled versions; 16 is run too, to be sure of it.  A
    # float64 field (cost_to_go's default, not the planner's) compiles its descent on first
    # use: a second compiled walk would cost every cold start about a second.
    for connectivity in CONNECTIVITIES:
        field = cost_to_go(blocked, (3, 3), dtype=np.float32, connectivity=connectivity)
        descend(field, (0, 0), blocked=blocked, connectivity=connectivity)
        field = cost_to_go(blocked, (3, 3), cell_cost=cost, cost_weight=1.0, dtype=np.float32,
                           connectivity=connectivity)
        descend(field, (0, 0), blocked=blocked, cell_cost=cost, cost_weight=1.0,
                connectivity=connectivity)
