"""
Tests of aaco_planner.core.line_of_sight.

Against an exact rational brute force, and against the numpy implementations
the package used before its kernels were compiled (``oracle_los``).
"""

from __future__ import annotations

from fractions import Fraction
import itertools
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import oracle_los
import pytest

from aaco_planner.core.line_of_sight import (blocked_square, clear_run, coarse_blocker,
                                             exact_blocker, MIN_SAMPLE_STEP, NO_CLEAR_RUN,
                                             segment_cost_within, segment_is_clear, segments_clear,
                                             segments_clear_sampled, segments_cost, touched_cells,
                                             touches)

HALF = Fraction(1, 2)


def segment_touches_cell(a, b, cell) -> bool:
    """
    Return True when the segment a-b meets the closed unit square of ``cell`` (exact).

    Points are ``(row, col)``; the square of cell ``(r, c)`` is
    ``[r - 1/2, r + 1/2] x [c - 1/2, c + 1/2]``.  Liang-Barsky clipping in rationals.
    """
    t_lo, t_hi = Fraction(0), Fraction(1)
    for axis in (0, 1):
        p0 = Fraction(a[axis])
        d = Fraction(b[axis]) - p0
        lo, hi = cell[axis] - HALF, cell[axis] + HALF
        if d == 0:
            if not lo <= p0 <= hi:
                return False
            continue
        t0, t1 = (lo - p0) / d, (hi - p0) / d
        if t0 > t1:
            t0, t1 = t1, t0
        t_lo, t_hi = max(t_lo, t0), min(t_hi, t1)
        if t_lo > t_hi:
            return False
    return True


def brute_touched(a, b) -> set[tuple[int, int]]:
    """Every cell of the (widened) bounding box that meets the segment, decided exactly."""
    r_lo, r_hi = sorted((a[0], b[0]))
    c_lo, c_hi = sorted((a[1], b[1]))
    dr, dc = b[0] - a[0], b[1] - a[1]
    norm = max(abs(dr) + abs(dc), 1)
    out = set()
    for r in range(r_lo - 1, r_hi + 2):
        for c in range(c_lo - 1, c_hi + 2):
            # Cheap float pre-filter (a cell meeting the line is within 0.71 of it,
            # and |cross| / (|dr| + |dc|) <= distance); the rational test decides.
            if abs((r - a[0]) * dc - (c - a[1]) * dr) > 0.75 * 1.5 * norm:
                continue
            if segment_touches_cell(a, b, (r, c)):
                out.add((r, c))
    return out


def brute_clear(blocked, a, b) -> bool:
    height, width = blocked.shape
    for r, c in brute_touched(a, b):
        if not (0 <= r < height and 0 <= c < width) or blocked[r, c]:
            return False
    return True


def _random_case(rng, size_max=12, density=0.25):
    height, width = rng.integers(1, size_max + 1, size=2)
    blocked = rng.random((height, width)) < density
    k = 60
    starts = np.stack([rng.integers(0, height, k), rng.integers(0, width, k)], axis=1)
    ends = np.stack([rng.integers(0, height, k), rng.integers(0, width, k)], axis=1)
    return blocked, starts, ends


def test_brute_force_sanity():
    # Hand-worked cases: the diagonal through a shared corner touches all four cells;
    # a segment along row 0 touches row 0 only; row = col / 4 meets the row boundary
    # 1/2 at col 2 (cells (0, 2) and (1, 2)) and (1, 1) nowhere; row = col / 3 meets
    # the corner (1/2, 3/2) of (1, 1).
    assert brute_touched((0, 0), (1, 1)) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    assert brute_touched((0, 0), (0, 3)) == {(0, 0), (0, 1), (0, 2), (0, 3)}
    assert brute_touched((0, 0), (1, 4)) == {(0, 0), (0, 1), (0, 2), (1, 2), (1, 3), (1, 4)}
    assert (1, 1) in brute_touched((0, 0), (1, 3))
    assert (0, 3) not in brute_touched((0, 0), (1, 3))


@pytest.mark.parametrize('seed', range(15))
def test_exact_matches_rational_brute_force(seed):
    rng = np.random.default_rng(seed)
    blocked, starts, ends = _random_case(rng)
    got = segments_clear(blocked, starts, ends)
    assert got.shape == (len(starts),) and got.dtype == bool
    for i, (a, b) in enumerate(zip(starts.tolist(), ends.tolist())):
        expected = brute_clear(blocked, a, b)
        assert bool(got[i]) == expected, (a, b)
        assert segment_is_clear(blocked, a, b) == expected


@pytest.mark.parametrize('seed', range(6))
def test_touched_cells_equal_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    for _ in range(80):
        a = tuple(int(v) for v in rng.integers(-20, 21, size=2))
        b = tuple(int(v) for v in rng.integers(-20, 21, size=2))
        got = {tuple(c) for c in touched_cells(a, b).tolist()}
        assert got == brute_touched(a, b), (a, b)


def test_touched_cells_all_small_directions():
    for dr, dc in itertools.product(range(-5, 6), repeat=2):
        got = {tuple(c) for c in touched_cells((0, 0), (dr, dc)).tolist()}
        assert got == brute_touched((0, 0), (dr, dc)), (dr, dc)


def test_long_segments():
    rng = np.random.default_rng(7)
    blocked = rng.random((300, 300)) < 0.0005
    starts = rng.integers(0, 300, size=(40, 2))
    ends = rng.integers(0, 300, size=(40, 2))
    got = segments_clear(blocked, starts, ends)
    for i in range(40):
        a, b = starts[i].tolist(), ends[i].tolist()
        assert bool(got[i]) == brute_clear(blocked, a, b), (a, b)
    assert 0 < got.sum() < 40


def test_corner_contact_counts():
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    # A diagonal squeezing between two blocked side cells is blocked.
    assert not segment_is_clear(blocked, (0, 0), (1, 1))
    assert not segment_is_clear(blocked, (1, 1), (0, 0))
    # Even one side cell touched only at its corner blocks it.
    one = np.zeros((2, 2), dtype=bool)
    one[0, 1] = True
    assert not segment_is_clear(one, (0, 0), (1, 1))
    assert segment_is_clear(np.zeros((2, 2), bool), (0, 0), (1, 1))


def test_corner_contact_on_a_longer_segment():
    # (0, 0) -> (2, 2) passes the corners at (0.5, 0.5) and (1.5, 1.5).
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[2, 1] = True
    assert not segment_is_clear(blocked, (0, 0), (2, 2))
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[2, 0] = True                      # far from the diagonal
    assert segment_is_clear(blocked, (0, 0), (2, 2))


def test_clipped_cell_blocks():
    # (0, 0) -> (1, 3): every cell the rational brute force finds blocks; the others do not.
    for cell in brute_touched((0, 0), (1, 3)):
        blocked = np.zeros((2, 4), dtype=bool)
        blocked[cell] = True
        assert not segment_is_clear(blocked, (0, 0), (1, 3)), cell
    for cell in {(0, 3), (1, 0)} - brute_touched((0, 0), (1, 3)):
        blocked = np.zeros((2, 4), dtype=bool)
        blocked[cell] = True
        assert segment_is_clear(blocked, (0, 0), (1, 3)), cell


def test_endpoints_and_points():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    assert not segment_is_clear(blocked, (1, 1), (1, 1))
    assert segment_is_clear(blocked, (0, 0), (0, 0))
    assert not segment_is_clear(blocked, (1, 1), (0, 0))


def test_outside_cells_count_as_blocked():
    blocked = np.zeros((3, 3), dtype=bool)
    assert not segment_is_clear(blocked, (0, 0), (0, 3))
    assert not segments_clear(blocked, [(-1, 0)], [(2, 2)])[0]


def test_empty_batch_and_shapes():
    blocked = np.zeros((3, 3), dtype=bool)
    assert segments_clear(blocked, np.zeros((0, 2), int), np.zeros((0, 2), int)).shape == (0,)
    assert segments_clear_sampled(blocked, np.zeros((0, 2), int),
                                  np.zeros((0, 2), int)).shape == (0,)


def test_read_only_inputs_not_mutated():
    rng = np.random.default_rng(2)
    blocked, starts, ends = _random_case(rng)
    for arr in (blocked, starts, ends):
        arr.setflags(write=False)
    copies = [blocked.copy(), starts.copy(), ends.copy()]
    first = segments_clear(blocked, starts, ends)
    segments_clear_sampled(blocked, starts, ends, 0.5)
    assert np.array_equal(first, segments_clear(blocked, starts, ends))
    for arr, before in zip((blocked, starts, ends), copies):
        assert np.array_equal(arr, before)


# ---------------------------------------------------------------------------
# The paper's sampled test


def _find_sampled_miss(step: float):
    rng = np.random.default_rng(11)
    for _ in range(400):
        blocked, starts, ends = _random_case(rng, size_max=20, density=0.2)
        exact = segments_clear(blocked, starts, ends)
        sampled = segments_clear_sampled(blocked, starts, ends, step)
        misses = np.flatnonzero(sampled & ~exact)
        if len(misses):
            i = int(misses[0])
            return blocked, starts[i].tolist(), ends[i].tolist()
    return None


@pytest.mark.parametrize('step', [0.5, 0.25])
def test_sampled_can_miss_a_clipped_cell_exact_never(step):
    found = _find_sampled_miss(step)
    assert found is not None, 'no sampled miss found'
    blocked, a, b = found
    assert bool(segments_clear_sampled(blocked, [a], [b], step)[0])
    assert not brute_clear(blocked, a, b)
    assert not segment_is_clear(blocked, a, b)


def test_sampled_diagonal_gap_is_missed():
    # A diagonal squeezing between two blocked side cells: the samples land on
    # (0, 0), (0.5, 0.5) -> cell (1, 1) by rounding, and (1, 1); both side cells are skipped.
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    assert bool(segments_clear_sampled(blocked, [(0, 0)], [(1, 1)], 0.5)[0])
    assert not segment_is_clear(blocked, (0, 0), (1, 1))


@pytest.mark.parametrize('seed', range(5))
def test_sampled_checks_its_samples(seed):
    """Whatever the sampled test calls blocked has a blocked sample; it never flags free cells."""
    rng = np.random.default_rng(50 + seed)
    blocked, starts, ends = _random_case(rng)
    step = 0.5
    got = segments_clear_sampled(blocked, starts, ends, step)
    height, width = blocked.shape
    for i in range(len(starts)):
        a, b = starts[i].astype(float), ends[i].astype(float)
        m = max(int(np.ceil(np.hypot(*(b - a)) / step)), 1)
        hit = False
        for k in range(m + 1):
            p = a + (k / m) * (b - a)
            r, c = (int(np.floor(v + 0.5)) for v in p)
            if not (0 <= r < height and 0 <= c < width) or blocked[r, c]:
                hit = True
        assert bool(got[i]) == (not hit)
        # Samples lie on the segment, so a sampled "blocked" is also an exact "blocked".
        if hit:
            assert not brute_clear(blocked, starts[i].tolist(), ends[i].tolist())


@pytest.mark.parametrize('step', [0.0, -1.0, float('nan'), float('inf')])
def test_sampled_bad_step(step):
    with pytest.raises(ValueError, match='step'):
        segments_clear_sampled(np.zeros((2, 2), bool), [(0, 0)], [(1, 1)], step)


def test_sampled_tiny_step_never_walks_through_a_wall():
    blocked = np.zeros((1, 5), dtype=bool)
    blocked[0, 2] = True
    try:
        clear = bool(segments_clear_sampled(blocked, [(0, 0)], [(0, 4)], 1e-300)[0])
    except ValueError:
        return       # refusing the step is fine too
    assert not clear


def test_sampled_small_step_sees_a_wall():
    blocked = np.zeros((1, 5), dtype=bool)
    blocked[0, 2] = True
    for step in (10.0, 4.0):
        assert bool(segments_clear_sampled(blocked, [(0, 0)], [(0, 4)], step)[0])
    for step in (2.0, 0.5, 0.01):
        assert not bool(segments_clear_sampled(blocked, [(0, 0)], [(0, 4)], step)[0])


# ---------------------------------------------------------------------------
# The compiled tests agree with the numpy oracles


def _oracle_case(rng, size_max=40, k=300):
    height, width = (int(v) for v in rng.integers(1, size_max + 1, size=2))
    blocked = rng.random((height, width)) < rng.random() * 0.4
    # Endpoints a little outside the grid too: outside cells count as blocked.
    starts = np.stack([rng.integers(-2, height + 2, k), rng.integers(-2, width + 2, k)], axis=1)
    ends = np.stack([rng.integers(-2, height + 2, k), rng.integers(-2, width + 2, k)], axis=1)
    return blocked, starts, ends


@pytest.mark.parametrize('seed', range(40))
def test_exact_equals_oracle(seed):
    blocked, starts, ends = _oracle_case(np.random.default_rng(1000 + seed))
    got = segments_clear(blocked, starts, ends)
    want = oracle_los.segments_clear(blocked, starts, ends)
    assert np.array_equal(got, want)


@pytest.mark.parametrize('seed', range(40))
@pytest.mark.parametrize('step', [0.5, 0.25, 1.0, 2.0, 0.37, MIN_SAMPLE_STEP])
def test_sampled_equals_oracle(seed, step):
    blocked, starts, ends = _oracle_case(np.random.default_rng(2000 + seed), k=100)
    got = segments_clear_sampled(blocked, starts, ends, step)
    assert np.array_equal(got, oracle_los.segments_clear_sampled(blocked, starts, ends, step))


def test_oracles_agree_on_long_segments():
    rng = np.random.default_rng(9)
    blocked = rng.random((400, 500)) < 0.001
    starts = np.stack([rng.integers(0, 400, 500), rng.integers(0, 500, 500)], axis=1)
    ends = np.stack([rng.integers(0, 400, 500), rng.integers(0, 500, 500)], axis=1)
    want = oracle_los.segments_clear(blocked, starts, ends)
    assert 50 < want.sum() < 450                 # both verdicts, plenty of each
    assert np.array_equal(segments_clear(blocked, starts, ends), want)
    assert np.array_equal(segments_clear_sampled(blocked, starts, ends, 0.5),
                          oracle_los.segments_clear_sampled(blocked, starts, ends, 0.5))


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_hypothesis_exact_and_sampled_equal_oracle(data):
    height = data.draw(st.integers(1, 12))
    width = data.draw(st.integers(1, 12))
    cells = data.draw(st.lists(st.booleans(), min_size=height * width,
                               max_size=height * width))
    blocked = np.array(cells, dtype=bool).reshape(height, width)
    point = st.tuples(st.integers(-1, height), st.integers(-1, width))
    pairs = data.draw(st.lists(st.tuples(point, point), min_size=1, max_size=20))
    starts = np.array([a for a, _ in pairs])
    ends = np.array([b for _, b in pairs])
    step = data.draw(st.sampled_from([0.5, 0.25, 1.0, 3.0]))
    assert np.array_equal(segments_clear(blocked, starts, ends),
                          oracle_los.segments_clear(blocked, starts, ends))
    assert np.array_equal(segments_clear_sampled(blocked, starts, ends, step),
                          oracle_los.segments_clear_sampled(blocked, starts, ends, step))
    for a, b in pairs:
        assert np.array_equal(touched_cells(a, b), oracle_los.touched_cells(a, b))


def test_oracle_agrees_on_hand_worked_cases():
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    for test in (segments_clear, oracle_los.segments_clear):
        assert not test(blocked, [(0, 0)], [(1, 1)])[0]
    for test in (segments_clear_sampled, oracle_los.segments_clear_sampled):
        assert test(blocked, [(0, 0)], [(1, 1)], 0.5)[0]
    assert touched_cells((0, 0), (1, 4)).tolist() == oracle_los.touched_cells(
        (0, 0), (1, 4)).tolist() == [[0, 0], [0, 1], [0, 2], [1, 2], [1, 3], [1, 4]]


# ---------------------------------------------------------------------------
# The kernels' building blocks


def test_exact_blocker_names_a_touched_blocked_cell():
    rng = np.random.default_rng(4)
    for _ in range(300):
        blocked, starts, ends = _oracle_case(rng, size_max=15, k=1)
        (r0, c0), (r1, c1) = starts[0].tolist(), ends[0].tolist()
        found, row, col = exact_blocker(blocked, r0, c0, r1, c1)
        assert found == (not brute_clear(blocked, (r0, c0), (r1, c1)))
        if found:
            assert (row, col) in brute_touched((r0, c0), (r1, c1))
            inside = 0 <= row < blocked.shape[0] and 0 <= col < blocked.shape[1]
            assert not inside or blocked[row, col]


@pytest.mark.parametrize('half', [0, 1, 3])
def test_touches_a_square_equals_touching_one_of_its_cells(half):
    rng = np.random.default_rng(5 + half)
    for _ in range(400):
        a = tuple(int(v) for v in rng.integers(-8, 9, size=2))
        b = tuple(int(v) for v in rng.integers(-8, 9, size=2))
        row, col = (int(v) for v in rng.integers(-8, 9, size=2))
        square = {(row + i, col + j) for i in range(-half, half + 1)
                  for j in range(-half, half + 1)}
        expected = bool(square & brute_touched(a, b))
        assert touches(a[0], a[1], b[0], b[1], row, col, half) == expected, (a, b, row, col)
        assert touches(b[0], b[1], a[0], a[1], row, col, half) == expected


def test_coarse_blocker_hits_are_exact_hits():
    rng = np.random.default_rng(6)
    hits = 0
    for _ in range(400):
        blocked, starts, ends = _oracle_case(rng, size_max=30, k=1)
        (r0, c0), (r1, c1) = starts[0].tolist(), ends[0].tolist()
        found, row, col = coarse_blocker(blocked, r0, c0, r1, c1, 2.0)
        if found:
            hits += 1
            assert (row, col) in brute_touched((r0, c0), (r1, c1))
            assert not brute_clear(blocked, (r0, c0), (r1, c1))
    assert hits > 50


def test_blocked_square():
    blocked = np.zeros((12, 12), dtype=bool)
    blocked[2:9, 3:10] = True                       # 7 x 7 block centred on (5, 6)
    assert blocked_square(blocked, 5, 6, 10) == 3
    assert blocked_square(blocked, 5, 6, 2) == 2
    assert blocked_square(blocked, 2, 3, 10) == 0
    blocked[5, 9] = False
    assert blocked_square(blocked, 5, 6, 10) == 2


# ---------------------------------------------------------------------------
# Cost integrals


def _chord_fraction(a, b, cell) -> Fraction:
    """Return the fraction of a-b inside the closed square of ``cell`` (Liang-Barsky)."""
    t_lo, t_hi = Fraction(0), Fraction(1)
    for axis in (0, 1):
        p0 = Fraction(a[axis])
        d = Fraction(b[axis]) - p0
        lo, hi = cell[axis] - HALF, cell[axis] + HALF
        if d == 0:
            if not lo <= p0 <= hi:
                return Fraction(0)
            continue
        t0, t1 = sorted(((lo - p0) / d, (hi - p0) / d))
        t_lo, t_hi = max(t_lo, t0), min(t_hi, t1)
        if t_lo >= t_hi:
            return Fraction(0)
    return t_hi - t_lo


def brute_cost(cost, a, b) -> float:
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    total = 0.0
    for cell in brute_touched(a, b):
        total += float(_chord_fraction(a, b, cell)) * length * float(cost[cell])
    return total


@pytest.mark.parametrize('seed', range(10))
def test_segments_cost_equals_chord_brute_force(seed):
    rng = np.random.default_rng(300 + seed)
    height, width = (int(v) for v in rng.integers(1, 14, size=2))
    cost = rng.random((height, width)).astype(np.float32)
    starts = np.stack([rng.integers(0, height, 60), rng.integers(0, width, 60)], axis=1)
    ends = np.stack([rng.integers(0, height, 60), rng.integers(0, width, 60)], axis=1)
    got = segments_cost(cost, starts, ends)
    assert got.dtype == np.float64 and got.shape == (60,)
    for k in range(60):
        a, b = tuple(starts[k].tolist()), tuple(ends[k].tolist())
        assert got[k] == pytest.approx(brute_cost(cost, a, b), rel=1e-9, abs=1e-9), (a, b)


def test_segments_cost_of_ones_is_the_length():
    rng = np.random.default_rng(8)
    ones = np.ones((50, 60), dtype=np.float32)
    starts = rng.integers(0, 50, size=(200, 2)) % (50, 60)
    ends = rng.integers(0, 60, size=(200, 2)) % (50, 60)
    lengths = np.hypot(*(ends - starts).T.astype(float))
    assert np.allclose(segments_cost(ones, starts, ends), lengths, rtol=1e-12, atol=1e-12)


def test_segments_cost_hand_worked():
    cost = np.zeros((3, 3), dtype=np.float32)
    cost[0, 1] = cost[1, 0] = 0.5            # met only at corners by the main diagonal
    assert segments_cost(cost, [(0, 0)], [(2, 2)])[0] == 0.0
    cost[1, 1] = 0.25                        # crossed for a whole diagonal: sqrt(2)
    assert segments_cost(cost, [(0, 0)], [(2, 2)])[0] == pytest.approx(0.25 * math.sqrt(2))
    row = np.zeros((1, 4), dtype=np.float32)
    row[0, 0] = 0.5
    row[0, 3] = 0.75                         # half cells at either end
    assert segments_cost(row, [(0, 0)], [(0, 3)])[0] == pytest.approx(0.25 + 0.375)
    assert segments_cost(row, [(0, 2)], [(0, 2)])[0] == 0.0
    assert math.isinf(segments_cost(row, [(0, 0)], [(0, 4)])[0])
    assert segments_cost(row, np.zeros((0, 2), int), np.zeros((0, 2), int)).shape == (0,)


def test_segments_cost_is_symmetric_and_additive_along_a_line():
    rng = np.random.default_rng(12)
    cost = rng.random((30, 30)).astype(np.float32)
    for _ in range(100):
        a = rng.integers(0, 10, size=2)
        step = rng.integers(-3, 4, size=2)
        b, c = a + 3 * step + 10, a + 6 * step + 10    # a + 10, b, c on one line
        a = a + 10
        ab, bc, ac = segments_cost(cost, [a, b, a], [b, c, c])
        assert ac == pytest.approx(ab + bc, rel=1e-9, abs=1e-9)
        assert segments_cost(cost, [c], [a])[0] == pytest.approx(ac, rel=1e-9, abs=1e-9)


def _banded(seed: int, size: int = 120):
    # Blocked racks with cost bands around them and wide cost-free aisles, like a warehouse.
    rng = np.random.default_rng(seed)
    blocked = np.zeros((size, size), dtype=bool)
    for _ in range(12):
        r, c = rng.integers(0, size - 10, size=2)
        blocked[r:r + rng.integers(2, 10), c:c + rng.integers(2, 10)] = True
    from aaco_planner.core.costs import distance_to_obstacles
    dist = distance_to_obstacles(blocked)
    cost = np.where((dist > 0) & (dist < 6), np.exp(-0.4 * dist), 0.0).astype(np.float32)
    return blocked, cost


@pytest.mark.parametrize('seed', range(4))
def test_clear_run_is_the_chessboard_distance_to_a_costly_cell(seed):
    blocked, cost = _banded(seed, 60)
    run = clear_run(blocked, cost)
    costly = np.argwhere(blocked | (cost > 0))
    height, width = blocked.shape
    for r in range(height):
        for c in range(width):
            # Outside the grid counts as costly: the nearest outside cell is one past an edge.
            edge = min(r + 1, c + 1, height - r, width - c)
            near = np.abs(costly - (r, c)).max(axis=1).min() if len(costly) else edge
            assert run[r, c] == min(near, edge, 255)


@pytest.mark.parametrize('seed', range(3))
def test_cost_walk_jumping_on_the_clear_run_gives_the_same_bits(seed):
    blocked, cost = _banded(seed)
    run = clear_run(blocked, cost)
    assert run.max() >= 8                                  # long jumps are taken
    rng = np.random.default_rng(seed)
    for _ in range(3000):
        r0, c0, r1, c1 = (int(v) for v in rng.integers(0, blocked.shape[0], size=4))
        for check in (np.bool_(False), np.bool_(True)):
            for limit in (np.inf, float(rng.random() * 3.0)):
                plain = segment_cost_within(cost, blocked, check, r0, c0, r1, c1, limit,
                                            NO_CLEAR_RUN)
                jumped = segment_cost_within(cost, blocked, check, r0, c0, r1, c1, limit, run)
                assert plain == jumped, (r0, c0, r1, c1, check, limit)


def test_mismatched_shapes_refused():
    with pytest.raises(ValueError, match='shape'):
        segments_clear(np.zeros((3, 3), bool), [(0, 0), (1, 1)], [(2, 2)])


def test_read_only_grids_copied_once_and_never_stale():
    from aaco_planner.core.grid import GridMap
    from aaco_planner.core.line_of_sight import kernel_array
    grid = GridMap(np.zeros((100, 100), dtype=bool))
    first = kernel_array(grid.blocked, np.bool_)
    assert first is not grid.blocked and first.flags.writeable
    assert kernel_array(grid.blocked, np.bool_) is first         # reused, not copied again
    base = np.zeros((100, 100), dtype=bool)
    view = base.view()
    view.setflags(write=False)
    assert segment_is_clear(view, (0, 0), (99, 99))
    base[50, 50] = True                                         # the view sees it
    assert not segment_is_clear(view, (0, 0), (99, 99))
    writable = np.zeros((100, 100), dtype=bool)
    assert kernel_array(writable, np.bool_) is writable
