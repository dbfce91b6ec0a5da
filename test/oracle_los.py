"""
Oracles: the pure-numpy line-of-sight tests and smoothing of aaco_planner before numba.

These are the implementations the package used up to commit b3df6a1, kept
here unchanged (names and all) so that the compiled kernels of
``aaco_planner.core.line_of_sight`` and ``aaco_planner.core.smoothing`` can
be checked against them.  They are test code: nothing in the package imports
them.

Line of sight: cell ``(row, col)`` is the closed unit square centred on
``(col, row)``.  The exact test declares a segment clear only when no blocked
cell touches it: every cell the segment passes through, clips, or meets at a
single corner point counts.  The sampled test is the paper's: points every
``step`` cells along the segment, each checked in the cell containing it.

Smoothing: ``shortcut='greedy'`` keeps from each kept point the farthest
later point in sight (the paper's rule); ``shortcut='optimal'`` the shortest
chain of mutually visible points, for paths of up to ``MATRIX_MAX_POINTS``
points (longer ones fall back to greedy; the compiled smoothing has no such
limit).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Smallest sample spacing of the sampled test [cells]; finer ones only cost memory.
MIN_SAMPLE_STEP = 0.01


def _as_pairs(points: ArrayLike) -> NDArray[np.int64]:
    pts = np.asarray(points)
    if pts.ndim == 1:
        pts = pts.reshape(1, 2)
    return pts.astype(np.int64, copy=False).reshape(-1, 2)


def _touched(starts: NDArray[np.int64], ends: NDArray[np.int64]):
    """
    Return ``(segment_index, row, col)`` of every cell touched by each segment.

    A cell at centre ``(c, r)`` touches the segment from ``(c0, r0)`` to
    ``(c1, r1)`` exactly when the bounding boxes overlap and the line's signed
    distance at the four corners changes sign or is zero, which reduces to
    ``|2 ((c - c0) dr - (r - r0) dc)| <= |dr| + |dc|`` in integers.  Walking
    the major axis, at most three minor-axis cells per step can pass.
    """
    r0, c0 = starts[:, 0], starts[:, 1]
    dr = ends[:, 0] - r0
    dc = ends[:, 1] - c0
    col_major = np.abs(dc) >= np.abs(dr)
    # Major axis a, minor axis b, in each segment's own orientation.
    a0 = np.where(col_major, c0, r0)
    b0 = np.where(col_major, r0, c0)
    da = np.where(col_major, dc, dr)
    db = np.where(col_major, dr, dc)
    steps = np.abs(da)
    counts = steps + 1
    seg = np.repeat(np.arange(len(starts)), counts)
    offsets = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    sign_a = np.where(da[seg] >= 0, 1, -1)
    k = offsets * sign_a                       # a - a0 for this major step
    da_s, db_s = da[seg], db[seg]
    safe_da = np.where(da_s == 0, 1, da_s)
    # Nearest minor offset to the true line, then its two neighbours.
    centre = np.floor_divide(2 * k * db_s + safe_da, 2 * safe_da)
    centre = np.where(da_s == 0, 0, centre)
    seg3 = np.repeat(seg, 3)
    k3 = np.repeat(k, 3)
    m3 = np.repeat(centre, 3) + np.tile(np.array([-1, 0, 1]), len(seg))
    da3, db3 = da[seg3], db[seg3]
    ok = np.abs(2 * (k3 * db3 - m3 * da3)) <= np.abs(da3) + np.abs(db3)
    # Stay inside each segment's bounding box on the minor axis.
    lo = np.minimum(0, db3)
    hi = np.maximum(0, db3)
    ok &= (m3 >= lo) & (m3 <= hi)
    seg3, k3, m3 = seg3[ok], k3[ok], m3[ok]
    cm = col_major[seg3]
    a = a0[seg3] + k3
    b = b0[seg3] + m3
    rows = np.where(cm, b, a)
    cols = np.where(cm, a, b)
    return seg3, rows, cols


def touched_cells(a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
    """
    Return the ``(row, col)`` cells the segment between two cell centres touches.

    Examples
    --------
    >>> touched_cells((0, 0), (1, 1)).tolist()   # a diagonal meets 4 cells
    [[0, 0], [0, 1], [1, 0], [1, 1]]

    """
    _, rows, cols = _touched(_as_pairs(a), _as_pairs(b))
    cells = np.unique(np.stack([rows, cols], axis=1), axis=0)
    return cells


def segments_clear(blocked: NDArray[np.bool_], starts: ArrayLike,
                   ends: ArrayLike) -> NDArray[np.bool_]:
    """
    Test many segments between cell centres with the exact test.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.
    starts, ends : array_like of int, shape (K, 2)
        ``(row, col)`` endpoints, inside the grid.

    Returns
    -------
    ndarray of bool, shape (K,)
        True where no blocked cell touches the segment.

    """
    starts = _as_pairs(starts)
    ends = _as_pairs(ends)
    if len(starts) == 0:
        return np.zeros(0, dtype=bool)
    height, width = blocked.shape
    seg, rows, cols = _touched(starts, ends)
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    hit = np.ones(len(seg), dtype=bool)
    hit[inside] = blocked[rows[inside], cols[inside]]
    hits_per_segment = np.bincount(seg[hit], minlength=len(starts))
    return hits_per_segment == 0


def segment_is_clear(blocked: NDArray[np.bool_], a: ArrayLike, b: ArrayLike) -> bool:
    """Return True when no blocked cell touches the segment ``a``-``b`` (exact test)."""
    return bool(segments_clear(blocked, a, b)[0])


def segments_clear_sampled(blocked: NDArray[np.bool_], starts: ArrayLike, ends: ArrayLike,
                           step_cells: float = 0.5) -> NDArray[np.bool_]:
    """
    Test segments with the paper's sampled test.

    Points ``p_k = a + (k / m) (b - a)``, ``k = 0..m``, ``m = ceil(|b - a| / step)``
    are each looked up in the cell containing them.  Such a test can step over
    a cell the segment only clips; :func:`segments_clear` cannot.
    """
    if not math.isfinite(step_cells) or step_cells < MIN_SAMPLE_STEP:
        raise ValueError(f'step_cells must be finite and >= {MIN_SAMPLE_STEP}, got {step_cells}')
    starts = _as_pairs(starts).astype(np.float64)
    ends = _as_pairs(ends).astype(np.float64)
    if len(starts) == 0:
        return np.zeros(0, dtype=bool)
    height, width = blocked.shape
    delta = ends - starts
    lengths = np.hypot(delta[:, 0], delta[:, 1])
    m = np.maximum(np.ceil(lengths / step_cells).astype(np.int64), 1)
    counts = m + 1
    first = np.cumsum(counts) - counts
    seg = np.repeat(np.arange(len(starts)), counts)
    t = (np.arange(int(counts.sum())) - first[seg]) / m[seg]
    # Per coordinate, in the same operations as a + t (b - a): the same samples.
    rows = np.floor(starts[seg, 0] + t * delta[seg, 0] + 0.5).astype(np.int64)
    cols = np.floor(starts[seg, 1] + t * delta[seg, 1] + 0.5).astype(np.int64)
    corners_inside = ((starts >= 0) & (ends >= 0)).all() \
        and max(starts[:, 0].max(), ends[:, 0].max()) < height \
        and max(starts[:, 1].max(), ends[:, 1].max()) < width
    if corners_inside and blocked.flags.c_contiguous:
        # The grid is convex, so every sample lies inside too; a flat view, no copy.
        hit = blocked.reshape(-1)[rows * width + cols]
    elif corners_inside:
        hit = blocked[rows, cols]
    else:
        inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        hit = np.ones(len(seg), dtype=bool)
        hit[inside] = blocked[rows[inside], cols[inside]]
    return ~np.logical_or.reduceat(hit, first)


#: ``'optimal'`` shortcutting tests all point pairs of paths up to this many
#: points; longer paths fall back to greedy.
MATRIX_MAX_POINTS = 160
# Look-ahead candidates tested per batch, farthest first, on long paths.
_BATCH = 64
# Sample spacings [cells] of the cheap rejection passes before the exact test.
_PREFILTER_STEPS = (8.0, 1.0)


def _exact_prefiltered(blocked: NDArray[np.bool_], starts: NDArray[np.intp],
                       ends: NDArray[np.intp]) -> NDArray[np.bool_]:
    """
    Run the exact test, rejecting most blocked segments first with cheap samples.

    A sample point that falls in a blocked cell lies in that cell's closed
    square, so the segment touches it: a sampled "blocked" is always an exact
    "blocked".  Only the segments the samples pass get the exact test, which
    decides alone.
    """
    starts = np.asarray(starts)
    ends = np.asarray(ends)
    ok = np.ones(len(starts), dtype=bool)
    survivors = np.arange(len(starts))
    # Sparse samples first (inflated obstacles are thick), then one per cell.
    for step in _PREFILTER_STEPS:
        if not len(survivors):
            return ok
        ok[survivors] = segments_clear_sampled(blocked, starts[survivors], ends[survivors], step)
        survivors = np.flatnonzero(ok)
    if len(survivors):
        ok[survivors] = segments_clear(blocked, starts[survivors], ends[survivors])
    return ok


def _clear_distinct(clear, blocked: NDArray[np.bool_], starts: NDArray[np.intp],
                    ends: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Run ``clear`` once per distinct segment: paths smoothed together share many."""
    if len(starts) < 64 or blocked.size >= 2**31:  # small, or keys could pass 2**62
        return clear(blocked, starts, ends)
    width = blocked.shape[1]
    keys = (starts[:, 0] * width + starts[:, 1]) * blocked.size + ends[:, 0] * width + ends[:, 1]
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return clear(blocked, starts[first], ends[first])[inverse.reshape(-1)]


def _clear_fn(mode: str, step_cells: float):
    if mode == 'exact':
        return _exact_prefiltered
    if mode == 'sampled':
        return lambda blocked, a, b: segments_clear_sampled(blocked, a, b, step_cells)
    raise ValueError(f'smoothing mode must be exact, sampled or none, got {mode!r}')


def _dedupe(cells: ArrayLike) -> NDArray[np.intp]:
    path = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep]


def smooth_path(blocked: NDArray[np.bool_], cells: ArrayLike, mode: str = 'exact',
                step_cells: float = 0.5, shortcut: str = 'greedy') -> NDArray[np.intp]:
    """
    Shortcut a cell path by line of sight.

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        True where blocked.
    cells : array_like of int, shape (N, 2)
        ``(row, col)`` path whose consecutive points see each other.
    mode : {'exact', 'sampled', 'none'}
        Line-of-sight test; ``'none'`` returns the path unchanged.
    step_cells : float
        Sample spacing of the sampled test [cells].
    shortcut : {'greedy', 'optimal'}
        ``'greedy'``: from each kept point jump to the farthest later point
        in sight.  ``'optimal'``: the shortest chain of mutually visible path
        points (dynamic programming over all point pairs); for paths of more
        than :data:`MATRIX_MAX_POINTS` points it falls back to greedy.

    Returns
    -------
    ndarray of intp, shape (K, 2)
        A subsequence of ``cells`` with the same first and last point.

    Examples
    --------
    >>> import numpy as np
    >>> smooth_path(np.zeros((3, 3), bool), [(0, 0), (0, 1), (1, 2), (2, 2)]).tolist()
    [[0, 0], [2, 2]]

    """
    return smooth_paths(blocked, [cells], mode, step_cells, shortcut)[0]


def smooth_paths(blocked: NDArray[np.bool_], paths: Sequence[ArrayLike], mode: str = 'exact',
                 step_cells: float = 0.5, shortcut: str = 'greedy') -> list[NDArray[np.intp]]:
    """
    Smooth several paths; see :func:`smooth_path`.

    Greedy tests, per kept point, all later points in one batched call
    (farthest first, in chunks on long paths).  Optimal tests all point pairs
    of every short path in one batched call.
    """
    if shortcut not in ('greedy', 'optimal'):
        raise ValueError(f'shortcut must be greedy or optimal, got {shortcut!r}')
    if mode == 'none':
        return [np.asarray(p, dtype=np.intp).reshape(-1, 2).copy() for p in paths]
    clear = _clear_fn(mode, step_cells)
    paths = [_dedupe(p) for p in paths]
    out: list[NDArray[np.intp] | None] = [None] * len(paths)
    short = [k for k, p in enumerate(paths) if 2 < len(p) <= MATRIX_MAX_POINTS]
    if short and shortcut == 'optimal':
        pairs = [np.triu_indices(len(paths[k]), 1) for k in short]
        starts = np.concatenate([paths[k][i] for k, (i, _) in zip(short, pairs)])
        ends = np.concatenate([paths[k][j] for k, (_, j) in zip(short, pairs)])
        verdict = _clear_distinct(clear, blocked, starts, ends)
        offset = 0
        for k, (i, j) in zip(short, pairs):
            n = len(paths[k])
            visible = np.zeros((n, n), dtype=bool)
            visible[i, j] = verdict[offset:offset + len(i)]
            offset += len(i)
            # Consecutive points see each other by contract; keeping that even
            # where a sampled test disagrees means a chain always exists.
            visible[np.arange(n - 1), np.arange(1, n)] = True
            out[k] = paths[k][_optimal_chain(visible, paths[k])]
    if shortcut == 'greedy' and short:
        for k, chain in zip(short, _greedy_lockstep(blocked, [paths[k] for k in short], clear)):
            out[k] = chain
    for k, path in enumerate(paths):
        if out[k] is None:
            out[k] = path.copy() if len(path) <= 2 else _greedy_batched(blocked, path, clear)
    return out


def _greedy_lockstep(blocked: NDArray[np.bool_], paths: list[NDArray[np.intp]],
                     clear) -> list[NDArray[np.intp]]:
    """
    Greedy shortcuts of short paths, one batched test per round for all of them.

    Each round tests, for every unfinished path, its current anchor against
    all its later points, and moves the anchor to the farthest one in sight.
    """
    lengths = np.array([len(p) for p in paths], dtype=np.intp)
    padded = np.zeros((len(paths), int(lengths.max()), 2), dtype=np.intp)
    for k, path in enumerate(paths):
        padded[k, :len(path)] = path
    kept = np.zeros(padded.shape[:2], dtype=bool)
    kept[:, 0] = True
    anchors = np.zeros(len(paths), dtype=np.intp)
    active = np.arange(len(paths))
    while len(active):
        first = anchors[active] + 1
        counts = lengths[active] - first  # >= 1: an active anchor is not the last point
        group_start = np.cumsum(counts) - counts
        rows = np.repeat(active, counts)
        js = np.repeat(first - group_start, counts) + np.arange(int(counts.sum()))
        verdict = _clear_distinct(clear, blocked, padded[rows, anchors[rows]], padded[rows, js])
        # The next point is in sight by contract, even where a sampled test disagrees.
        farthest = np.maximum.reduceat(np.where(verdict, js, -1), group_start)
        nxt = np.maximum(farthest, first)
        kept[active, nxt] = True
        anchors[active] = nxt
        active = active[nxt < lengths[active] - 1]
    return [path[kept[k, :len(path)]] for k, path in enumerate(paths)]


def _optimal_chain(visible: NDArray[np.bool_], path: NDArray[np.intp]) -> NDArray[np.intp]:
    n = len(path)
    diff = (path[:, None, :] - path[None, :, :]).astype(np.float64)
    dist = np.where(visible, np.hypot(diff[..., 0], diff[..., 1]), np.inf)
    best = np.full(n, np.inf)
    best[0] = 0.0
    parent = np.zeros(n, dtype=np.intp)
    for j in range(1, n):
        totals = best[:j] + dist[:j, j]
        i = int(np.argmin(totals))
        best[j], parent[j] = totals[i], i
    chain = [n - 1]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    return np.asarray(chain[::-1], dtype=np.intp)


def _greedy_batched(blocked: NDArray[np.bool_], path: NDArray[np.intp],
                    clear) -> NDArray[np.intp]:
    n = len(path)
    kept = [0]
    i = 0
    while i < n - 1:
        nxt = i + 1
        hi = n
        while hi > i + 1:
            lo = max(i + 1, hi - _BATCH)
            js = np.arange(lo, hi)
            ok = clear(blocked, np.broadcast_to(path[i], (len(js), 2)), path[js])
            if ok.any():
                nxt = int(js[np.flatnonzero(ok)[-1]])
                break
            hi = lo
        kept.append(nxt)
        i = nxt
    return path[np.asarray(kept)]


def path_is_clear(blocked: NDArray[np.bool_], waypoints: ArrayLike) -> bool:
    """Return True when every segment of the waypoint polyline passes the exact test."""
    pts = np.asarray(waypoints, dtype=np.intp).reshape(-1, 2)
    if len(pts) == 0:
        return False
    height, width = blocked.shape
    if np.any((pts < 0) | (pts >= (height, width))):
        return False
    if len(pts) == 1:
        return not bool(blocked[pts[0, 0], pts[0, 1]])
    return bool(segments_clear(blocked, pts[:-1], pts[1:]).all())
