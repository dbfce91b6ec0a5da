"""
Line-of-sight tests between cell centres.

Cell ``(row, col)`` is the closed unit square centred on ``(col, row)``.  The
exact test (the default) declares a segment clear only when no blocked cell
touches it: every cell the segment passes through, clips, or meets at a
single corner point counts.  The sampled test is the paper's: points every
``step`` cells along the segment, each checked in the cell containing it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Smallest sample spacing of the sampled test [cells]; finer ones only cost memory.
MIN_SAMPLE_STEP = 0.01

__all__ = ['MIN_SAMPLE_STEP', 'segment_is_clear', 'segments_clear', 'segments_clear_sampled',
           'touched_cells']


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
