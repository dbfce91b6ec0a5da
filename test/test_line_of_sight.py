"""Tests of aaco_planner.core.line_of_sight against an exact rational brute force."""

from __future__ import annotations

from fractions import Fraction
import itertools

import numpy as np
import pytest

from aaco_planner.core.line_of_sight import (segment_is_clear, segments_clear,
                                             segments_clear_sampled, touched_cells)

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
