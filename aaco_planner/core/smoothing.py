"""
Line-of-sight path smoothing (the paper's strict line-of-sight step, 3.3).

From waypoint ``P_i`` the farthest later ``P_j`` with a clear line of sight
is kept, and the search continues from it (``shortcut='greedy'``, the
paper's rule).  ``shortcut='optimal'`` (ours) keeps instead the shortest
chain of mutually visible path points.  Each kept segment passes the chosen
line-of-sight test, so with the exact test (the default) the smoothed path
touches no blocked cell; it is never longer than the path it smooths.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .line_of_sight import segments_clear, segments_clear_sampled

__all__ = ['smooth_path', 'smooth_paths', 'path_is_clear', 'MATRIX_MAX_POINTS']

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
