"""
Line-of-sight path smoothing (the paper's strict line-of-sight step, 3.3).

From waypoint ``P_i`` the farthest later ``P_j`` with a clear line of sight
is kept, and the search continues from it.  Each kept segment passes the
chosen line-of-sight test, so with the exact test (the default) the smoothed
path touches no blocked cell; it is never longer than the path it smooths.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .line_of_sight import segments_clear, segments_clear_sampled

__all__ = ['smooth_path', 'path_is_clear']

# Look-ahead candidates tested per batch, farthest first.
_BATCH = 64
#: Longest path (points) shortcut optimally; longer ones fall back to greedy,
#: since the optimal pass tests all n (n - 1) / 2 point pairs.
OPTIMAL_MAX_POINTS = 160


def _clear_fn(mode: str, step_cells: float):
    if mode == 'exact':
        return segments_clear
    if mode == 'sampled':
        return lambda blocked, a, b: segments_clear_sampled(blocked, a, b, step_cells)
    raise ValueError(f'smoothing mode must be exact or sampled, got {mode!r}')


def smooth_path(blocked: NDArray[np.bool_], cells: ArrayLike, mode: str = 'exact',
                step_cells: float = 0.5, shortcut: str = 'greedy') -> NDArray[np.intp]:
    """
    Shortcut a cell path greedily by line of sight.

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
        ``'greedy'`` (the paper's rule): from each kept point jump to the
        farthest later point in sight.  ``'optimal'`` (ours): the shortest
        chain of mutually visible path points, by dynamic programming over all
        point pairs; for paths of more than :data:`OPTIMAL_MAX_POINTS` points
        it falls back to greedy.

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
    path = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
    if mode == 'none' or len(path) <= 2:
        return path.copy()
    clear = _clear_fn(mode, step_cells)
    # Drop exact repeats of consecutive points first.
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    path = path[keep]
    n = len(path)
    if shortcut == 'optimal' and 2 < n <= OPTIMAL_MAX_POINTS:
        return _optimal(blocked, path, clear)
    if shortcut not in ('greedy', 'optimal'):
        raise ValueError(f'shortcut must be greedy or optimal, got {shortcut!r}')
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


def _optimal(blocked: NDArray[np.bool_], path: NDArray[np.intp], clear) -> NDArray[np.intp]:
    """Return the shortest subsequence of ``path`` whose consecutive points see each other."""
    n = len(path)
    first, second = np.triu_indices(n, 1)
    visible = np.zeros((n, n), dtype=bool)
    visible[first, second] = clear(blocked, path[first], path[second])
    # Consecutive points see each other by contract; keep that even for a
    # sampled test that disagrees, so a chain always exists.
    visible[np.arange(n - 1), np.arange(1, n)] = True
    diff = path[:, None, :] - path[None, :, :]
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
    return path[np.asarray(chain[::-1])]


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
