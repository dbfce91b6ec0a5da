"""
Line-of-sight path smoothing (the paper's strict line-of-sight step, 3.3), compiled.

From waypoint ``P_i`` the farthest later ``P_j`` with a clear line of sight
is kept, and the search continues from it (``shortcut='greedy'``, the
paper's rule; candidates are tried from the far end backwards).
``shortcut='optimal'`` (ours) keeps instead the shortest chain of mutually
visible path points, on paths of any length.  Each kept segment passes the
chosen line-of-sight test, so with the exact test (the default) the smoothed
path touches no blocked cell; it is never longer than the path it smooths.

Cost-aware smoothing (``cell_cost`` and ``cost_weight`` > 0) weighs a
segment as ``length + cost_weight * integral of the cost along it`` (see
:func:`~aaco_planner.core.line_of_sight.segments_cost`).  Optimal then
minimises the chain's total weight; greedy takes the farthest visible point
whose segment weighs no more than the raw sub-path it replaces, so a
collision-free shortcut across a high-cost band is refused.  Both keep one
rule besides (exact test only): a shortcut longer than
:data:`FREE_SPAN_CELLS` between two cost-free points must touch no costly
cell, so it never cuts into a band the path went around, and it weighs
exactly its length.  Without the rule the optimal search weighs every chord
across the band at each corner (10-17 times the tests of length-only).  With
``cost_weight = 0`` both are exactly the length-only rules.

Optimal shortcutting is a dynamic programme over the points in order.  For
point ``j`` the candidates ``i < j`` are taken cheapest first by the lower
bound ``best[i] + |P_i P_j|`` (a binary heap), and line of sight is tested
lazily: the first visible one is optimal (with costs, the search goes on
until the bound passes the best weight found).  Candidates above the weight
of the step from ``j - 1`` (always allowed: consecutive points see each
other by contract) are never tested.  A work cap (:data:`OPTIMAL_WORK_CAP`)
bounds pathological paths; a path that hits it is smoothed greedy instead
and reported (``return_fallback=True``).

Most candidates are hidden behind obstacles, and refused without a walk:
each refused segment leaves a *witness*, the largest blocked square (up to
33 x 33 cells) around the blocked cell found, and any later segment touching
a witness is blocked (one integer test).  What a point sees behind a convex
square is convex, so a block of 16 consecutive candidates whose bounding box
lies in a witness's shadow is refused at once.  Only then come a memo of
verdicts, coarse-to-fine samples and the exact walk.

Paths smoothed in one call share work, never results: line-of-sight
verdicts (the memo, keyed by the two cells) and witnesses; optimal takes the
programme over the first points a path shares with an earlier one; greedy
follows an earlier path's chain where both share the first points and
copies it once an anchor lies among the shared last points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import kernel, register_warm_up
from .line_of_sight import (TYPED_FALSE, check_sample_step, clear_run, coarse_blocker,
                            exact_blocker, kernel_array, blocked_square, NO_CLEAR_RUN,
                            sampled_clear, segment_cost_within, segments_clear, touches)

__all__ = ['smooth_path', 'smooth_paths', 'path_is_clear', 'OptimalProgramme',
           'OPTIMAL_WORK_CAP', 'WORK_PER_POP', 'WORK_PER_TEST', 'FREE_SPAN_CELLS']

#: Work units one path's optimal shortcutting may spend before it falls back to
#: greedy: one per candidate pair scanned or heaped, :data:`WORK_PER_POP` per
#: candidate taken off the heap, :data:`WORK_PER_TEST` per line-of-sight test
#: (or cost integral) actually run.  Measured at 15-30 ns a unit on a busy
#: 2-core machine, so 0.75-1.5 s; 1600-1800-point warehouse paths spend
#: 3-6 million, a 12000-point random walk on a 90 x 90 map 80 million.
OPTIMAL_WORK_CAP = 50_000_000
#: With costs, an optimal shortcut longer than this [cells] between two
#: cost-free points must itself be cost-free (touch no blocked or costly
#: cell); shorter ones, and those from or to a point with cost, are weighed.
#: So a shortcut never cuts into a cost band the path went around, and the
#: search need not weigh the many chords that would (measured in
#: ``benchmarks/results/costaware.md``).
FREE_SPAN_CELLS = 16.0
#: Work units charged per line-of-sight test run.
WORK_PER_TEST = 64
#: Work units charged per candidate taken off the heap.
WORK_PER_POP = 16
# Sample spacing [cells] of the cheap rejection pass before the exact walk: a
# sample in a blocked cell proves the segment touches it; inflated obstacles
# are thicker than this.
_PREFILTER_STEP = 4.0
# Largest half-size [cells] of the blocked square grown around a blocking cell:
# a segment touching the square is blocked, so one witness refuses many segments.
_WITNESS_MAX_HALF = 16
# Earlier paths each path is compared with for shared first or last points.
_DONORS = 16
# Points per block of the optimal search's candidate scan (see _shadowed).
_BLOCK = 16
# Relative slack of the cost-aware greedy comparison: a shortcut that weighs
# the same as the raw sub-path it replaces, up to rounding, is taken.
_WEIGHT_RTOL = 1e-12

# Kernel return codes per path.
_DONE, _CAPPED, _STOPPED = 0, 1, 2
# Typed constants for kernel arguments: a bare 0 or True would be typed as a
# literal and compile the callee once more.
_ZERO = np.int64(0)
_ONE = np.int64(1)
_TWO = np.int64(2)


# ---------------------------------------------------------------------------
# Kernels


@kernel
def _fill(keep, start, stop):
    # Loops, not slice assignments: much less machine code to compile.
    for k in range(start, stop):
        keep[k] = True


@kernel
def _copy(dst, dst_start, src, src_start, count):
    # Elements of 1-D arrays; the ranges never overlap in place.
    for k in range(count):
        dst[dst_start + k] = src[src_start + k]


@kernel
def _copy_rows(dst, dst_start, src, src_start, count):
    # Rows of 2-D arrays element by element: a row assignment compiles slowly.
    for k in range(count):
        for col in range(dst.shape[1]):
            dst[dst_start + k, col] = src[src_start + k, col]


@kernel
def _memo_slot(memo, key):
    # Multiplicative hash; the memo is direct-mapped and lossy (a verdict may be
    # overwritten by a colliding pair and is then simply recomputed).
    h = key * np.int64(-7046029254386353131)
    h ^= h >> np.int64(29)
    return h & np.int64(memo.shape[0] - 1)


@kernel
def _witness(blocked, witness, wi, wj, row, col, kind):
    # The largest blocked square around a blocking cell, into witness rows wi and wj.
    half = blocked_square(blocked, row, col, _WITNESS_MAX_HALF)
    for w in (wi, wj):
        witness[w, 0] = kind
        witness[w, 1] = row
        witness[w, 2] = col
        witness[w, 3] = half


@kernel
def _clear(blocked, sampled, step_cells, memo, work, witness, wi, wj, r0, c0, r1, c1, kind):
    """
    Return the line-of-sight verdict of one segment.

    Exact mode first asks two witnesses, blocked squares around cells that
    refused earlier segments (rows ``wi`` and ``wj`` of ``witness``: ``valid,
    row, col, half``): a segment touching one is blocked, at the cost of one
    integer test.  Then the memo, then coarse samples, then the exact walk; a
    blocker found becomes both witnesses.  Sampled mode uses the memo only.
    ``kind`` is the witness kind ``blocked`` is: 1 the map's blocked cells, 2
    blocked or costly cells (a cost-free test); a test of kind k heeds
    witnesses of kinds 1..k (a blocked square is also blocked or costly).
    """
    if not sampled:
        for w in (wi, wj):
            if _witnessed(witness, w, r0, c0, r1, c1, kind):
                return False
    height, width = blocked.shape
    # Keys pack both cells in 62 bits; grids of 2**31 cells or more go without the memo.
    inside = (height * width < 2**31 and 0 <= r0 < height and 0 <= c0 < width
              and 0 <= r1 < height and 0 <= c1 < width)
    slot = np.int64(0)
    key = np.int64(-1)
    if inside:
        key = (np.int64(r0) * width + c0) * (height * width) + (np.int64(r1) * width + c1)
        slot = _memo_slot(memo, key)
        entry = memo[slot]
        if entry >= 0 and (entry >> 1) == key:
            return (entry & 1) == 1
    work[0] += 1
    if sampled:
        ok = sampled_clear(blocked, r0, c0, r1, c1, step_cells)
    else:
        found, row, col = coarse_blocker(blocked, r0, c0, r1, c1, _PREFILTER_STEP)
        if not found:
            found, row, col = exact_blocker(blocked, r0, c0, r1, c1)
        ok = not found
        if found and 0 <= row < height and 0 <= col < width:
            _witness(blocked, witness, wi, wj, row, col, kind)
    if inside:
        memo[slot] = (key << 1) | (1 if ok else 0)
    return ok


@kernel
def _weight(blocked, cell_cost, runs, cost_weight, use_cost, work, r0, c0, r1, c1):
    """Return a segment's weight: its length, plus ``cost_weight`` times its cost integral."""
    length = np.hypot(float(r0 - r1), float(c0 - c1))
    if not use_cost:
        return length
    work[0] += 1
    return length + cost_weight * segment_cost_within(cell_cost, blocked, TYPED_FALSE, r0, c0, r1,
                                                      c1, np.inf, runs)[0]


class _SmoothingMaps(NamedTuple):
    """The maps and switches every segment test of one smoothing call reads."""

    blocked: NDArray[np.bool_]
    #: Sampled visibility (mode 'sampled') instead of the exact supercover.
    sampled: bool
    step_cells: float
    #: The cost layer and its clear runs (:func:`.line_of_sight.clear_run`).
    cell_cost: NDArray[np.float32]
    runs: NDArray[np.uint8]
    cost_weight: float
    use_cost: bool
    #: Blocked or costly cells: the map of the segments that must be cost-free.
    free: NDArray[np.bool_]
    #: Memos of the segment tests on ``blocked`` and on ``free``.
    memo: NDArray[np.int64]
    memo_free: NDArray[np.int64]
    free_span: float
    #: One counter: segment tests so far.
    work: NDArray[np.int64]
    stop_flag: NDArray[np.int8]


@kernel
def _greedy(maps, points, lo, hi, keep, donors, raw, witness):
    """
    Greedy shortcuts of ``points[lo:hi]`` into ``keep``; return _DONE or _STOPPED.

    Paths already smoothed greedy help (rows ``(lo, hi, last, first)`` of
    ``donors``: the path, and how many last and first points it shares with
    this one).  Greedy from an anchor depends only on the points after it:
    once an anchor is a kept point of a donor among the shared last points,
    the rest of the donor's chain is copied.  And an anchor among the shared
    first points that the donor kept, whose next kept point lies among the
    shared last points, jumps there: the points beyond are the donor's, all
    refused (length-only; with costs the sub-paths replaced differ).  With
    costs, a shortcut longer than ``free_span`` between two cost-free points
    must be cost-free (tested on ``free``), as in :func:`_optimal`; it then
    weighs no more than the sub-path it replaces.
    """
    blocked, sampled, step_cells, cell_cost, runs, cost_weight, use_cost, free, memo, \
        memo_free, free_span, work, stop_flag = maps
    n = hi - lo
    # raw[k]: weight of the raw path from point 0 to point k.  The witnesses
    # (``witness``, 2 rows) may come from other paths: blocked squares all the same.
    raw[0] = 0.0
    if use_cost:
        for k in range(1, n):
            a = lo + k - 1
            raw[k] = raw[k - 1] + _weight(blocked, cell_cost, runs, cost_weight, use_cost, work,
                                          points[a, 0], points[a, 1], points[a + 1, 0],
                                          points[a + 1, 1])
    keep[lo] = True
    span2 = free_span * free_span
    i = 0
    while i < n - 1:
        # A donor that kept this anchor among the shared first points: its next
        # kept point f0 is in sight, every point it has beyond f0 is refused.
        f0 = np.int64(-1)
        d_lo = d_hi = last = first = np.int64(0)
        for d in range(donors.shape[0]):
            d_lo, d_hi, last, first = donors[d, 0], donors[d, 1], donors[d, 2], donors[d, 3]
            twin = d_hi - (n - i)       # this anchor's place in the donor, counted from the end
            if i >= n - last and keep[twin]:
                _copy(keep, lo + i, keep, twin, d_hi - twin)
                return _DONE
            if not use_cost and i < first and keep[d_lo + i] and d_lo + i + 1 < d_hi:
                f0 = d_lo + i + 1
                while not keep[f0]:
                    f0 += 1
                break
        # The donor's step to its next point may have been taken by contract, untested.
        f0_seen = f0 > d_lo + i + 1
        nxt = i + 1
        a = lo + i
        free_a = use_cost and cell_cost[points[a, 0], points[a, 1]] == 0.0
        for j in range(n - 1, i + 1, -1):
            if f0 >= 0 and (j >= n - last or j < first):
                twin = d_hi - (n - j) if j >= n - last else d_lo + j
                if twin > f0:
                    continue
                if twin == f0 and f0_seen:
                    nxt = j
                    break
            if stop_flag[0] != 0:
                # What is smoothed so far, then the raw rest (in sight step by step).
                _fill(keep, a, hi)
                return _STOPPED
            b = lo + j
            d_row = float(points[a, 0] - points[b, 0])
            d_col = float(points[a, 1] - points[b, 1])
            if free_a and cell_cost[points[b, 0], points[b, 1]] == 0.0 and \
                    d_row * d_row + d_col * d_col > span2:
                if not _clear(free, sampled, step_cells, memo_free, work, witness, _ZERO, _ONE,
                              points[a, 0], points[a, 1], points[b, 0], points[b, 1], _TWO):
                    continue
                nxt = j
                break
            if not _clear(blocked, sampled, step_cells, memo, work, witness, _ZERO, _ONE,
                          points[a, 0], points[a, 1], points[b, 0], points[b, 1], _ONE):
                continue
            if use_cost:
                # The cost walk stops once the shortcut is dearer than the sub-path.
                replaced = raw[j] - raw[i]
                allowed = replaced + _WEIGHT_RTOL * (1.0 + replaced)
                length = np.hypot(float(points[a, 0] - points[b, 0]),
                                  float(points[a, 1] - points[b, 1]))
                work[0] += 1
                cost = segment_cost_within(cell_cost, blocked, TYPED_FALSE, points[a, 0],
                                           points[a, 1], points[b, 0], points[b, 1],
                                           (allowed - length) / cost_weight * (1.0 + 1e-9)
                                           + 1e-12, runs)[0]
                if length + cost_weight * cost > allowed:
                    continue
            nxt = j
            break
        keep[lo + nxt] = True
        i = nxt
    return _DONE


@kernel
def _witnessed(witness, w, r0, c0, r1, c1, kind):
    # True when witness row w holds a square of kind 1..kind the segment touches.
    return 1 <= witness[w, 0] <= kind and touches(r0, c0, r1, c1, witness[w, 1],
                                                  witness[w, 2], witness[w, 3])


@kernel
def _shadowed(boxes, block, r, c, witness, w, kind):
    # The segments from (r, c) to the box's four corners all touch the witness
    # square: the set of points whose segment from (r, c) touches a convex set
    # is convex, so every point of the box is refused.
    if not 1 <= witness[w, 0] <= kind:
        return False
    for row in (boxes[block, 0], boxes[block, 1]):
        for col in (boxes[block, 2], boxes[block, 3]):
            if not touches(r, c, row, col, witness[w, 1], witness[w, 2], witness[w, 3]):
                return False
    return True


@kernel
def _costed_total(blocked, sampled, step_cells, cell_cost, runs, cost_weight, memo, work, witness,
                  wi, wj, best_i, r0, c0, r1, c1, incumbent):
    """
    Return ``best_i`` plus the weight of a segment when it is clear, else ``inf``.

    Only a total below ``incumbent`` matters: the cost walk stops once the
    segment cannot beat it (most candidates are refused part way), and the
    exact line of sight is walked only for one that would win.  Coarse samples
    go first: they find blockers deep inside obstacles, which make big witnesses.
    """
    if not sampled and (_witnessed(witness, wi, r0, c0, r1, c1, _ONE)
                        or _witnessed(witness, wj, r0, c0, r1, c1, _ONE)):
        return np.inf
    length = np.hypot(float(r0 - r1), float(c0 - c1))
    limit = (incumbent - best_i - length) / cost_weight
    work[0] += 1
    found = False
    row = col = np.int64(-1)
    if not sampled:
        found, row, col = coarse_blocker(blocked, r0, c0, r1, c1, _PREFILTER_STEP)
    if not found:
        # Verdicts as of the full walk: the limit is a little generous.
        cost, row, col = segment_cost_within(cell_cost, blocked, not sampled, r0, c0, r1, c1,
                                             limit * (1.0 + 1e-9) + 1e-12, runs)
        found = row >= 0
    if found:
        if 0 <= row < blocked.shape[0] and 0 <= col < blocked.shape[1]:
            _witness(blocked, witness, wi, wj, row, col, _ONE)
        return np.inf
    total = best_i + (length + cost_weight * cost)
    if total < incumbent and _clear(blocked, sampled, step_cells, memo, work, witness, wi, wj,
                                    r0, c0, r1, c1, _ONE):
        return total
    return np.inf


@kernel
def _must_be_free(costly_before, i, j, dist2, span2):
    # The rule of FREE_SPAN_CELLS: a segment longer than the span (squared: span2)
    # between two points without cost must be cost-free.
    return (costly_before[j] == costly_before[j + 1] and costly_before[i] == costly_before[i + 1]
            and dist2 > span2)


@kernel
def _heap_sift_down(keys, ids, start, size):
    # Min-heap on (key, id): ties go to the earlier point, as an argmin would.
    pos = start
    while True:
        child = 2 * pos + 1
        if child >= size:
            return
        right = child + 1
        if right < size and (keys[right] < keys[child]
                             or (keys[right] == keys[child] and ids[right] < ids[child])):
            child = right
        if keys[child] < keys[pos] or (keys[child] == keys[pos] and ids[child] < ids[pos]):
            keys[pos], keys[child] = keys[child], keys[pos]
            ids[pos], ids[child] = ids[child], ids[pos]
            pos = child
        else:
            return


class _Programme(NamedTuple):
    """The optimal programme of all paths: best weights, parent links, witnesses."""

    best: NDArray[np.float64]
    parent: NDArray[np.int64]
    witness: NDArray[np.int64]


class _OptimalScratch(NamedTuple):
    """Arrays of one path's optimal programme: the heap, the witnesses, the boxes."""

    heap_keys: NDArray[np.float64]
    heap_ids: NDArray[np.int64]
    witness: NDArray[np.int64]
    boxes: NDArray[np.int64]
    costly_before: NDArray[np.int64]


@kernel
def _block_boxes(points, lo, hi, boxes):
    """Write the bounding box (rows, cols) of each block of _BLOCK consecutive points."""
    for block in range((hi - lo + _BLOCK - 1) // _BLOCK):
        first = lo + block * _BLOCK
        last = min(first + _BLOCK, hi)
        boxes[block, 0] = boxes[block, 1] = points[first, 0]
        boxes[block, 2] = boxes[block, 3] = points[first, 1]
        for k in range(first + 1, last):
            boxes[block, 0] = min(boxes[block, 0], points[k, 0])
            boxes[block, 1] = max(boxes[block, 1], points[k, 0])
            boxes[block, 2] = min(boxes[block, 2], points[k, 1])
            boxes[block, 3] = max(boxes[block, 3], points[k, 1])


@kernel
def _count_costly(maps, points, lo, n, costly_before):
    """Write into ``costly_before[k]`` how many of the first k points have a cost."""
    costly_before[0] = 0
    if maps.use_cost:
        for k in range(n):
            costly = maps.cell_cost[points[lo + k, 0], points[lo + k, 1]] > 0.0
            costly_before[k + 1] = costly_before[k] + (1 if costly else 0)


@kernel
def _optimal_candidates(maps, points, lo, n, j, best, incumbent, scratch):
    """
    Put the points that may precede point ``j`` better than ``incumbent`` on the heap.

    Returns how many: their keys are lower bounds (best weight plus the
    straight length), ties with j - 1 kept length-only.  Points a witness
    refuses are left out, whole blocks at once where a witness's shadow
    holds their box.
    """
    use_cost, sampled = maps.use_cost, maps.sampled
    boxes, witness, costly_before = scratch.boxes, scratch.witness, scratch.costly_before
    span2 = maps.free_span * maps.free_span
    rb, cb = points[lo + j, 0], points[lo + j, 1]
    size = 0
    for block in range(0, (j - 1 + _BLOCK - 1) // _BLOCK):
        i_lo = block * _BLOCK
        i_hi = min(i_lo + _BLOCK, j - 1)
        # A witness whose shadow (convex, seen from P_j) holds the block's whole
        # box refuses all of its points at once.  Kind 2 squares count when every
        # segment from the block must be cost-free.
        kind = _ONE
        if use_cost and costly_before[j] == costly_before[j + 1] \
                and costly_before[i_lo] == costly_before[i_hi]:
            far_r = max(boxes[block, 0] - rb, rb - boxes[block, 1], 0)
            far_c = max(boxes[block, 2] - cb, cb - boxes[block, 3], 0)
            if float(far_r * far_r + far_c * far_c) > span2:
                kind = _TWO
        if not sampled and (_shadowed(boxes, block, rb, cb, witness, n, kind)
                            or _shadowed(boxes, block, rb, cb, witness, i_lo, kind)
                            or _shadowed(boxes, block, rb, cb, witness, i_hi - 1, kind)):
            continue
        for i in range(i_lo, i_hi):
            a = lo + i
            # Few candidates fail the bound, but those cost only a multiply.
            gap = incumbent - best[i]
            if gap < 0.0:
                continue
            d_row = float(points[a, 0] - rb)
            d_col = float(points[a, 1] - cb)
            if d_row * d_row + d_col * d_col > gap * gap * (1.0 + 1e-9) + 1e-9:
                continue
            # Refused by a witness: invisible, no need to order it.
            kind = _ONE
            if use_cost and _must_be_free(costly_before, i, j, d_row * d_row + d_col * d_col,
                                          span2):
                kind = _TWO
            if not sampled and (_witnessed(witness, i, points[a, 0], points[a, 1], rb, cb, kind)
                                or _witnessed(witness, n, points[a, 0], points[a, 1], rb, cb,
                                              kind)):
                continue
            bound = best[i] + np.hypot(d_row, d_col)
            # Length-only, a tie with j - 1 goes to the earlier point (an argmin's).
            if bound < incumbent or (not use_cost and bound == incumbent):
                scratch.heap_keys[size] = bound
                scratch.heap_ids[size] = i
                size += 1
    return size


@kernel
def _lightest_visible(maps, points, lo, n, j, best, incumbent, size, spent, work_cap, scratch):
    """
    Pop the heap of :func:`_optimal_candidates` until the lightest visible predecessor is known.

    Returns ``(incumbent, chosen, spent, stopped)``: the weight of point
    ``j``'s best chain and its predecessor (``j - 1`` when no candidate beats
    it), the work spent so far, and whether the stop flag ended the search.
    Length-only the first visible candidate is optimal (cheapest first, exact
    weights); with costs the pops go on while a bound is below the incumbent.
    """
    use_cost, work = maps.use_cost, maps.work
    heap_keys, heap_ids, witness = scratch.heap_keys, scratch.heap_ids, scratch.witness
    span2 = maps.free_span * maps.free_span
    rb, cb = points[lo + j, 0], points[lo + j, 1]
    chosen = j - 1
    stopped = False
    for start in range(size // 2 - 1, -1, -1):
        _heap_sift_down(heap_keys, heap_ids, np.int64(start), size)
    while size > 0:
        bound = heap_keys[0]
        i = heap_ids[0]
        if use_cost and bound >= incumbent:
            break
        if maps.stop_flag[0] != 0:
            stopped = True
            break
        size -= 1
        heap_keys[0] = heap_keys[size]
        heap_ids[0] = heap_ids[size]
        _heap_sift_down(heap_keys, heap_ids, _ZERO, size)
        before = work[0]
        a = lo + i
        d_row = float(points[a, 0] - rb)
        d_col = float(points[a, 1] - cb)
        if use_cost and _must_be_free(scratch.costly_before, i, j,
                                      d_row * d_row + d_col * d_col, span2):
            # Must be cost-free: then it weighs exactly its length, the bound.
            visible = _clear(maps.free, maps.sampled, maps.step_cells, maps.memo_free, work,
                             witness, i, n, points[a, 0], points[a, 1], rb, cb, _TWO)
            if visible:
                incumbent = bound
                chosen = i
        elif use_cost:
            total = _costed_total(maps.blocked, maps.sampled, maps.step_cells, maps.cell_cost,
                                  maps.runs, maps.cost_weight, maps.memo, work, witness, i, n,
                                  best[i], points[a, 0], points[a, 1], rb, cb, incumbent)
            visible = total < incumbent
            if visible:
                incumbent = total
                chosen = i
        elif _clear(maps.blocked, maps.sampled, maps.step_cells, maps.memo, work, witness, i, n,
                    points[a, 0], points[a, 1], rb, cb, _ONE):
            visible = True
            incumbent = bound
            chosen = i
        else:
            visible = False
        spent += WORK_PER_POP + (work[0] - before) * WORK_PER_TEST
        if visible and not use_cost:
            break
        if spent > work_cap:
            break
    return incumbent, chosen, spent, stopped


@kernel
def _optimal(maps, points, lo, hi, keep, work_cap, programme, donor_lo, shared, twin_hi,
             shared_last, scratch):
    """
    Lightest chain of mutually visible points of ``points[lo:hi]`` into ``keep``.

    Return _DONE, _CAPPED (``keep`` untouched) or _STOPPED (the best chain to
    the last finished point, then the raw rest).  The programme up to point
    ``j`` depends only on points ``0..j``: the first ``shared`` points, equal
    to those of a path already done at ``donor_lo``, take its results.  The
    results stay in ``programme.best[lo:hi]`` and ``programme.parent[lo:hi]``,
    the witnesses in ``programme.witness[lo:hi]``.  Witnesses are squares of
    kind 1 (blocked cells), good for any segment, or 2 (blocked or costly
    cells), good for the segments that must be cost-free: the shared first
    points and the ``shared_last`` last points (equal to those ending at
    ``twin_hi``) start with their twins'.

    With costs, a segment longer than ``free_span`` cells between two
    cost-free points must be cost-free too (:func:`_must_be_free`): it is
    tested on ``free`` (blocked or costly cells, memo ``memo_free``) and
    weighs its length.  Other segments are weighed.  ``costly_before[k]``
    counts the points with cost before point k.
    """
    n = hi - lo
    best = programme.best[lo:hi]
    parent = programme.parent[lo:hi]
    witness = scratch.witness
    # Row i: the last cell that blocked a segment from point i; row n: the last of all.
    for k in range(n + 1):
        witness[k, 0] = 0
    if shared > 0:
        _copy_rows(witness, _ZERO, programme.witness, donor_lo, shared)
    if shared_last > 0:
        _copy_rows(witness, n - shared_last, programme.witness, twin_hi - shared_last,
                   shared_last)
    _block_boxes(points, lo, hi, scratch.boxes)
    _count_costly(maps, points, lo, n, scratch.costly_before)
    best[0] = 0.0
    parent[0] = 0
    if shared > 1:
        _copy(programme.best, lo, programme.best, donor_lo, shared)
        _copy(programme.parent, lo, programme.parent, donor_lo, shared)
    spent = np.int64(0)
    done = n - 1        # last point whose best chain is final
    status = _DONE
    for j in range(max(shared, 1), n):
        if maps.stop_flag[0] != 0:
            done = j - 1
            status = _STOPPED
            break
        b = lo + j
        # The step from j - 1 is always allowed: an upper bound for the rest.
        incumbent = best[j - 1] + _weight(maps.blocked, maps.cell_cost, maps.runs,
                                          maps.cost_weight, maps.use_cost, maps.work,
                                          points[b - 1, 0], points[b - 1, 1], points[b, 0],
                                          points[b, 1])
        size = _optimal_candidates(maps, points, lo, n, j, best, incumbent, scratch)
        spent += j + size
        incumbent, chosen, spent, stopped = _lightest_visible(
            maps, points, lo, n, j, best, incumbent, size, spent, work_cap, scratch)
        if spent > work_cap:
            _copy_rows(programme.witness, lo, witness, _ZERO, n)
            return _CAPPED
        if stopped:
            status = _STOPPED
            done = j - 1
            break
        best[j] = incumbent
        parent[j] = chosen
    if status == _STOPPED:
        _fill(keep, lo + done, hi)
    k = done
    keep[lo + k] = True
    while k != 0:
        k = parent[k]
        keep[lo + k] = True
    _copy_rows(programme.witness, lo, witness, _ZERO, n)
    return status


@kernel
def _common_run(points, lo_a, hi_a, lo_b, hi_b, from_end):
    # How many first (or last) points two paths share.
    n = min(hi_a - lo_a, hi_b - lo_b)
    for k in range(n):
        a = hi_a - 1 - k if from_end else lo_a + k
        b = hi_b - 1 - k if from_end else lo_b + k
        if points[a, 0] != points[b, 0] or points[a, 1] != points[b, 1]:
            return k
    return n


@kernel
def _smooth_all(blocked, sampled, step_cells, cell_cost, runs, cost_weight, optimal, points,
                offsets, given, work_cap, stop_flag, memo, keep, fell_back, floats, ints, rows,
                free, memo_free, free_span):
    """
    Smooth every path ``points[offsets[p]:offsets[p + 1]]``; mark kept points in ``keep``.

    Paths share work with up to _DONORS earlier ones: optimal takes the
    programme over their longest common first points, greedy copies the chain
    once it reaches a kept point in their common last points.  The first
    ``given`` paths come with their optimal programme already filled in
    (best, parent, witnesses, from an earlier call): donors only.
    """
    use_cost = cost_weight > 0.0
    count = offsets.shape[0] - 1
    total = points.shape[0]
    longest = (floats.shape[0] - total) // 2
    # Scratch from the caller (one allocation each, fewer kernels to compile):
    # floats = best | raw | heap keys; ints = parent | heap ids | work | finished,
    # has_witnesses | donors (_DONORS x 4) | costly points; rows = witnesses of all points |
    # of one path (longest + 1) | greedy's 2 | boxes.
    best_all = floats[:total]
    raw = floats[total:total + longest]
    heap_keys = floats[total + longest:]
    parent_all = ints[:total]
    heap_ids = ints[total:total + longest]
    work = ints[total + longest:total + longest + 1]
    work[0] = 0
    finished = ints[total + longest + 1:total + longest + 1 + count]
    has_witnesses = ints[total + longest + 1 + count:total + longest + 1 + 2 * count]
    d0 = total + longest + 1 + 2 * count
    donors = ints[d0:d0 + 4 * _DONORS].reshape((_DONORS, 4))
    costly_before = ints[d0 + 4 * _DONORS:]     # longest + 1
    for k in range(finished.shape[0]):
        finished[k] = 1 if k < given else 0
        has_witnesses[k] = 1 if k < given else 0
    witness_all = rows[:total]
    for k in range(offsets[given], total):
        witness_all[k, 0] = 0
    witness_path = rows[total:total + longest + 1]
    witness_greedy = rows[total + longest + 1:total + longest + 3]
    witness_greedy[0, 0] = witness_greedy[1, 0] = 0
    boxes = rows[total + longest + 3:]
    maps = _SmoothingMaps(blocked, sampled, step_cells, cell_cost, runs, cost_weight, use_cost,
                          free, memo, memo_free, free_span, work, stop_flag)
    programme = _Programme(best_all, parent_all, witness_all)
    optimal_scratch = _OptimalScratch(heap_keys, heap_ids, witness_path, boxes, costly_before)
    for p in range(given, count):
        lo = offsets[p]
        hi = offsets[p + 1]
        if hi - lo <= 2 or stop_flag[0] != 0:
            _fill(keep, lo, hi)
            continue
        if optimal:
            shared = shared_last = _ZERO
            donor_lo = twin_hi = lo
            for q in range(max(0, p - _DONORS), p):
                if finished[q] == 1:
                    run = _common_run(points, lo, hi, offsets[q], offsets[q + 1], _ZERO)
                    if run > shared:
                        shared = run
                        donor_lo = offsets[q]
                if has_witnesses[q]:
                    run = _common_run(points, lo, hi, offsets[q], offsets[q + 1], _ONE)
                    if run > shared_last:
                        shared_last = run
                        twin_hi = offsets[q + 1]
            status = _optimal(maps, points, lo, hi, keep, work_cap, programme, donor_lo, shared,
                              twin_hi, shared_last, optimal_scratch)
            has_witnesses[p] = 1
            if status == _DONE:
                finished[p] = 1
            if status != _CAPPED:
                continue
            fell_back[p] = True
        used = 0
        for q in range(max(0, p - _DONORS), p):
            if finished[q] == 2:
                last = _common_run(points, lo, hi, offsets[q], offsets[q + 1], _ONE)
                if last > 1:
                    donors[used, 0] = offsets[q]
                    donors[used, 1] = offsets[q + 1]
                    donors[used, 2] = last
                    donors[used, 3] = _common_run(points, lo, hi, offsets[q], offsets[q + 1],
                                                  _ZERO)
                    used += 1
        status = _greedy(maps, points, lo, hi, keep, donors[:used], raw, witness_greedy)
        if status == _DONE:
            finished[p] = 2
    return work[0]


# ---------------------------------------------------------------------------
# Python API


@dataclass(frozen=True, eq=False)
class OptimalProgramme:
    """
    The optimal-shortcut programme of one path, for a later path to reuse.

    The programme up to point ``j`` depends only on points ``0..j``, so a
    path sharing the first points of this one takes their ``best`` weights,
    ``parent`` links and witnesses (blocked squares) as they are.  Only good
    on the map and with the settings it was made with (``key``).
    """

    points: NDArray[np.int64]
    best: NDArray[np.float64]
    parent: NDArray[np.int64]
    witness: NDArray[np.int64]
    key: tuple

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays."""
        return self.points.nbytes + self.best.nbytes + self.parent.nbytes + self.witness.nbytes


def _dedupe(cells: ArrayLike) -> NDArray[np.intp]:
    path = np.asarray(cells, dtype=np.intp).reshape(-1, 2)
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep]


def _memo_size(total_points: int) -> int:
    # Room for a few dozen verdicts per point, at most 2**19 entries (4 MB).
    wanted = min(max(32 * total_points, 1024), 1 << 19)
    return 1 << (wanted - 1).bit_length()


def smooth_path(blocked: NDArray[np.bool_], cells: ArrayLike, mode: str = 'exact',
                step_cells: float = 0.5, shortcut: str = 'greedy', *,
                cell_cost: NDArray[np.floating] | None = None, cost_weight: float = 0.0,
                stop=None, return_fallback: bool = False, work_cap: int | None = None,
                free_span_cells: float = FREE_SPAN_CELLS):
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
        in sight.  ``'optimal'``: the lightest chain of mutually visible path
        points, on any path length (greedy only past the work cap).
    cell_cost : ndarray of float, shape (H, W), optional
        Cost layer in [0, 1); used when ``cost_weight`` > 0.
    cost_weight : float
        Weight of the cost integral against length [cells per cell of cost];
        0 is length-only smoothing, exactly.
    stop : StopSignal, optional
        Its ``flag`` is polled at every line-of-sight test; once set, the
        path smoothed so far is returned joined to the raw rest (still in
        sight step by step).
    return_fallback : bool
        Return ``(path, fell_back)``: whether the optimal search hit the work
        cap and greedy was used instead.
    work_cap : int, optional
        The work cap of the optimal search; :data:`OPTIMAL_WORK_CAP` if None.
    free_span_cells : float
        With costs, a shortcut longer than this [cells] between two cost-free
        points must touch no costly cell (:data:`FREE_SPAN_CELLS`); ``inf``
        weighs every shortcut.

    Returns
    -------
    ndarray of intp, shape (K, 2)
        A subsequence of ``cells`` (consecutive repeats dropped) with the same
        first and last point; with ``return_fallback``, ``(path, fell_back)``.

    Examples
    --------
    >>> import numpy as np
    >>> smooth_path(np.zeros((3, 3), bool), [(0, 0), (0, 1), (1, 2), (2, 2)]).tolist()
    [[0, 0], [2, 2]]

    """
    paths, fell_back = smooth_paths(blocked, [cells], mode, step_cells, shortcut,
                                    cell_cost=cell_cost, cost_weight=cost_weight, stop=stop,
                                    return_fallback=True, work_cap=work_cap,
                                    free_span_cells=free_span_cells)
    return (paths[0], fell_back[0]) if return_fallback else paths[0]


def smooth_paths(blocked: NDArray[np.bool_], paths: Sequence[ArrayLike], mode: str = 'exact',
                 step_cells: float = 0.5, shortcut: str = 'greedy', *,
                 cell_cost: NDArray[np.floating] | None = None, cost_weight: float = 0.0,
                 stop=None, return_fallback: bool = False, work_cap: int | None = None,
                 programme: OptimalProgramme | None = None,
                 return_programmes: bool = False,
                 cost_run: NDArray[np.uint8] | None = None,
                 costly_cells: NDArray[np.bool_] | None = None,
                 free_span_cells: float = FREE_SPAN_CELLS):
    """
    Smooth several paths in one compiled call; see :func:`smooth_path`.

    The paths share a memo of line-of-sight verdicts, so segments common to
    several of them are tested once.  Returns a list of paths, or with
    ``return_fallback`` a ``(paths, fell_back)`` pair (``fell_back`` a list of
    bool, one per path).

    With ``shortcut='optimal'``, ``programme`` (from an earlier call on the
    same map, same mode and weights; ignored otherwise) lends its work to any
    path that shares its first points: the programme over those points is
    not run again.  ``return_programmes`` appends a list with each path's
    :class:`OptimalProgramme` (None where the search did not finish).
    ``cost_run`` is :func:`.line_of_sight.clear_run` of ``blocked`` and
    ``cell_cost`` (made here when None; a planner keeps one per map).
    """
    if shortcut not in ('greedy', 'optimal'):
        raise ValueError(f'shortcut must be greedy or optimal, got {shortcut!r}')
    if mode not in ('exact', 'sampled', 'none'):
        raise ValueError(f'smoothing mode must be exact, sampled or none, got {mode!r}')
    cost_weight = float(cost_weight)
    if not math.isfinite(cost_weight) or cost_weight < 0.0:
        raise ValueError(f'cost_weight must be finite and >= 0, got {cost_weight}')
    if mode == 'none':
        out = [np.asarray(p, dtype=np.intp).reshape(-1, 2).copy() for p in paths]
        result = (out, [False] * len(out)) if return_fallback else out
        if not return_programmes:
            return result
        nothing = [None] * len(out)
        return (*result, nothing) if return_fallback else (result, nothing)
    step = check_sample_step(step_cells) if mode == 'sampled' else 1.0
    blocked = kernel_array(blocked, np.bool_)
    if cost_weight > 0.0:
        if cell_cost is None:
            raise ValueError('cost_weight > 0 needs a cell_cost layer')
        cost = kernel_array(cell_cost, np.float32)
        if cost.shape != blocked.shape:
            raise ValueError(f'cell_cost shape {cost.shape} differs from the map '
                             f'{blocked.shape}')
        run = (clear_run(blocked, cost) if cost_run is None
               else kernel_array(cost_run, np.uint8))
        if run.shape != blocked.shape:
            raise ValueError(f'cost_run shape {run.shape} differs from the map {blocked.shape}')
        free = run == 0 if costly_cells is None else kernel_array(costly_cells, np.bool_)
        if free.shape != blocked.shape:
            raise ValueError(f'costly_cells shape {free.shape} differs from the map '
                             f'{blocked.shape}')
        free_span = float(free_span_cells)
        if math.isnan(free_span) or free_span < 0.0:
            raise ValueError(f'free_span_cells must be >= 0, got {free_span_cells}')
        if mode == 'sampled':
            # Samples cannot prove a segment cost-free: every one is weighed.
            free_span = math.inf
    else:
        cost = np.zeros((1, 1), dtype=np.float32)
        run = NO_CLEAR_RUN
        free = blocked
        free_span = math.inf
    cap = OPTIMAL_WORK_CAP if work_cap is None else int(work_cap)
    flag = stop.flag if stop is not None else np.zeros(1, dtype=np.int8)
    deduped = [_dedupe(p) for p in paths]
    key = (mode, float(step), cost_weight, blocked.shape, free_span)
    given = 0
    if (shortcut == 'optimal' and programme is not None and programme.key == key
            and len(programme.points) > 2):
        deduped.insert(0, programme.points)
        given = 1
    lengths = np.array([len(p) for p in deduped], dtype=np.int64)
    offsets = np.zeros(len(deduped) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    points = (np.concatenate(deduped).astype(np.int64) if deduped
              else np.zeros((0, 2), dtype=np.int64))
    keep = np.zeros(len(points), dtype=bool)
    fell_back = np.zeros(len(deduped), dtype=bool)
    memo = np.full(_memo_size(len(points)), -1, dtype=np.int64)
    memo_free = (np.full(_memo_size(len(points)), -1, dtype=np.int64)
                 if math.isfinite(free_span) else np.full(1, -1, dtype=np.int64))
    total, count = len(points), len(deduped)
    longest = int(lengths.max()) if count else 0
    floats = np.empty(total + 2 * longest)
    ints = np.empty(total + 2 * longest + 2 + 2 * count + 4 * _DONORS, dtype=np.int64)
    rows = np.empty((total + longest + 3 + longest // _BLOCK + 1, 4), dtype=np.int64)
    if given:
        n0 = len(programme.points)
        floats[:n0] = programme.best
        ints[:n0] = programme.parent
        rows[:n0] = programme.witness
    _smooth_all(blocked, mode == 'sampled', step, cost, run, cost_weight, shortcut == 'optimal',
                points, offsets, np.int64(given), np.int64(cap), flag, memo, keep, fell_back,
                floats, ints, rows, free, memo_free, free_span)
    out = [deduped[k][keep[offsets[k]:offsets[k + 1]]] for k in range(given, len(deduped))]
    fell = fell_back[given:].tolist()
    result = (out, fell) if return_fallback else out
    if not return_programmes:
        return result
    finished = ints[total + longest + 1:total + longest + 1 + count]
    made: list[OptimalProgramme | None] = []
    for k in range(given, count):
        lo, hi = int(offsets[k]), int(offsets[k + 1])
        done = shortcut == 'optimal' and finished[k] == 1
        made.append(OptimalProgramme(deduped[k], floats[lo:hi].copy(), ints[lo:hi].copy(),
                                     rows[lo:hi].copy(), key) if done else None)
    return (*result, made) if return_fallback else (result, made)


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


@register_warm_up
def _warm_up() -> None:
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    cost = np.zeros((3, 3), dtype=np.float32)
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]
    for shortcut in ('greedy', 'optimal'):
        for mode in ('exact', 'sampled'):
            smooth_paths(blocked, [path], mode, 0.5, shortcut)
        smooth_paths(blocked, [path], 'exact', 0.5, shortcut, cell_cost=cost, cost_weight=1.0)
