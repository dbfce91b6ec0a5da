"""Tests of the benchmark limits (benchmarks/optimal.py) and map generator (benchmarks/maps.py)."""

from fractions import Fraction
import heapq
import math
from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import maps as bmaps  # noqa: E402
from benchmarks import optimal  # noqa: E402

SQRT2 = math.sqrt(2.0)


# ---------------------------------------------------------------------------
# Independent slow references (Fractions, Liang-Barsky clipping)


def _clip(p, q, lo, hi):
    """Return the [t0, t1] of segment p-q inside the closed box lo..hi, or None."""
    t0, t1 = Fraction(0), Fraction(1)
    for axis in range(2):
        d = q[axis] - p[axis]
        if d == 0:
            if p[axis] < lo[axis] or p[axis] > hi[axis]:
                return None
            continue
        a = (lo[axis] - p[axis]) / d
        b = (hi[axis] - p[axis]) / d
        a, b = min(a, b), max(a, b)
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return None
    return t0, t1


def _touches_closed(p, q, lo, hi):
    return _clip(p, q, lo, hi) is not None


def _enters_open(p, q, lo, hi):
    span = _clip(p, q, lo, hi)
    if span is None:
        return False
    t = (span[0] + span[1]) / 2
    m = [p[i] + t * (q[i] - p[i]) for i in range(2)]
    return all(lo[i] < m[i] < hi[i] for i in range(2))


def _fr(point):
    return [Fraction(v) for v in point]


def _ref_strict_clear(blocked, a, b):
    p, q = _fr(a), _fr(b)
    for r, c in np.argwhere(blocked):
        lo = [Fraction(2 * r - 1, 2), Fraction(2 * c - 1, 2)]
        hi = [Fraction(2 * r + 1, 2), Fraction(2 * c + 1, 2)]
        if _touches_closed(p, q, lo, hi):
            return False
    return True


def _ref_any_angle_clear(blocked, a, b):
    """Test a segment touching-allowed, slowly; a, b in real coordinates (Fractions)."""
    h, w = blocked.shape
    pb = np.ones((h + 2, w + 2), dtype=bool)
    pb[1:-1, 1:-1] = blocked
    p, q = a, b
    half = Fraction(1, 2)
    for i, j in np.argwhere(pb):
        r, c = i - 1, j - 1
        boxes = [((r - half, c - half), (r + half, c + half))]
        if j + 1 < w + 2 and pb[i, j + 1]:
            boxes.append(((r - half, c - half), (r + half, c + 1 + half)))
        if i + 1 < h + 2 and pb[i + 1, j]:
            boxes.append(((r - half, c - half), (r + 1 + half, c + half)))
        for lo, hi in boxes:
            if _enters_open(p, q, lo, hi):
                return False
    pin = optimal.pinch_corners(blocked)
    for i, j in np.argwhere(pin):
        x = (i - half, j - half)
        cross = (q[0] - p[0]) * (x[1] - p[1]) - (q[1] - p[1]) * (x[0] - p[0])
        if cross == 0 and min(p[0], q[0]) <= x[0] <= max(p[0], q[0]) \
                and min(p[1], q[1]) <= x[1] <= max(p[1], q[1]):
            return False
    return True


def _dijkstra(points, edge_ok, s, t):
    n = len(points)
    dist = [math.inf] * n
    dist[s] = 0.0
    heap = [(0.0, s)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        if u == t:
            return d
        for v in range(n):
            if v == u:
                continue
            nd = d + math.dist(points[u], points[v])
            if nd < dist[v] and edge_ok(u, v):
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


def _ref_cell_centre(blocked, start, goal):
    nodes = [tuple(int(v) for v in x) for x in np.argwhere(~blocked)]
    return _dijkstra(nodes, lambda u, v: _ref_strict_clear(blocked, nodes[u], nodes[v]),
                     nodes.index(tuple(start)), nodes.index(tuple(goal)))


def _ref_any_angle(blocked, start, goal):
    """Full visibility graph over every grid corner point, start and goal."""
    h, w = blocked.shape
    half = Fraction(1, 2)
    pts = [(Fraction(start[0]), Fraction(start[1])), (Fraction(goal[0]), Fraction(goal[1]))]
    pin = optimal.pinch_corners(blocked)
    for i in range(h + 1):
        for j in range(w + 1):
            if not pin[i, j]:
                pts.append((i - half, j - half))
    return _dijkstra(pts, lambda u, v: _ref_any_angle_clear(blocked, pts[u], pts[v]), 0, 1)


def _random_small_maps(count, size, density, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        blocked = rng.random((size, size)) < density
        blocked[0, 0] = blocked[-1, -1] = False
        out.append(blocked)
    return out


# ---------------------------------------------------------------------------
# Hand-made maps with known answers


def _grid(rows):
    return np.array([[ch == '#' for ch in row] for row in rows], dtype=bool)


HAND_CASES = [
    # (map, start, goal, octile, cell-centre optimum, any-angle optimum)
    (_grid(['.....'] * 5), (0, 0), (4, 3), 3 * SQRT2 + 1, 5.0, 5.0),
    (_grid(['...', '.#.', '...']), (0, 0), (2, 2), 4.0, 4.0, math.sqrt(10.0)),
    # A wall from the left edge: the any-angle path grazes its right edge.
    (_grid(['...', '##.', '...']), (0, 0), (2, 0), 6.0, 6.0, 1.0 + 2.0 * math.sqrt(2.5)),
    # Two cells meeting at a corner: nothing passes through the pinch.
    (_grid(['....', '.#..', '..#.', '....']), (2, 1), (1, 2), 6.0, 6.0, 2.0 + SQRT2),
    # A one-cell gap in a wall: through it corner to corner.
    (_grid(['.....', '##.##', '.....']), (0, 0), (2, 4), 6.0, 6.0,
     2.0 * math.sqrt(2.5) + SQRT2),
]


@pytest.mark.parametrize('case', range(len(HAND_CASES)))
def test_hand_made_maps_have_known_limits(case):
    blocked, start, goal, octile, centre, any_angle = HAND_CASES[case]
    assert optimal.octile_length(blocked, start, goal) == pytest.approx(octile)
    assert optimal.cell_centre_optimum(blocked, start, goal) == pytest.approx(centre)
    assert optimal.any_angle_optimum(blocked, start, goal) == pytest.approx(any_angle)
    assert optimal.any_angle_optimum(blocked, start, goal, upper_bound=octile) == \
        pytest.approx(any_angle)


def test_any_angle_path_is_clear_and_matches_its_length():
    blocked, start, goal, _, _, any_angle = HAND_CASES[3]
    length, points = optimal.any_angle_path(blocked, start, goal)
    assert length == pytest.approx(any_angle)
    assert tuple(points[0]) == start and tuple(points[-1]) == goal
    assert np.hypot(*np.diff(points, axis=0).T).sum() == pytest.approx(length)
    doubled = np.rint(points * 2).astype(np.int64)
    assert optimal.any_angle_clear(blocked, doubled[:-1], doubled[1:]).all()


def test_unreachable_goal_gives_inf():
    blocked = _grid(['.#.', '.#.', '.#.'])
    assert optimal.octile_length(blocked, (0, 0), (0, 2)) == math.inf
    assert optimal.cell_centre_optimum(blocked, (0, 0), (0, 2)) == math.inf
    assert optimal.any_angle_optimum(blocked, (0, 0), (0, 2)) == math.inf


def test_pinch_alone_does_not_connect():
    blocked = _grid(['#.', '.#'])
    assert optimal.any_angle_optimum(blocked, (0, 1), (1, 0)) == math.inf
    assert optimal.cell_centre_optimum(blocked, (0, 1), (1, 0)) == math.inf


def test_touch_offsets_of_a_diagonal_step_include_both_side_cells():
    cells = {tuple(x) for x in optimal.strict_touch_offsets(1, 1)}
    assert cells == {(0, 0), (0, 1), (1, 0), (1, 1)}
    cells = {tuple(x) for x in optimal.strict_touch_offsets(0, 3)}
    assert cells == {(0, 0), (0, 1), (0, 2), (0, 3)}
    # (0,0)->(2,2) passes exactly through the corners (0.5, 0.5) and (1.5, 1.5).
    cells = {tuple(x) for x in optimal.strict_touch_offsets(2, 2)}
    assert cells == {(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)}


# ---------------------------------------------------------------------------
# Cross-checks against the slow references


def test_strict_clear_matches_reference_on_random_segments():
    rng = np.random.default_rng(5)
    blocked = rng.random((9, 9)) < 0.25
    starts = rng.integers(0, 9, size=(300, 2))
    ends = rng.integers(0, 9, size=(300, 2))
    ours = optimal.strict_clear(blocked, starts, ends)
    ref = [_ref_strict_clear(blocked, a, b) for a, b in zip(starts, ends)]
    assert ours.tolist() == ref
    assert 0 < ours.sum() < len(ours)


def test_strict_clear_matches_core_line_of_sight():
    los = pytest.importorskip('aaco_planner.core.line_of_sight')
    rng = np.random.default_rng(6)
    blocked = rng.random((25, 25)) < 0.2
    starts = rng.integers(0, 25, size=(2000, 2))
    ends = rng.integers(0, 25, size=(2000, 2))
    ours = optimal.strict_clear(blocked, starts, ends)
    assert np.array_equal(ours, los.segments_clear(blocked, starts, ends))


def test_any_angle_clear_matches_reference_on_random_segments():
    rng = np.random.default_rng(7)
    blocked = rng.random((7, 7)) < 0.3
    # Endpoints on centres and corners (doubled coordinates -1..13).
    p2 = rng.integers(-1, 14, size=(300, 2))
    q2 = rng.integers(-1, 14, size=(300, 2))
    keep = np.any(p2 != q2, axis=1)
    p2, q2 = p2[keep], q2[keep]
    ours = optimal.any_angle_clear(blocked, p2, q2)
    ref = [_ref_any_angle_clear(blocked, [Fraction(int(v), 2) for v in a],
                                [Fraction(int(v), 2) for v in b]) for a, b in zip(p2, q2)]
    assert ours.tolist() == ref
    assert 0 < ours.sum() < len(ours)


def test_cell_centre_optimum_matches_brute_force():
    for blocked in _random_small_maps(6, 6, 0.3, seed=8):
        start, goal = (0, 0), (5, 5)
        assert optimal.cell_centre_optimum(blocked, start, goal) == \
            pytest.approx(_ref_cell_centre(blocked, start, goal))


def test_any_angle_optimum_matches_brute_force():
    for blocked in _random_small_maps(5, 5, 0.3, seed=9):
        start, goal = (0, 0), (4, 4)
        ref = _ref_any_angle(blocked, start, goal)
        assert optimal.any_angle_optimum(blocked, start, goal) == pytest.approx(ref)


def test_limits_are_ordered_on_paper_maps():
    for pm in bmaps.paper_maps('20x20', 3):
        octile = optimal.octile_length(pm.blocked, pm.start, pm.goal)
        centre = optimal.cell_centre_optimum(pm.blocked, pm.start, pm.goal)
        any_angle = optimal.any_angle_optimum(pm.blocked, pm.start, pm.goal, octile)
        euclid = math.dist(pm.start, pm.goal)
        assert euclid <= any_angle <= centre + 1e-9 <= octile + 2e-9
        assert any_angle == pytest.approx(
            optimal.any_angle_optimum(pm.blocked, pm.start, pm.goal))


# ---------------------------------------------------------------------------
# Map generator


def test_paper_maps_have_the_stated_size_count_and_connectivity():
    for family, fam in bmaps.FAMILIES.items():
        maps = bmaps.paper_maps(family, 4)
        assert len(maps) == 4
        for pm in maps:
            assert pm.blocked.shape == (fam.size, fam.size)
            assert int(pm.blocked.sum()) == fam.obstacle_count
            assert not pm.blocked[pm.start] and not pm.blocked[pm.goal]
            assert bmaps.reachable(pm.blocked, pm.start)[pm.goal]
            assert math.isfinite(optimal.octile_length(pm.blocked, pm.start, pm.goal))
    assert bmaps.FAMILIES['30x30'].obstacle_count == 225


def test_paper_maps_are_reproducible_and_distinct():
    a = bmaps.paper_maps('20x20', 3)
    b = bmaps.paper_maps('20x20', 3)
    for x, y in zip(a, b):
        assert np.array_equal(x.blocked, y.blocked)
    assert not np.array_equal(a[0].blocked, a[1].blocked)


def test_reachable_respects_no_corner_cutting():
    blocked = _grid(['.#', '#.'])
    assert not bmaps.reachable(blocked, (0, 0))[1, 1]
    blocked = _grid(['..', '#.'])
    assert bmaps.reachable(blocked, (0, 0))[1, 1]


def test_theta_star_peer_is_clear_and_not_below_the_cell_centre_optimum():
    pytest.importorskip('aaco_planner.core.line_of_sight')
    from benchmarks import peers
    for pm in bmaps.paper_maps('30x30', 2):
        points = peers.theta_star(pm.blocked, pm.start, pm.goal)
        stats = peers.polyline_stats(pm.blocked, points, pm.start, pm.goal)
        assert stats.endpoints_ok and stats.bad_steps == 0
        centre = optimal.cell_centre_optimum(pm.blocked, pm.start, pm.goal)
        assert centre - 1e-9 <= stats.length_cells <= optimal.octile_length(
            pm.blocked, pm.start, pm.goal) + 1e-9
    cells = np.array([(0, 0), (1, 1), (1, 2)])
    stats = peers.path_stats(_grid(['.#.', '...']), cells, (0, 0), (1, 2))
    assert stats.corner_cuts == 1 and stats.bad_steps == 0
