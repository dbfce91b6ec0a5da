"""
Line-of-sight tests between cell centres, and cost integrals along segments (compiled).

Cell ``(row, col)`` is the closed unit square centred on ``(col, row)``.  The
exact test (the default) declares a segment clear only when no blocked cell
touches it: every cell the segment passes through, clips, or meets at a
single corner point counts.  The sampled test is the paper's: points every
``step`` cells along the segment, each checked in the cell containing it.
Cells outside the grid count as blocked.

:func:`segments_cost` integrates a per-cell cost along segments: the chord
length inside each cell times its cost, so cells met only at a corner add 0.

The work is done by numba kernels (:mod:`aaco_planner.core.jit`) that the
smoothing calls one segment at a time; the functions here batch them.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import kernel, register_warm_up

#: A typed False for the kernels' flag arguments: a bare False would be typed as a
#: literal and compile the callee again.
TYPED_FALSE = np.bool_(False)
#: Smallest sample spacing of the sampled test [cells]; finer ones only cost time.
MIN_SAMPLE_STEP = 0.01

__all__ = ['MIN_SAMPLE_STEP', 'NO_CLEAR_RUN', 'TYPED_FALSE', 'clear_run', 'segment_is_clear',
           'segments_clear', 'segments_clear_sampled', 'segments_cost', 'touched_cells']


# ---------------------------------------------------------------------------
# Kernels (one segment each; the smoothing kernels call them too)


@kernel
def exact_blocker(blocked, r0, c0, r1, c1):
    """
    Return ``(found, row, col)``: the first blocked (or outside) cell the segment touches.

    A cell at offset ``(k, m)`` from the start along the major and minor axes
    touches the segment with deltas ``(da, db)`` exactly when
    ``|2 (k db - m da)| <= |da| + |db|`` (the line's signed distance changes
    sign or is zero over the square's corners) and ``m`` lies within the
    segment's minor-axis range.  Walking the major axis from the start, at
    most three minor offsets per step can pass; the walk stops at the first
    blocked cell.
    """
    height, width = blocked.shape
    dr = r1 - r0
    dc = c1 - c0
    col_major = abs(dc) >= abs(dr)
    if col_major:
        da, db = dc, dr
    else:
        da, db = dr, dc
    norm = abs(da) + abs(db)
    sign_a = 1 if da >= 0 else -1
    lo = min(0, db)
    hi = max(0, db)
    for step in range(abs(da) + 1):
        k = step * sign_a
        # Nearest minor offset to the true line (floor division, as Python's).
        centre = 0 if da == 0 else (2 * k * db + da) // (2 * da)
        for m in range(max(centre - 1, lo), min(centre + 1, hi) + 1):
            if abs(2 * (k * db - m * da)) > norm:
                continue
            if col_major:
                row, col = r0 + m, c0 + k
            else:
                row, col = r0 + k, c0 + m
            if row < 0 or row >= height or col < 0 or col >= width or blocked[row, col]:
                return True, row, col
    return False, r0, c0


@kernel
def exact_clear(blocked, r0, c0, r1, c1):
    """Return True when no blocked (or outside) cell touches the segment (exact test)."""
    return not exact_blocker(blocked, r0, c0, r1, c1)[0]


@kernel
def touches(r0, c0, r1, c1, row, col, half):
    """
    Return True when the segment between two cell centres touches a square of cells.

    The square is cells ``row - half .. row + half`` by ``col - half .. col + half``,
    as one closed box.  In doubled integer coordinates: the boxes overlap and
    the line's signed distance at the box's four corners changes sign or is
    zero (for ``half = 0`` the condition of :func:`exact_blocker`).
    """
    if (row + half < min(r0, r1) or row - half > max(r0, r1)
            or col + half < min(c0, c1) or col - half > max(c0, c1)):
        return False
    dr = r1 - r0
    dc = c1 - c0
    top = 2 * (row - r0 - half) - 1
    bottom = 2 * (row - r0 + half) + 1
    left = 2 * (col - c0 - half) - 1
    right = 2 * (col - c0 + half) + 1
    s0 = left * dr - top * dc
    s1 = right * dr - top * dc
    s2 = left * dr - bottom * dc
    s3 = right * dr - bottom * dc
    return min(min(s0, s1), min(s2, s3)) <= 0 <= max(max(s0, s1), max(s2, s3))


@kernel
def blocked_square(blocked, row, col, max_half):
    """Return the largest ``half`` <= ``max_half`` whose square around a cell is all blocked."""
    height, width = blocked.shape
    half = 0
    while half < max_half:
        h = half + 1
        if row - h < 0 or row + h >= height or col - h < 0 or col + h >= width:
            return half
        for k in range(-h, h + 1):
            if not (blocked[row - h, col + k] and blocked[row + h, col + k]
                    and blocked[row + k, col - h] and blocked[row + k, col + h]):
                return half
        half = h
    return half


@kernel
def coarse_blocker(blocked, r0, c0, r1, c1, min_step_cells):
    """
    Look for a blocked (or outside) cell under sample points, coarse to fine.

    Points at ``t = 1/2``, then ``1/4, 3/4``, then the odd eighths, ... down to
    a spacing of ``min_step_cells``: a wide obstacle anywhere on a long
    segment is met after a few samples.  A sample lies on the segment, inside
    the closed square of the cell it falls in, so a hit is an exact "blocked";
    finding none proves nothing.  Returns ``(found, row, col)``.
    """
    height, width = blocked.shape
    dr = float(r1 - r0)
    dc = float(c1 - c0)
    length = np.hypot(dr, dc)
    parts = 2
    while length >= parts * min_step_cells:
        for k in range(1, parts, 2):
            t = k / parts
            row = int(math.floor(r0 + t * dr + 0.5))
            col = int(math.floor(c0 + t * dc + 0.5))
            if row < 0 or row >= height or col < 0 or col >= width or blocked[row, col]:
                return True, row, col
        parts *= 2
    return False, r0, c0


@kernel
def sampled_clear(blocked, r0, c0, r1, c1, step_cells):
    """
    Return True when none of the paper's samples lies in a blocked (or outside) cell.

    Samples ``p_k = a + (k / m) (b - a)``, ``k = 0..m``, ``m = ceil(|b - a| / step)``,
    each in the cell ``floor(p + 1/2)``; the same floating-point operations as
    the vectorised test the package used before, so the same samples.
    """
    height, width = blocked.shape
    dr = float(r1 - r0)
    dc = float(c1 - c0)
    m = max(int(math.ceil(np.hypot(dr, dc) / step_cells)), 1)
    fr0 = float(r0)
    fc0 = float(c0)
    for k in range(m + 1):
        t = k / m
        row = int(math.floor(fr0 + t * dr + 0.5))
        col = int(math.floor(fc0 + t * dc + 0.5))
        if row < 0 or row >= height or col < 0 or col >= width or blocked[row, col]:
            return False
    return True


@kernel
def _clear_run_kernel(blocked, cell_cost, out):
    # Two chamfer passes with unit steps to the 8 neighbours: the chessboard distance.
    height, width = blocked.shape
    for r in range(height):
        for c in range(width):
            if blocked[r, c] or cell_cost[r, c] > 0.0:
                out[r, c] = 0
                continue
            best = min(r + 1, c + 1, height - r, width - c, 255)
            if r > 0:
                best = min(best, out[r - 1, c] + 1)
                if c > 0:
                    best = min(best, out[r - 1, c - 1] + 1)
                if c + 1 < width:
                    best = min(best, out[r - 1, c + 1] + 1)
            if c > 0:
                best = min(best, out[r, c - 1] + 1)
            out[r, c] = min(best, 255)
    for r in range(height - 1, -1, -1):
        for c in range(width - 1, -1, -1):
            best = np.int64(out[r, c])
            if best == 0:
                continue
            if r + 1 < height:
                best = min(best, out[r + 1, c] + 1)
                if c > 0:
                    best = min(best, out[r + 1, c - 1] + 1)
                if c + 1 < width:
                    best = min(best, out[r + 1, c + 1] + 1)
            if c + 1 < width:
                best = min(best, out[r, c + 1] + 1)
            out[r, c] = min(best, 255)


def clear_run(blocked: NDArray[np.bool_], cell_cost: NDArray[np.floating]) -> NDArray[np.uint8]:
    """
    Return, per cell, a lower bound on the distance to the nearest costly cell [cells].

    A costly cell is blocked, has a cost above 0 or lies outside the grid; the
    value is the chessboard distance between cell centres (at most the
    Euclidean one), capped at 255, and 0 on costly cells.  The cost walks of
    the smoothing jump ahead with it across cost-free cells, which add
    nothing to an integral.
    """
    blocked = kernel_array(blocked, np.bool_)
    cost = kernel_array(cell_cost, np.float32)
    if cost.shape != blocked.shape:
        raise ValueError(f'cell_cost shape {cost.shape} differs from the map {blocked.shape}')
    out = np.empty(blocked.shape, dtype=np.uint8)
    _clear_run_kernel(blocked, cost, out)
    return out


#: A (1, 1) stand-in: no jumps in the cost walk.
NO_CLEAR_RUN = np.zeros((1, 1), dtype=np.uint8)
# A cell whose clear run is this long or more starts a jump.
_MIN_JUMP_RUN = 4


@kernel
def segment_cost_within(cell_cost, blocked, check_blocked, r0, c0, r1, c1, limit, run):
    """
    Return ``(integral, row, col)``: the integral of ``cell_cost`` along the segment.

    The walk stops as soon as the running sum exceeds ``limit`` and returns
    that partial sum (still above ``limit``): the smoothing only needs to
    know that a segment is too dear.  Below ``limit`` the full integral is
    returned, summed in the same order as without a limit.  With
    ``check_blocked`` a cell the segment passes through that is blocked in
    ``blocked`` (same shape) gives ``inf`` at once, and its ``row, col``:
    the segment is not clear.  Otherwise ``row, col`` are ``-1, -1``.

    The segment crosses the column boundaries ``col = c0 + s (j + 1/2)`` at
    ``t = (j + 1/2) / |dc|`` and the row boundaries likewise; between two
    consecutive crossings it lies inside one cell.  Crossings are compared in
    integers, so a pass through a corner advances both axes at once and the
    two diagonal neighbours it meets add nothing.  Cells outside the grid cost
    ``inf``.

    ``run`` (:func:`clear_run` of the same ``blocked`` and ``cell_cost``, or
    the 1 x 1 :data:`NO_CLEAR_RUN`) lets the walk jump: every cell the
    segment meets within ``run - 1.5`` of where it entered a cell whose run
    is ``run`` is free and costs 0, so the walk resumes in the cell beyond.
    The skipped cells would add exactly 0: the integral is the same.
    """
    height, width = cell_cost.shape
    jumps = run.shape[0] == height and run.shape[1] == width
    dr = r1 - r0
    dc = c1 - c0
    nr = abs(dr)
    nc = abs(dc)
    sr = 1 if dr >= 0 else -1
    sc = 1 if dc >= 0 else -1
    length = np.hypot(float(dr), float(dc))
    total = 0.0
    i = 0          # row boundaries crossed
    j = 0          # column boundaries crossed
    t_prev = 0.0
    while True:
        # Next crossing: row at (2i + 1) / (2 nr), column at (2j + 1) / (2 nc).
        row_next = i < nr
        col_next = j < nc
        if row_next and col_next:
            lhs = (2 * i + 1) * nc
            rhs = (2 * j + 1) * nr
            take_row = lhs <= rhs
            take_col = rhs <= lhs
        else:
            take_row = row_next
            take_col = col_next
        if take_row:
            t_next = (2 * i + 1) / (2.0 * nr)
        elif take_col:
            t_next = (2 * j + 1) / (2.0 * nc)
        else:
            t_next = 1.0
        row = r0 + sr * i
        col = c0 + sc * j
        if row < 0 or row >= height or col < 0 or col >= width:
            return np.inf, -1, -1
        if check_blocked and blocked[row, col]:
            return np.inf, row, col
        if jumps and run[row, col] >= _MIN_JUMP_RUN:
            # From p(t_prev) inside this cell, the points within run - 1.5 lie within
            # run - 0.8 of its centre, and the cells they meet within run - 0.1: free, 0.
            t_jump = t_prev + (run[row, col] - 1.5) / length
            if t_jump >= 1.0:
                return total, -1, -1
            # Crossings at or before t_jump are behind: (2 i + 1) / (2 nr) <= t_jump.
            i = min(nr, np.int64(np.floor(nr * t_jump + 0.5)))
            j = min(nc, np.int64(np.floor(nc * t_jump + 0.5)))
            t_prev = t_jump
            continue
        total += cell_cost[row, col] * ((t_next - t_prev) * length)
        if not (take_row or take_col) or total > limit:
            return total, -1, -1
        t_prev = t_next
        if take_row:
            i += 1
        if take_col:
            j += 1


@kernel
def _batch_exact(blocked, starts, ends, out):
    for k in range(starts.shape[0]):
        out[k] = exact_clear(blocked, starts[k, 0], starts[k, 1], ends[k, 0], ends[k, 1])


@kernel
def _batch_sampled(blocked, starts, ends, step_cells, out):
    for k in range(starts.shape[0]):
        out[k] = sampled_clear(blocked, starts[k, 0], starts[k, 1], ends[k, 0], ends[k, 1],
                               step_cells)


@kernel
def _batch_cost(cell_cost, starts, ends, out):
    # The types of the smoothing's calls (a bool map, a typed bool): one compiled walk.
    unused = np.zeros((1, 1), dtype=np.bool_)
    no_run = np.zeros((1, 1), dtype=np.uint8)
    for k in range(starts.shape[0]):
        out[k] = segment_cost_within(cell_cost, unused, TYPED_FALSE, starts[k, 0], starts[k, 1],
                                     ends[k, 0], ends[k, 1], np.inf, no_run)[0]


@kernel
def _touched_kernel(r0, c0, r1, c1, out):
    """Write the cells the segment touches to ``out`` (rows of (row, col)); return how many."""
    dr = r1 - r0
    dc = c1 - c0
    col_major = abs(dc) >= abs(dr)
    if col_major:
        da, db = dc, dr
    else:
        da, db = dr, dc
    norm = abs(da) + abs(db)
    sign_a = 1 if da >= 0 else -1
    lo = min(0, db)
    hi = max(0, db)
    count = 0
    for step in range(abs(da) + 1):
        k = step * sign_a
        centre = 0 if da == 0 else (2 * k * db + da) // (2 * da)
        for m in range(max(centre - 1, lo), min(centre + 1, hi) + 1):
            if abs(2 * (k * db - m * da)) > norm:
                continue
            if col_major:
                out[count, 0], out[count, 1] = r0 + m, c0 + k
            else:
                out[count, 0], out[count, 1] = r0 + k, c0 + m
            count += 1
    return count


# ---------------------------------------------------------------------------
# Inputs the kernels can take without recompiling


# Kernels are compiled for writable C-contiguous arrays; a read-only grid (GridMap's)
# would make numba compile another specialisation, so it is copied once and the
# copy reused while the original lives.  Only arrays owning their read-only data
# are taken as immutable: a read-only view may see its base change.
_DERIVED: dict[tuple[int, str], tuple[weakref.ref, object]] = {}
_DERIVED_MAX = 16


def derived_of_immutable(arr: np.ndarray, tag: str, make):
    """
    Return ``make()``, kept while ``arr`` lives when ``arr`` is immutable.

    ``arr`` counts as immutable when it is read-only and owns its data (a
    GridMap's layers); then the value made once is returned for the same
    ``tag`` until ``arr`` is collected.  Otherwise ``make()`` runs each time.
    """
    if arr.flags.writeable or not arr.flags.owndata or arr.size <= 4096:
        return make()
    key = (id(arr), tag)
    held = _DERIVED.get(key)
    if held is not None and held[0]() is arr:
        return held[1]
    value = make()
    try:
        ref = weakref.ref(arr, lambda _ref, key=key: _DERIVED.pop(key, None))
    except TypeError:
        return value
    if len(_DERIVED) >= _DERIVED_MAX:
        _DERIVED.pop(next(iter(_DERIVED)))
    _DERIVED[key] = (ref, value)
    return value


def kernel_array(array: ArrayLike, dtype) -> np.ndarray:
    """Return ``array`` as a writable C-contiguous ``dtype`` array, copying only when needed."""
    arr = np.asarray(array)
    if arr.dtype == dtype and arr.flags.c_contiguous and arr.flags.writeable:
        return arr
    if arr.dtype == dtype and arr.flags.c_contiguous and arr.ndim == 2:
        return derived_of_immutable(
            arr, 'kernel copy', lambda: np.array(arr, dtype=dtype, order='C', copy=True))
    return np.array(arr, dtype=dtype, order='C', copy=True)


def _as_pairs(points: ArrayLike) -> NDArray[np.int64]:
    pts = np.asarray(points)
    if pts.ndim == 1:
        pts = pts.reshape(1, 2)
    return kernel_array(pts.astype(np.int64, copy=False).reshape(-1, 2), np.int64)


def _check_pairs(starts: NDArray[np.int64], ends: NDArray[np.int64]) -> None:
    if starts.shape != ends.shape:
        raise ValueError(f'starts and ends differ in shape: {starts.shape} vs {ends.shape}')


# ---------------------------------------------------------------------------
# Public API


def touched_cells(a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
    """
    Return the ``(row, col)`` cells the segment between two cell centres touches.

    Sorted by row, then column, without repeats.

    Examples
    --------
    >>> touched_cells((0, 0), (1, 1)).tolist()   # a diagonal meets 4 cells
    [[0, 0], [0, 1], [1, 0], [1, 1]]

    """
    (r0, c0), (r1, c1) = _as_pairs(a)[0], _as_pairs(b)[0]
    steps = max(abs(int(r1 - r0)), abs(int(c1 - c0)))
    out = np.empty((3 * (steps + 1), 2), dtype=np.int64)
    count = _touched_kernel(int(r0), int(c0), int(r1), int(c1), out)
    return np.unique(out[:count], axis=0)


def segments_clear(blocked: NDArray[np.bool_], starts: ArrayLike,
                   ends: ArrayLike) -> NDArray[np.bool_]:
    """
    Test many segments between cell centres with the exact test.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.
    starts, ends : array_like of int, shape (K, 2)
        ``(row, col)`` endpoints; cells outside the grid count as blocked.

    Returns
    -------
    ndarray of bool, shape (K,)
        True where no blocked cell touches the segment.

    """
    starts = _as_pairs(starts)
    ends = _as_pairs(ends)
    _check_pairs(starts, ends)
    out = np.zeros(len(starts), dtype=bool)
    if len(starts):
        _batch_exact(kernel_array(blocked, np.bool_), starts, ends, out)
    return out


def segment_is_clear(blocked: NDArray[np.bool_], a: ArrayLike, b: ArrayLike) -> bool:
    """Return True when no blocked cell touches the segment ``a``-``b`` (exact test)."""
    return bool(segments_clear(blocked, a, b)[0])


def check_sample_step(step_cells: float) -> float:
    """Return ``step_cells`` as a float; raise ValueError unless finite and >= the minimum."""
    step = float(step_cells)
    if not math.isfinite(step) or step < MIN_SAMPLE_STEP:
        raise ValueError(f'step_cells must be finite and >= {MIN_SAMPLE_STEP}, got {step_cells}')
    return step


def segments_clear_sampled(blocked: NDArray[np.bool_], starts: ArrayLike, ends: ArrayLike,
                           step_cells: float = 0.5) -> NDArray[np.bool_]:
    """
    Test segments with the paper's sampled test.

    Points ``p_k = a + (k / m) (b - a)``, ``k = 0..m``, ``m = ceil(|b - a| / step)``
    are each looked up in the cell containing them.  Such a test can step over
    a cell the segment only clips; :func:`segments_clear` cannot.
    """
    step = check_sample_step(step_cells)
    starts = _as_pairs(starts)
    ends = _as_pairs(ends)
    _check_pairs(starts, ends)
    out = np.zeros(len(starts), dtype=bool)
    if len(starts):
        _batch_sampled(kernel_array(blocked, np.bool_), starts, ends, step, out)
    return out


def segments_cost(cell_cost: NDArray[np.floating], starts: ArrayLike,
                  ends: ArrayLike) -> NDArray[np.float64]:
    """
    Integrate a per-cell cost along segments between cell centres.

    Parameters
    ----------
    cell_cost : ndarray of float, shape (H, W)
        Cost per cell (the cost layer: float32 in [0, 1)); taken as float32.
    starts, ends : array_like of int, shape (K, 2)
        ``(row, col)`` endpoints.

    Returns
    -------
    ndarray of float64, shape (K,)
        For each segment, the sum over the cells it passes through of the
        chord length inside the cell [cells] times the cell's cost; cells met
        only at a corner add 0.  ``inf`` when the segment leaves the grid.
        With a cost of 1 everywhere this is the segment's length.

    Examples
    --------
    >>> import numpy as np
    >>> cost = np.zeros((1, 3), np.float32); cost[0, 1] = 0.5
    >>> segments_cost(cost, [(0, 0)], [(0, 2)]).tolist()   # 1 cell of cost 0.5 crossed
    [0.5]

    """
    starts = _as_pairs(starts)
    ends = _as_pairs(ends)
    _check_pairs(starts, ends)
    out = np.zeros(len(starts), dtype=np.float64)
    if len(starts):
        _batch_cost(kernel_array(cell_cost, np.float32), starts, ends, out)
    return out


@register_warm_up
def _warm_up() -> None:
    # What plans use.  segments_clear_sampled and touched_cells (API and tests only)
    # compile on first use: warming them would add about a second to every cold start.
    blocked = np.zeros((3, 3), dtype=bool)
    cost = np.zeros((3, 3), dtype=np.float32)
    pairs = np.array([[0, 0], [2, 1]], dtype=np.int64)
    segments_clear(blocked, pairs[:1], pairs[1:])
    segments_cost(cost, pairs[:1], pairs[1:])
