"""
A* on a blocked mask: 8-connected (the paper's), or 16-connected (ours); compiled.

The moves and their rules are those of :mod:`.moves`: straight steps at cost 1,
diagonals at sqrt(2) only when both side cells are free (no corner cutting, the
Moving AI rule), and with ``connectivity=16`` knight moves at sqrt(5) only when
both cells they cross are free.  16-connected paths follow straight lines more
closely, which leaves smoothing better places to cut; they are returned
rasterised to 8-connected cells so the colony can use them.

An optional cost layer scales each step by ``1 + cost_weight * mean cost`` of
its two end cells (see :mod:`.moves`).  The heuristic is the obstacle-free
distance over the same moves (octile for 8, its knight-move analogue for 16),
admissible and consistent because every step costs at least its length, so
the returned path is optimal.

The search is one numba kernel (:func:`_astar_kernel`) over a flat padded grid
with an open set of flat arrays (a ring of f-buckets, the lowest one a binary
heap); it releases the GIL and reads a stop flag (:class:`.stop.StopSignal`)
every 1024 expansions.
"""

from __future__ import annotations

import contextlib
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .errors import NoPathError
from .jit import kernel, register_warm_up
from .costs import padded_cost_layer
from .moves import CONNECTIVITIES, KNIGHT_OFFSETS, move_table, NEIGHBOUR_OFFSETS, path_length
from .moves import SQRT2, SQRT5, STEP_COSTS, weighted_knight_step, weighted_step
from .stop import raise_if_stopped, StopSignal

__all__ = ['astar', 'path_length', 'CONNECTIVITIES', 'NEIGHBOUR_OFFSETS', 'STEP_COSTS']

#: Kernel status codes (1 and 2 are the stop flag's values).
_FOUND, _NO_PATH, _GROW = 0, 3, 4
#: Values of the kernel's cell array.
_BLOCKED, _OPEN, _CLOSED = 0, 1, 2
#: Expansions between two reads of the stop flag (a power of two, minus one).
_POLL_MASK = 1023
#: Buckets of the open set per unit of f.
_BUCKETS_PER_UNIT = 8.0


@kernel(inline='always')
def _sift_up(heap_f, heap_h, heap_node, i):
    """Move heap entry ``i`` up to its place; order by f, then by h (nearer the goal first)."""
    f, h, node = heap_f[i], heap_h[i], heap_node[i]
    while i > 0:
        p = (i - 1) >> 1
        if f < heap_f[p] or (f == heap_f[p] and h < heap_h[p]):
            heap_f[i], heap_h[i], heap_node[i] = heap_f[p], heap_h[p], heap_node[p]
            i = p
        else:
            break
    heap_f[i], heap_h[i], heap_node[i] = f, h, node


@kernel(inline='always')
def _sift_down(heap_f, heap_h, heap_node, size):
    """Move the root entry down to its place in a heap of ``size`` entries."""
    i = 0
    f, h, node = heap_f[0], heap_h[0], heap_node[0]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        r = c + 1
        if r < size and (heap_f[r] < heap_f[c] or (heap_f[r] == heap_f[c]
                                                   and heap_h[r] < heap_h[c])):
            c = r
        if heap_f[c] < f or (heap_f[c] == f and heap_h[c] < h):
            heap_f[i], heap_h[i], heap_node[i] = heap_f[c], heap_h[c], heap_node[c]
            i = c
        else:
            break
    heap_f[i], heap_h[i], heap_node[i] = f, h, node


@kernel(inline='always')
def _heuristic(d_row, d_col, knight):
    """Obstacle-free distance over 8 (or 16) moves for an offset of the goal [cells]."""
    dr, dc = abs(d_row), abs(d_col)
    lo, hi = (dr, dc) if dr < dc else (dc, dr)
    if not knight:
        return hi + (SQRT2 - 1.0) * lo
    # Knight moves while the offset is at least twice as long one way, then diagonals.
    if 2 * lo <= hi:
        return lo * SQRT5 + (hi - 2 * lo)
    return (hi - lo) * SQRT5 + (2 * lo - hi) * SQRT2


class _AstarSearch(NamedTuple):
    """The grid and the per-cell arrays of one A* search (padded flat grid)."""

    #: uint8: 0 blocked, 1 open, 2 closed.
    cells: NDArray[np.uint8]
    #: float32 cost layer (one element when ``cost_weight`` is 0).
    cost: NDArray[np.float32]
    cost_weight: float
    goal: np.int64
    stride: np.int64
    #: Scale of the heap's rounded f keys.
    key_scale: float
    flag: NDArray[np.int8]
    #: Cost from the start, and the parent of each cell (-1: none).
    g: NDArray[np.float64]
    parent: NDArray[np.int32]


class _AstarMoves(NamedTuple):
    """The moves: :func:`.moves.move_table` and the row and column of each."""

    offsets: NDArray[np.int64]
    lengths: NDArray[np.float64]
    cross_a: NDArray[np.int64]
    cross_b: NDArray[np.int64]
    rows: NDArray[np.int64]
    cols: NDArray[np.int64]


class _OpenSet(NamedTuple):
    """The lowest bucket's heap and the later buckets' entry lists (see :func:`_astar_kernel`)."""

    heap_f: NDArray[np.float64]
    heap_h: NDArray[np.float64]
    heap_node: NDArray[np.int32]
    head: NDArray[np.int32]
    entry_node: NDArray[np.int32]
    entry_g: NDArray[np.float64]
    entry_h: NDArray[np.float64]
    entry_next: NDArray[np.int32]


@kernel
def _astar_run(search, moves, open_set, state):
    """
    Run A* on the open set in ``state`` until it ends or an array is full.

    ``state = [heap size, expansions, bucket, live entries, entries used,
    first recycled entry]``.  Returns the status: found, no path, stopped
    (the flag's value) or :data:`_GROW` (the caller grows the heap and the
    entry pool and calls again).  No array is reallocated in here: that keeps
    LLVM's hands free for the loop (a reallocation inside it made the loop
    about 4x slower).
    """
    cells, cost, cost_weight, goal, stride, key_scale, flag, g, parent = search
    offsets, lengths, cross_a, cross_b, move_rows, move_cols = moves
    heap_f, heap_h, heap_node, head, entry_node, entry_g, entry_h, entry_next = open_set
    n_moves = offsets.size
    knight = n_moves > 8
    weighted = cost_weight > 0.0
    goal_row, goal_col = goal // stride, goal % stride
    ring_mask = head.size - 1
    heap_capacity = heap_f.size
    pool_capacity = entry_node.size
    size, expansions, bucket = state[0], state[1], state[2]
    live, used, free_entry = state[3], state[4], state[5]
    status = _NO_PATH
    while True:
        if size + n_moves > heap_capacity or used + n_moves > pool_capacity:
            status = _GROW
            break
        slot = bucket & ring_mask
        e = head[slot]
        if e != -1:
            # Entries of the bucket just reached join the heap, all before any pop.
            head[slot] = entry_next[e]
            node = entry_node[e]
            if cells[node] != _CLOSED and entry_g[e] == g[node]:  # else a stale entry
                heap_f[size] = np.floor((entry_g[e] + entry_h[e]) * key_scale + 0.5)
                heap_h[size] = entry_h[e]
                heap_node[size] = node
                _sift_up(heap_f, heap_h, heap_node, size)
                size += 1
            entry_next[e] = free_entry
            free_entry = e
            live -= 1
            continue
        if size == 0:
            if live == 0:
                break
            bucket += 1
            continue
        cur = np.int64(heap_node[0])
        size -= 1
        if size > 0:
            heap_f[0], heap_h[0], heap_node[0] = heap_f[size], heap_h[size], heap_node[size]
            _sift_down(heap_f, heap_h, heap_node, size)
        if cells[cur] == _CLOSED:
            continue  # a stale entry of a cell closed already
        if cur == goal:
            status = _FOUND
            break
        if (expansions & _POLL_MASK) == 0 and flag[0] != 0:
            status = np.int64(flag[0])
            break
        cells[cur] = _CLOSED
        expansions += 1
        g_cur = g[cur]
        cost_cur = cost[cur] if weighted else 0.0
        d_row = cur // stride - goal_row
        d_col = cur % stride - goal_col
        for m in range(n_moves):
            nxt = cur + offsets[m]
            if cells[nxt] != _OPEN or cells[cur + cross_a[m]] == _BLOCKED \
                    or cells[cur + cross_b[m]] == _BLOCKED:
                continue
            step = lengths[m]
            if weighted and m >= 8:
                # A knight move weighs the two cells it crosses too (moves.py).
                step = weighted_knight_step(cost_weight, cost_cur, cost[cur + cross_a[m]],
                                            cost[cur + cross_b[m]], cost[nxt])
            elif weighted:
                step = weighted_step(step, cost_weight, cost_cur, cost[nxt])
            g_new = g_cur + step
            if g_new < g[nxt]:
                g[nxt] = g_new
                parent[nxt] = cur
                h = _heuristic(d_row + move_rows[m], d_col + move_cols[m], knight)
                f = g_new + h
                b = np.int64(f * _BUCKETS_PER_UNIT)
                if b <= bucket:
                    heap_f[size] = np.floor(f * key_scale + 0.5)
                    heap_h[size] = h
                    heap_node[size] = nxt
                    _sift_up(heap_f, heap_h, heap_node, size)
                    size += 1
                    continue
                if free_entry != -1:
                    e = free_entry
                    free_entry = entry_next[e]
                else:
                    e = used
                    used += 1
                slot = b & ring_mask
                entry_node[e], entry_g[e], entry_h[e] = nxt, g_new, h
                entry_next[e] = head[slot]
                head[slot] = e
                live += 1
    state[0], state[1], state[2] = size, expansions, bucket
    state[3], state[4], state[5] = live, used, free_entry
    return status


@kernel
def _grown(values, size):
    """Return a copy of ``values[:size]`` in an array twice as long."""
    grown = np.empty(2 * values.size, dtype=values.dtype)
    # A loop, not a slice assignment: much less machine code to compile (a cold start).
    for k in range(size):
        grown[k] = values[k]
    return grown


@kernel
def _astar_kernel(cells, cost, cost_weight, start, goal, stride, key_scale,
                  offsets, lengths, cross_a, cross_b, move_rows, move_cols, flag):
    """
    Search the flat padded grid ``cells`` from ``start`` to ``goal``.

    ``cells`` is uint8, 0 blocked and 1 free; the search marks closed cells 2
    in it (one byte array for both, so fewer cache lines per expansion).

    Returns ``(status, flat_cells, cost, expansions)``: status 0 found, 1
    cancelled, 2 out of time, 3 no path; ``flat_cells`` from start to goal,
    knight moves rasterised to 8-connected steps.

    The open set is a ring of buckets 1/8 unit of f wide.  Only the lowest
    bucket is a binary heap, so cells leave in exactly the order of one big
    heap while the heap stays small enough for the cache; later buckets are
    linked lists of ``(cell, g, h)`` entries from one recycled pool, and an
    entry whose g is no longer the cell's is dropped when its bucket comes
    up.  The heap orders by ``round(f * key_scale)``, then by h (nearer the
    goal first).  The rounding matters: sums of the same steps in another
    order differ in the last bits, and without it that noise, not h, would
    break the ties of f, and A* would open every cell of an open room.
    """
    n_cells = cells.size
    knight = offsets.size > 8
    g = np.full(n_cells, np.inf)
    parent = np.full(n_cells, -1, dtype=np.int32)
    heap_f = np.empty(1 << 12)
    heap_h = np.empty(1 << 12)
    heap_node = np.empty(1 << 12, dtype=np.int32)
    # f grows by less than two steps per expansion (the heuristic is a metric over
    # the moves), so a ring of this many buckets never wraps onto a live one.
    # Narrow buckets keep the heap small (1/8 was about 2x faster than 1 on the
    # Nav2 warehouse; noisy).
    max_step = lengths.max() * (1.0 + cost_weight)
    n_buckets = 4
    while n_buckets < (2.0 * max_step + 1.0) * _BUCKETS_PER_UNIT + 2.0:
        n_buckets *= 2
    head = np.full(n_buckets, -1, dtype=np.int32)
    entry_node = np.empty(1 << 12, dtype=np.int32)
    entry_g = np.empty(1 << 12)
    entry_h = np.empty(1 << 12)
    entry_next = np.empty(1 << 12, dtype=np.int32)
    goal_row, goal_col = goal // stride, goal % stride
    h0 = _heuristic(start // stride - goal_row, start % stride - goal_col, knight)
    heap_f[0], heap_h[0], heap_node[0] = np.floor(h0 * key_scale + 0.5), h0, start
    g[start] = 0.0
    state = np.array([1, 0, np.int64(h0 * _BUCKETS_PER_UNIT), 0, 0, -1], dtype=np.int64)
    search = _AstarSearch(cells, cost, cost_weight, goal, stride, key_scale, flag, g, parent)
    moves = _AstarMoves(offsets, lengths, cross_a, cross_b, move_rows, move_cols)
    while True:
        status = _astar_run(search, moves, _OpenSet(heap_f, heap_h, heap_node, head, entry_node,
                                                    entry_g, entry_h, entry_next), state)
        if status != _GROW:
            break
        if state[0] + offsets.size > heap_f.size:
            heap_f = _grown(heap_f, state[0])
            heap_h = _grown(heap_h, state[0])
            heap_node = _grown(heap_node, state[0])
        if state[4] + offsets.size > entry_node.size:
            entry_node = _grown(entry_node, state[4])
            entry_g = _grown(entry_g, state[4])
            entry_h = _grown(entry_h, state[4])
            entry_next = _grown(entry_next, state[4])
    expansions = state[1]
    if status != _FOUND:
        return status, np.empty(0, dtype=np.int64), np.inf, expansions
    return status, _walk_back(cells, parent, goal, knight, offsets, cross_a, cross_b), g[goal], \
        expansions


@kernel
def _walk_back(cells, parent, goal, knight, offsets, cross_a, cross_b):
    """Return the flat cells from the start to ``goal`` by ``parent``, knight moves rasterised."""
    n_nodes = 1
    node = goal
    while parent[node] != -1:
        node = parent[node]
        n_nodes += 1
    # Walking back from the goal; a knight move adds at most two cells.
    chain = np.empty(3 * n_nodes, dtype=np.int64)
    chain[0] = goal
    k = 1
    node = goal
    while parent[node] != -1:
        prev = np.int64(parent[node])
        if knight:
            diff = node - prev
            for m in range(8, offsets.size):
                if offsets[m] == diff:
                    a, b = cross_a[m], cross_b[m]
                    # A straight and a diagonal step where the diagonal's other side
                    # cell is free too, else three straight steps through both.
                    if cells[node - (b - a)] != _BLOCKED:
                        chain[k] = prev + a
                        k += 1
                    elif cells[prev + (b - a)] != _BLOCKED:
                        chain[k] = prev + b
                        k += 1
                    else:
                        chain[k] = prev + b
                        chain[k + 1] = prev + a
                        k += 2
                    break
        chain[k] = prev
        k += 1
        node = prev
    return chain[:k][::-1].copy()


def _inside_and_free(blocked: NDArray[np.bool_], cell) -> bool:
    """Tell whether ``cell`` lies in the grid and is free."""
    row, col = int(cell[0]), int(cell[1])
    height, width = blocked.shape
    return 0 <= row < height and 0 <= col < width and not blocked[row, col]


def _stop_context(stop: StopSignal | None, should_stop, deadline):
    """Return ``(context manager, stop signal or None)`` for the old keyword arguments."""
    if stop is not None or (should_stop is None and deadline is None):
        return contextlib.nullcontext(), stop
    signal = StopSignal(should_stop, None if deadline is None else (lambda: deadline))
    return signal, signal


def astar(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int], *,
          connectivity: int = 8,
          stop: StopSignal | None = None,
          cell_cost: NDArray[np.floating] | None = None,
          cost_weight: float = 0.0,
          should_stop: Callable[[], bool] | None = None,
          deadline: float | None = None) -> tuple[NDArray[np.intp], float]:
    """
    Find a cheapest 8-connected (or 16-connected) path without corner cutting.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.  Not modified.
    start, goal : tuple of int
        ``(row, col)`` cells, inside the grid and free.
    connectivity : {8, 16}
        8 (the paper's moves) or 16 (knight moves too; see the module notes).
    stop : StopSignal, optional
        Its flag is read every 1024 expansions; the caller runs it (``with``).
    cell_cost : ndarray of float, shape (H, W), optional
        A cost per cell in [0, 1) (used as float32); a step of length L from
        a to b costs ``L * (1 + cost_weight * (cell_cost[a] + cell_cost[b]) / 2)``.
    cost_weight : float
        Weight of ``cell_cost`` (>= 0; 0 gives the length-only search).
    should_stop : callable, optional
        Kept for older callers: wrapped with ``deadline`` in a
        :class:`StopSignal` (watched for the length of the call) when
        ``stop`` is not given; ignored when it is.
    deadline : float, optional
        A ``time.perf_counter()`` value after which the search gives up; as
        ``should_stop``.

    Returns
    -------
    cells : ndarray of intp, shape (N, 2)
        ``(row, col)`` from start to goal, both included; 8-connected steps
        (a knight move is returned as the two or three steps through the two
        cells it crosses).
    cost : float
        Path cost over the moves searched [cells]: the length when there is
        no cost layer (for 16: knight moves at sqrt(5), so at most the
        rasterised cells' length).

    Raises
    ------
    NoPathError
        When start or goal is outside the grid or blocked, or the goal cannot
        be reached.
    PlanningCancelledError
        When the stop flag says cancelled.
    PlanningTimeoutError
        When the stop flag says out of time.
    ValueError
        For a connectivity other than 8 or 16 or a bad cost layer.

    Examples
    --------
    >>> import numpy as np
    >>> cells, length = astar(np.zeros((3, 3), bool), (0, 0), (2, 2))
    >>> round(length, 4), len(cells)
    (2.8284, 3)

    """
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f'connectivity must be 8 or 16, got {connectivity!r}')
    blocked = np.asarray(blocked, dtype=bool)
    if not (_inside_and_free(blocked, start) and _inside_and_free(blocked, goal)):
        raise NoPathError(f'start {tuple(start)} or goal {tuple(goal)} is outside the grid '
                          'or blocked')
    height, width = blocked.shape
    pad = 1 if connectivity == 8 else 2  # knight moves reach two cells out
    stride = width + 2 * pad
    padded = np.zeros((height + 2 * pad, stride), dtype=np.uint8)  # 1 free, 0 blocked
    padded[pad:pad + height, pad:pad + width] = ~blocked
    cost, weight = padded_cost_layer(cell_cost, cost_weight, blocked.shape, pad)
    offsets, lengths, cross_a, cross_b = move_table(connectivity, stride)
    moves = np.concatenate([NEIGHBOUR_OFFSETS, KNIGHT_OFFSETS])[:len(offsets)]
    s = (int(start[0]) + pad) * stride + int(start[1]) + pad
    t = (int(goal[0]) + pad) * stride + int(goal[1]) + pad
    # Rounding f to (H + W) / 2**36: far above the noise of summing a few thousand
    # steps, far below the gap between two different sums of 1 and sqrt(2).
    key_scale = 2.0 ** 36 / (height + width)
    context, signal = _stop_context(stop, should_stop, deadline)
    with context:
        if signal is not None:
            signal.poll()
        flag = signal.flag if signal is not None else np.zeros(1, dtype=np.int8)
        status, flat, total, expansions = _astar_kernel(
            padded.ravel(), cost, weight, np.int64(s), np.int64(t), np.int64(stride), key_scale,
            offsets, lengths, cross_a, cross_b, moves[:, 0].copy(), moves[:, 1].copy(), flag)
    raise_if_stopped(status, 'A*', f'{expansions} expansions')
    if status != _FOUND:
        raise NoPathError(f'no {connectivity}-connected path from {tuple(start)} to '
                          f'{tuple(goal)} ({expansions} cells searched)')
    cells = np.stack([flat // stride - pad, flat % stride - pad], axis=1).astype(np.intp)
    return cells, float(total)


@register_warm_up
def _warm_up_astar() -> None:
    """Compile the A* kernel (both move sets use one compiled version) on a 4x4 grid."""
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 1] = True
    cost = np.full((4, 4), 0.25, dtype=np.float32)
    for connectivity in CONNECTIVITIES:
        astar(blocked, (0, 0), (3, 3), connectivity=connectivity)
        astar(blocked, (0, 0), (3, 3), connectivity=connectivity, cell_cost=cost,
              cost_weight=1.0)
