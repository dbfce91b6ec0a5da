"""Tests of aaco_planner.core.astar: Moving AI optima, corner rule, a Dijkstra oracle."""

from __future__ import annotations

import heapq
import math
import time

import numpy as np
import pytest

from aaco_planner.core.astar import astar, NEIGHBOUR_OFFSETS, path_length, STEP_COSTS
from aaco_planner.core.errors import NoPathError, PlanningError
from aaco_planner.core.maps import missing_maps_reason, third_party_maps_dir

MOVINGAI = third_party_maps_dir() / 'movingai'
SCEN_FILES = sorted(MOVINGAI.glob('*.scen')) if MOVINGAI.is_dir() else []
NO_MOVINGAI = missing_maps_reason('movingai')
SQRT2 = math.sqrt(2.0)


def dijkstra(blocked: np.ndarray, start, goal, connectivity: int = 8) -> float:
    """
    Return the optimum over 8 or 16 moves, ``inf`` when unreachable.

    A move is allowed when every cell it touches is free: for 8 moves that is
    the no-corner-cutting rule, for 16 each knight move's two crossed cells.
    """
    from aaco_planner.core.line_of_sight import touched_cells

    reach = 1 if connectivity == 8 else 2
    moves = [(dr, dc) for dr in range(-reach, reach + 1) for dc in range(-reach, reach + 1)
             if (dr or dc) and math.gcd(abs(dr), abs(dc)) == 1]
    assert len(moves) == connectivity
    touched = {move: touched_cells((0, 0), move) for move in moves}
    height, width = blocked.shape
    dist = {tuple(start): 0.0}
    heap = [(0.0, tuple(start))]
    done = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        if (r, c) == tuple(goal):
            return d
        for dr, dc in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < height and 0 <= nc < width):
                continue
            if any(blocked[r + tr, c + tc] for tr, tc in touched[(dr, dc)]):
                continue
            nd = d + math.hypot(dr, dc)
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf


def assert_valid_path(blocked, cells, start, goal, length):
    cells = np.asarray(cells)
    assert cells.ndim == 2 and cells.shape[1] == 2
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    assert not blocked[cells[:, 0], cells[:, 1]].any()
    steps = np.diff(cells, axis=0)
    assert np.all(np.abs(steps).max(axis=1) == 1), 'not 8-connected'
    for (r, c), (dr, dc) in zip(cells[:-1], steps):
        if dr and dc:
            assert not blocked[r + dr, c] and not blocked[r, c + dc], 'corner cut'
    assert len({tuple(p) for p in cells.tolist()}) == len(cells), 'repeated cell'
    assert length == pytest.approx(path_length(cells), abs=1e-9)


def test_tables():
    assert NEIGHBOUR_OFFSETS.shape == (8, 2)
    assert {tuple(o) for o in NEIGHBOUR_OFFSETS.tolist()} == {
        (dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc}
    assert np.allclose(STEP_COSTS, np.hypot(*NEIGHBOUR_OFFSETS.T))


def test_path_length():
    assert path_length(np.zeros((0, 2))) == 0.0
    assert path_length([(3, 3)]) == 0.0
    assert path_length([(0, 0), (0, 3), (4, 3)]) == 7.0
    assert path_length([(0, 0), (1, 1)]) == pytest.approx(SQRT2)


def test_open_grid_octile():
    blocked = np.zeros((6, 9), dtype=bool)
    cells, length = astar(blocked, (0, 0), (5, 8))
    assert length == pytest.approx(5 * SQRT2 + 3)
    assert_valid_path(blocked, cells, (0, 0), (5, 8), length)


def test_start_equals_goal():
    cells, length = astar(np.zeros((3, 3), bool), (1, 1), (1, 1))
    assert cells.tolist() == [[1, 1]] and length == 0.0


def test_no_corner_cutting_through_diagonal_gap():
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    with pytest.raises(NoPathError):
        astar(blocked, (0, 0), (1, 1))


def test_no_corner_cutting_around_one_block():
    blocked = np.zeros((2, 2), dtype=bool)
    blocked[0, 1] = True
    cells, length = astar(blocked, (0, 0), (1, 1))
    assert length == pytest.approx(2.0)
    assert cells.tolist() == [[0, 0], [1, 0], [1, 1]]


def test_no_path_error():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[:, 2] = True
    with pytest.raises(NoPathError) as info:
        astar(blocked, (0, 0), (4, 4))
    assert isinstance(info.value, PlanningError) and info.value.code == 'no_path'
    assert '(0, 0)' in str(info.value) and '(4, 4)' in str(info.value)


def test_blocked_endpoints_raise():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 0] = True
    with pytest.raises(NoPathError):
        astar(blocked, (0, 0), (2, 2))
    with pytest.raises(NoPathError):
        astar(blocked, (2, 2), (0, 0))


def test_deadline_in_the_past():
    # A long serpentine forces far more than 4096 expansions.
    blocked = np.zeros((120, 120), dtype=bool)
    blocked[1::4, :-1] = True
    blocked[3::4, 1:] = True
    with pytest.raises(NoPathError, match='time'):
        astar(blocked, (0, 0), (119, 0), deadline=time.perf_counter() - 1.0)
    cells, length = astar(blocked, (0, 0), (119, 0))
    assert length > 119 * 30


@pytest.mark.parametrize('seed, connectivity',
                         [(seed, 8) for seed in range(40)]
                         + [(100 + seed, 16) for seed in range(15)])
def test_optimal_against_dijkstra(seed, connectivity):
    """The cost is optimal; cells are a valid 8-connected path; 16 moves are never worse."""
    rng = np.random.default_rng(seed)
    height, width = rng.integers(2, 20, size=2)
    blocked = rng.random((height, width)) < rng.uniform(0.0, 0.45)
    free = np.argwhere(~blocked)
    if len(free) < 2:
        pytest.skip('no free cells')
    for _ in range(6):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2))
        best = dijkstra(blocked, s, g, connectivity)
        if math.isinf(best):
            # 16-connected reachability is 8-connected reachability.
            assert math.isinf(dijkstra(blocked, s, g))
            with pytest.raises(NoPathError):
                astar(blocked, s, g, connectivity=connectivity)
            continue
        cells, cost = astar(blocked, s, g, connectivity=connectivity)
        assert cost == pytest.approx(best, abs=1e-9)
        assert_valid_path(blocked, cells, s, g, path_length(cells))
        if connectivity == 8:
            assert cost == pytest.approx(path_length(cells), abs=1e-9)
        else:
            assert cost <= dijkstra(blocked, s, g) + 1e-9
            assert cost <= path_length(cells) + 1e-9


def test_read_only_input_not_mutated():
    rng = np.random.default_rng(4)
    blocked = rng.random((15, 15)) < 0.2
    blocked[0, 0] = blocked[14, 14] = False
    before = blocked.copy()
    blocked.setflags(write=False)
    try:
        cells, length = astar(blocked, (0, 0), (14, 14))
    except NoPathError:
        pytest.fail('seeded map should be connected')
    assert np.array_equal(blocked, before)
    assert length == pytest.approx(dijkstra(before, (0, 0), (14, 14)))
    start, goal = np.array([0, 0]), np.array([14, 14])
    astar(blocked, tuple(start), tuple(goal))
    assert start.tolist() == [0, 0] and goal.tolist() == [14, 14]


def test_deterministic():
    rng = np.random.default_rng(9)
    blocked = rng.random((25, 25)) < 0.25
    blocked[0, 0] = blocked[24, 24] = False
    try:
        first = astar(blocked, (0, 0), (24, 24))
    except NoPathError:
        pytest.skip('not connected')
    second = astar(blocked, (0, 0), (24, 24))
    assert np.array_equal(first[0], second[0]) and first[1] == second[1]


@pytest.mark.skipif(not SCEN_FILES, reason=str(NO_MOVINGAI or f'no .scen in {MOVINGAI}'))
@pytest.mark.parametrize('scen', SCEN_FILES, ids=lambda p: p.name)
def test_movingai_scenarios(scen):
    from aaco_planner.core.maps import load_movingai_map, load_movingai_scenarios
    scenarios = load_movingai_scenarios(scen)
    assert scenarios
    grid = load_movingai_map(MOVINGAI / scenarios[0].map_name)
    blocked = grid.blocked
    bad = []
    for s in scenarios:
        assert (s.height, s.width) == grid.shape
        start, goal = (s.start_y, s.start_x), (s.goal_y, s.goal_x)
        cells, length = astar(blocked, start, goal)
        if abs(length - s.optimal_length) > 1e-6:
            bad.append((start, goal, length, s.optimal_length))
        assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert not bad, f'{len(bad)} of {len(scenarios)} lengths differ, e.g. {bad[:3]}'
    # Path validity on a sample (the full check is slower than the search).
    for s in scenarios[::25]:
        start, goal = (s.start_y, s.start_x), (s.goal_y, s.goal_x)
        cells, length = astar(blocked, start, goal)
        assert_valid_path(blocked, cells, start, goal, length)


# ---------------------------------------------------------------------------
# 16-connected guide (ours)

SQRT5 = math.sqrt(5.0)


def test_16_connected_open_grid_is_knight_moves():
    cells, cost = astar(np.zeros((5, 9), bool), (0, 0), (4, 8), connectivity=16)
    assert cost == pytest.approx(4 * SQRT5)
    # Each knight move comes back as a straight and a diagonal step.
    assert len(cells) == 9 and path_length(cells) == pytest.approx(4 * (1 + SQRT2))


def test_16_connected_knight_move_squeezed_by_obstacles():
    """With both 'other' side cells blocked, a knight move becomes three straight steps."""
    blocked = np.zeros((3, 4), bool)
    blocked[0, 2] = blocked[1, 0] = True
    blocked[2, :] = True
    cells, cost = astar(blocked, (0, 0), (1, 2), connectivity=16)
    assert cost == pytest.approx(SQRT5)
    assert cells.tolist() == [[0, 0], [0, 1], [1, 1], [1, 2]]


def test_16_connected_refuses_a_knight_move_over_a_blocked_cell():
    blocked = np.zeros((2, 3), bool)
    blocked[1, 1] = True   # crossed by the move (0, 0) -> (1, 2)
    cells, cost = astar(blocked, (0, 0), (1, 2), connectivity=16)
    assert cost == pytest.approx(1 + 1 + 1)   # around through (0, 1), (0, 2)
    assert cells.tolist() == [[0, 0], [0, 1], [0, 2], [1, 2]]


def test_connectivity_other_than_8_or_16_is_refused():
    with pytest.raises(ValueError, match='8 or 16'):
        astar(np.zeros((3, 3), bool), (0, 0), (2, 2), connectivity=4)
