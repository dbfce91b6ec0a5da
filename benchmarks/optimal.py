"""
Lower limits for path length on a grid: written here, numpy and stdlib only.

Geometry: cell ``(r, c)`` is the closed unit square centred on the point
``(r, c)``; a path runs between cell centres.  All tests are exact: points are
kept in *doubled* integer coordinates (a centre ``(r, c)`` is ``(2r, 2c)``, a
cell corner ``(r + 1/2, c + 1/2)`` is ``(2r + 1, 2c + 1)``), so no floating
point enters any decision.

Three limits:

``octile_length``
    8-connected shortest path, no corner cutting (the Moving AI optimum).
``cell_centre_optimum``
    Shortest path whose vertices are free cell centres and whose segments pass
    the *strict* test: every cell the closed segment touches is free, a touched
    corner counting as touched.  The best any planner that returns cell-centre
    waypoints checked by that test can do.
``any_angle_optimum``
    The exact Euclidean shortest path among the obstacles (the infimum over
    all collision-free curves): a visibility graph over the convex obstacle
    corners plus start and goal, where a segment may graze an obstacle edge or
    touch a corner, but may not enter an obstacle's interior nor slip through
    the zero-width gap where two blocked cells meet only at a corner.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['octile_length', 'strict_touch_offsets', 'strict_clear', 'CellCentreGraph',
           'cell_centre_optimum',
           'convex_corners', 'pinch_corners', 'any_angle_clear', 'any_angle_optimum',
           'any_angle_path']

_SQRT2 = math.sqrt(2.0)


# ---------------------------------------------------------------------------
# 8-connected optimum


def octile_length(blocked: NDArray[np.bool_], start: tuple[int, int],
                  goal: tuple[int, int]) -> float:
    """
    Return the 8-connected shortest length (no corner cutting), inf when unreachable.

    Plain Dijkstra with ``heapq``; used as an oracle and as an upper bound.
    """
    blocked = np.asarray(blocked, dtype=bool)
    height, width = blocked.shape
    free = ~blocked
    dist = np.full(blocked.shape, np.inf)
    if not (free[start] and free[goal]):
        return math.inf
    dist[start] = 0.0
    heap = [(0.0, 0, start)]
    counter = 1
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
             (-1, -1, _SQRT2), (-1, 1, _SQRT2), (1, -1, _SQRT2), (1, 1, _SQRT2)]
    while heap:
        d, _, (r, c) = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        if (r, c) == tuple(goal):
            return d
        for dr, dc, cost in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < height and 0 <= nc < width) or not free[nr, nc]:
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            nd = d + cost
            if nd < dist[nr, nc]:
                dist[nr, nc] = nd
                heapq.heappush(heap, (nd, counter, (nr, nc)))
                counter += 1
    return math.inf


# ---------------------------------------------------------------------------
# Strict (closed, corner counts) test between cell centres


def strict_touch_offsets(dr: int, dc: int) -> NDArray[np.int64]:
    """
    Return the ``(K, 2)`` cell offsets a segment from ``(0, 0)`` to ``(dr, dc)`` touches.

    Notes
    -----
    Every touched cell lies in the bounding box of the two centres.  The
    closed square of cell ``(r, c)`` meets the segment iff its four corners are
    not strictly on one side of the segment's line, i.e.
    ``|2 (dr c - dc r)| <= |dr| + |dc|`` (equality: a corner on the line,
    which counts as touching).

    """
    rows = np.arange(min(0, dr), max(0, dr) + 1)
    cols = np.arange(min(0, dc), max(0, dc) + 1)
    rr, cc = np.meshgrid(rows, cols, indexing='ij')
    touched = np.abs(2 * (dr * cc - dc * rr)) <= abs(dr) + abs(dc)
    return np.stack([rr[touched], cc[touched]], axis=1).astype(np.int64)


def strict_clear(blocked: NDArray[np.bool_], starts: NDArray[np.integer],
                 ends: NDArray[np.integer]) -> NDArray[np.bool_]:
    """
    Test segments between cell centres with the strict test (our own implementation).

    Vectorised over the bounding-box cells of each segment; used to
    cross-check :func:`aaco_planner.core.line_of_sight.segments_clear`.
    """
    blocked = np.asarray(blocked, dtype=bool)
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, 2)
    ends = np.asarray(ends, dtype=np.int64).reshape(-1, 2)
    out = np.ones(len(starts), dtype=bool)
    for i, (a, b) in enumerate(zip(starts, ends)):
        offs = strict_touch_offsets(int(b[0] - a[0]), int(b[1] - a[1]))
        cells = offs + a
        out[i] = not blocked[cells[:, 0], cells[:, 1]].any()
    return out


def _visibility_strict(blocked: NDArray[np.bool_]):
    """Return ``(nodes (N, 2), weights (N, N))`` of the strict centre visibility graph."""
    height, width = blocked.shape
    free = ~blocked
    nodes = np.argwhere(free)
    index = -np.ones(blocked.shape, dtype=np.int64)
    index[free] = np.arange(len(nodes))
    n = len(nodes)
    weights = np.full((n, n), np.inf)
    flat_free = free.ravel()
    rows = nodes[:, 0]
    cols = nodes[:, 1]
    for dr in range(0, height):
        for dc in range(-(width - 1), width):
            if dr == 0 and dc <= 0:
                continue
            ok = (rows + dr < height) & (cols + dc >= 0) & (cols + dc < width)
            if not ok.any():
                continue
            src = np.flatnonzero(ok)
            tgt_flat = (rows[src] + dr) * width + cols[src] + dc
            src = src[flat_free[tgt_flat]]
            if len(src) == 0:
                continue
            offs = strict_touch_offsets(dr, dc)
            flat_offs = offs[:, 0] * width + offs[:, 1]
            base = rows[src] * width + cols[src]
            clear = flat_free[base[:, None] + flat_offs[None, :]].all(axis=1)
            src = src[clear]
            if len(src) == 0:
                continue
            tgt = index[rows[src] + dr, cols[src] + dc]
            w = math.hypot(dr, dc)
            weights[src, tgt] = w
            weights[tgt, src] = w
    return nodes, index, weights


def _dense_dijkstra(weights: NDArray[np.float64], source: int, target: int) -> float:
    n = len(weights)
    dist = np.full(n, np.inf)
    dist[source] = 0.0
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        masked = np.where(done, np.inf, dist)
        u = int(np.argmin(masked))
        if not math.isfinite(masked[u]):
            break
        if u == target:
            return float(dist[u])
        done[u] = True
        np.minimum(dist, dist[u] + weights[u], out=dist)
    return float(dist[target])


class CellCentreGraph:
    """
    The strict visibility graph of one map's free cell centres, for many queries.

    Built once per map (every pair of free centres, translation-invariant
    touch patterns); memory is ``O(N^2)`` for N free cells, so it is meant for
    maps up to a few thousand free cells.
    """

    def __init__(self, blocked: NDArray[np.bool_]) -> None:
        self.blocked = np.asarray(blocked, dtype=bool)
        self.nodes, self.index, self.weights = _visibility_strict(self.blocked)

    def length(self, start: tuple[int, int], goal: tuple[int, int]) -> float:
        """Return the optimum between two cells [cells]; inf when blocked or unreachable."""
        if self.blocked[start] or self.blocked[goal]:
            return math.inf
        if tuple(start) == tuple(goal):
            return 0.0
        return _dense_dijkstra(self.weights, int(self.index[start]), int(self.index[goal]))


def cell_centre_optimum(blocked: NDArray[np.bool_], start: tuple[int, int],
                        goal: tuple[int, int]) -> float:
    """
    Return the shortest free-cell-centre path length under the strict test [cells].

    Dijkstra over the full visibility graph of free cell centres; see
    :class:`CellCentreGraph`.
    """
    blocked = np.asarray(blocked, dtype=bool)
    if blocked[start] or blocked[goal]:
        return math.inf
    if tuple(start) == tuple(goal):
        return 0.0
    return CellCentreGraph(blocked).length(start, goal)


# ---------------------------------------------------------------------------
# Any-angle (touching allowed) optimum


def _padded(blocked: NDArray[np.bool_], pad: int) -> NDArray[np.bool_]:
    """Return ``blocked`` surrounded by ``pad`` rings of blocked cells (outside the map)."""
    height, width = blocked.shape
    out = np.ones((height + 2 * pad, width + 2 * pad), dtype=bool)
    out[pad:-pad, pad:-pad] = blocked
    return out


def _corner_counts(blocked: NDArray[np.bool_]):
    """
    Return the four cells around every interior grid corner.

    Corner ``(i, j)`` of the returned ``(H+1, W+1)`` arrays is the point
    ``(i - 1/2, j - 1/2)``; ``tl`` is cell ``(i-1, j-1)``, ``tr`` ``(i-1, j)``,
    ``bl`` ``(i, j-1)``, ``br`` ``(i, j)``; outside the map is blocked.
    """
    p = _padded(blocked, 1)
    tl = p[:-1, :-1]
    tr = p[:-1, 1:]
    bl = p[1:, :-1]
    br = p[1:, 1:]
    return tl, tr, bl, br


def convex_corners(blocked: NDArray[np.bool_]) -> NDArray[np.int64]:
    """
    Return the convex obstacle corners as ``(K, 2)`` doubled coordinates.

    A corner is convex (a place where a shortest path can bend) when exactly
    one of the four cells around it is blocked, cells outside the map counting
    as blocked.  Corners where two blocked cells meet diagonally are not
    vertices: the free space there is two 90-degree wedges, where no shortest
    path turns.
    """
    tl, tr, bl, br = _corner_counts(np.asarray(blocked, dtype=bool))
    count = tl.astype(np.int8) + tr + bl + br
    ii, jj = np.nonzero(count == 1)
    return np.stack([2 * ii - 1, 2 * jj - 1], axis=1).astype(np.int64)


def pinch_corners(blocked: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Return an ``(H+1, W+1)`` mask of corners where only two diagonal cells are blocked."""
    tl, tr, bl, br = _corner_counts(np.asarray(blocked, dtype=bool))
    return (tl & br & ~tr & ~bl) | (tr & bl & ~tl & ~br)


def _open_box_hit(pr, pc, qr, qc, br, bc, hr, hc):
    """
    Return True where the closed segment P-Q meets the open box (all doubled ints).

    Box: centre ``(br, bc)``, half extents ``(hr, hc)``.  Separating axes: the
    two box axes and the segment normal.
    """
    dr = qr - pr
    dc = qc - pc
    over_r = (np.minimum(pr, qr) < br + hr) & (np.maximum(pr, qr) > br - hr)
    over_c = (np.minimum(pc, qc) < bc + hc) & (np.maximum(pc, qc) > bc - hc)
    f = dr * (bc - pc) - dc * (br - pr)
    return over_r & over_c & (np.abs(f) < hr * np.abs(dc) + hc * np.abs(dr))


def _any_angle_clear_major_c(pad_blocked, pinch, pad, p, q):
    """Test segments whose column extent is at least their row extent (doubled ints)."""
    k = len(p)
    if k == 0:
        return np.zeros(0, dtype=bool)
    pr, pc = p[:, 0], p[:, 1]
    qr, qc = q[:, 0], q[:, 1]
    dr = qr - pr
    dc = qc - pc
    cmin = np.floor(np.minimum(pc, qc) / 2.0).astype(np.int64) - 2
    cmax = np.ceil(np.maximum(pc, qc) / 2.0).astype(np.int64) + 2
    ncols = int((cmax - cmin).max()) + 1
    cols = cmin[:, None] + np.arange(ncols)[None, :]                      # (K, C)
    cols = np.minimum(cols, cmax[:, None])
    # Row of the line at each column centre (float only to pick candidates).
    slope = np.where(dc != 0, dr / np.where(dc != 0, dc, 1), 0.0)
    r_line = pr[:, None] / 2.0 + (cols - pc[:, None] / 2.0) * slope[:, None]
    base = np.floor(r_line).astype(np.int64)
    rows = base[:, :, None] + np.arange(-2, 3)[None, None, :]              # (K, C, 5)
    cols = np.broadcast_to(cols[:, :, None], rows.shape)
    h, w = pad_blocked.shape
    rows = np.clip(rows, -pad, h - pad - 2)
    cols = np.clip(cols, -pad, w - pad - 2)
    gr = rows + pad
    gc = cols + pad
    shp = (k, 1, 1)
    a_r, a_c = pr.reshape(shp), pc.reshape(shp)
    b_r, b_c = qr.reshape(shp), qc.reshape(shp)
    hit = np.zeros(rows.shape, dtype=bool)
    # Blocked cell squares.
    cell = pad_blocked[gr, gc]
    hit |= cell & _open_box_hit(a_r, a_c, b_r, b_c, 2 * rows, 2 * cols, 1, 1)
    # Dominoes: an edge shared by two blocked cells is inside the obstacle.
    right = cell & pad_blocked[gr, gc + 1]
    hit |= right & _open_box_hit(a_r, a_c, b_r, b_c, 2 * rows, 2 * cols + 1, 1, 2)
    down = cell & pad_blocked[gr + 1, gc]
    hit |= down & _open_box_hit(a_r, a_c, b_r, b_c, 2 * rows + 1, 2 * cols, 2, 1)
    # Pinch corners (r + 1/2, c + 1/2) lying on the segment.
    if pinch is not None:
        pin = pinch[gr, gc]
        xr = 2 * rows + 1
        xc = 2 * cols + 1
        on_line = (dr.reshape(shp) * (xc - a_c) - dc.reshape(shp) * (xr - a_r)) == 0
        within = ((xr >= np.minimum(a_r, b_r)) & (xr <= np.maximum(a_r, b_r))
                  & (xc >= np.minimum(a_c, b_c)) & (xc <= np.maximum(a_c, b_c)))
        hit |= pin & on_line & within
    return ~hit.reshape(k, -1).any(axis=1)


class _AnyAngleTester:
    """Exact touching-allowed segment test on one map (doubled coordinates)."""

    _PAD = 3

    def __init__(self, blocked: NDArray[np.bool_]) -> None:
        blocked = np.asarray(blocked, dtype=bool)
        pad = self._PAD
        self.pad_blocked = _padded(blocked, pad)
        self.pad_blocked_t = np.ascontiguousarray(self.pad_blocked.T)
        # Pinch mask over the padded grid: entry (i, j) is corner (i - pad + 1/2 ...).
        pin_small = pinch_corners(blocked)                 # corner (i-1/2, j-1/2)
        hp, wp = self.pad_blocked.shape
        pin = np.zeros((hp + 1, wp + 1), dtype=bool)
        # Our lookup is pinch[r + 1, c + 1] for corner (r + 1/2, c + 1/2), r >= -pad.
        # Corner (r + 1/2, c + 1/2) is pin_small[r + 1, c + 1]; store it at [r + pad, c + pad].
        pin[pad - 1:pad - 1 + pin_small.shape[0], pad - 1:pad - 1 + pin_small.shape[1]] = \
            pin_small
        self.pinch = pin
        self.pinch_t = np.ascontiguousarray(pin.T)

    def clear(self, p: NDArray[np.int64], q: NDArray[np.int64],
              chunk_cells: int = 2_000_000) -> NDArray[np.bool_]:
        p = np.asarray(p, dtype=np.int64).reshape(-1, 2)
        q = np.asarray(q, dtype=np.int64).reshape(-1, 2)
        out = np.ones(len(p), dtype=bool)
        major_c = np.abs(q[:, 1] - p[:, 1]) >= np.abs(q[:, 0] - p[:, 0])
        for mask, blk, pin, swap in ((major_c, self.pad_blocked, self.pinch, False),
                                     (~major_c, self.pad_blocked_t, self.pinch_t, True)):
            idx = np.flatnonzero(mask)
            if len(idx) == 0:
                continue
            pp = p[idx][:, ::-1] if swap else p[idx]
            qq = q[idx][:, ::-1] if swap else q[idx]
            span = np.abs(qq[:, 1] - pp[:, 1]) // 2 + 6
            order = np.argsort(span, kind='stable')
            start = 0
            while start < len(order):
                end = min(len(order), start + max(1, chunk_cells // (5 * int(span[order[start]]))))
                while end > start + 1 and 5 * int(span[order[end - 1]]) * (end - start) > \
                        chunk_cells:
                    end = start + (end - start) // 2
                sel = order[start:end]
                out[idx[sel]] = _any_angle_clear_major_c(blk, pin, self._PAD, pp[sel], qq[sel])
                start = end
        return out


def any_angle_clear(blocked: NDArray[np.bool_], p: NDArray[np.integer],
                    q: NDArray[np.integer]) -> NDArray[np.bool_]:
    """
    Test segments given in doubled coordinates with the touching-allowed test.

    A segment is clear when it meets no obstacle interior (the union of the
    closed blocked squares and the outside of the map, whose interior includes
    the edges shared by two blocked cells) and passes through no pinch corner.
    """
    return _AnyAngleTester(blocked).clear(p, q)


def any_angle_optimum(blocked: NDArray[np.bool_], start: tuple[int, int],
                      goal: tuple[int, int], upper_bound: float | None = None) -> float:
    """
    Return the exact any-angle shortest length from centre ``start`` to ``goal`` [cells].

    See :func:`any_angle_path`.
    """
    return any_angle_path(blocked, start, goal, upper_bound)[0]


def any_angle_path(blocked: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int],
                   upper_bound: float | None = None) -> tuple[float, NDArray[np.float64]]:
    """
    Return ``(length, points)``: the exact any-angle shortest path [cells].

    ``points`` is ``(K, 2)`` float ``(row, col)``, start first (empty when
    unreachable).  A* over the visibility graph of convex corners, start and goal, with the
    Euclidean heuristic and lazily evaluated edges.  An edge ending (or
    starting) at a corner is kept only when it is tangent to that corner's
    blocked cell (a shortest path bends around corners, never into them).
    ``upper_bound`` (for instance the octile length) prunes vertices whose
    ``|S v| + |v G|`` exceeds it.  Returns inf when the goal is unreachable.
    """
    blocked = np.asarray(blocked, dtype=bool)
    none = np.zeros((0, 2))
    if blocked[start] or blocked[goal]:
        return math.inf, none
    if tuple(start) == tuple(goal):
        return 0.0, np.array([start], dtype=float)
    corners = convex_corners(blocked)
    s2 = np.array([2 * start[0], 2 * start[1]], dtype=np.int64)
    g2 = np.array([2 * goal[0], 2 * goal[1]], dtype=np.int64)
    # Scenario files round their optimum to 8 decimals: keep a small slack.
    bound = math.inf if upper_bound is None else upper_bound * (1.0 + 1e-7) + 1e-6
    if math.isfinite(bound):
        ds = np.hypot(*(corners - s2).T) / 2.0
        dg = np.hypot(*(corners - g2).T) / 2.0
        corners = corners[ds + dg <= bound]
    verts = np.concatenate([s2[None], g2[None], corners])          # 0 start, 1 goal
    n = len(verts)
    # Blocked quadrant sign product of each corner (sr * sc); 0 for start/goal.
    quad = np.zeros(n, dtype=np.int64)
    if len(corners):
        pb = _padded(blocked, 1)
        ii = (corners[:, 0] + 1) // 2          # corner (i - 1/2): cells i-1, i
        jj = (corners[:, 1] + 1) // 2
        tl = pb[ii, jj]
        tr = pb[ii, jj + 1]
        bl = pb[ii + 1, jj]
        sr = np.where(tl | tr, -1, 1)
        sc = np.where(tl | bl, -1, 1)
        quad[2:] = sr * sc
    tester = _AnyAngleTester(blocked)
    h = np.hypot(*(verts - g2).T) / 2.0
    g = np.full(n, np.inf)
    g[0] = 0.0
    parent = -np.ones(n, dtype=np.int64)
    closed = np.zeros(n, dtype=bool)
    heap = [(h[0], 0)]
    while heap:
        f, u = heapq.heappop(heap)
        if closed[u] or f > g[u] + h[u] + 1e-12:
            continue
        if u == 1:
            chain = [1]
            while chain[-1] != 0:
                chain.append(int(parent[chain[-1]]))
            return float(g[1]), verts[chain[::-1]] / 2.0
        closed[u] = True
        d = verts - verts[u]
        length = np.hypot(*d.T) / 2.0
        cand = ~closed & (g[u] + length < g - 1e-12) & (g[u] + length + h <= bound)
        prod = d[:, 0] * d[:, 1]
        cand &= (prod * quad <= 0)                  # tangent at v
        if quad[u] != 0:
            cand &= (prod * quad[u] <= 0)           # tangent at u
        idx = np.flatnonzero(cand)
        if len(idx) == 0:
            continue
        ok = tester.clear(np.broadcast_to(verts[u], (len(idx), 2)), verts[idx])
        idx = idx[ok]
        g[idx] = g[u] + length[idx]
        parent[idx] = u
        for v in idx:
            heapq.heappush(heap, (float(g[v] + h[v]), int(v)))
    return math.inf, none
