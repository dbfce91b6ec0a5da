"""Tests of aaco_planner.core.astar: Moving AI optima, corner rule, the pure-Python oracles."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aaco_planner.core.astar import astar, NEIGHBOUR_OFFSETS, path_length, STEP_COSTS
from aaco_planner.core.errors import NoPathError, PlanningCancelledError, PlanningError
from aaco_planner.core.errors import PlanningTimeoutError
from third_party_maps import missing_maps_reason, third_party_maps_dir
from aaco_planner.core.stop import CANCELLED, OUT_OF_TIME, StopSignal
from oracle_search import oracle_astar, path_cost, reference_dijkstra

MOVINGAI = third_party_maps_dir() / 'movingai'
SCEN_FILES = sorted(MOVINGAI.glob('*.scen')) if MOVINGAI.is_dir() else []
NO_MOVINGAI = missing_maps_reason('movingai')
SQRT2 = math.sqrt(2.0)


def dijkstra(blocked: np.ndarray, start, goal, connectivity: int = 8, **cost) -> float:
    """Return the optimum from the plain reference Dijkstra, ``inf`` when unreachable."""
    return float(reference_dijkstra(blocked, start, connectivity=connectivity, **cost)[goal])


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
    with pytest.raises(PlanningTimeoutError, match='time'):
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
    from aaco_planner.mapfiles import load_movingai_map, load_movingai_scenarios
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


# ---------------------------------------------------------------------------
# The compiled kernel against the pure-Python oracles


def random_case(seed: int):
    """Return a random map, a random cost layer in [0, 1) and its free cells."""
    rng = np.random.default_rng(seed)
    height, width = (int(v) for v in rng.integers(2, 24, size=2))
    blocked = rng.random((height, width)) < rng.uniform(0.0, 0.4)
    cost = rng.random((height, width)).astype(np.float32) * np.float32(0.999)
    return rng, blocked, cost, np.argwhere(~blocked)


@pytest.mark.parametrize('connectivity', [8, 16])
@pytest.mark.parametrize('seed', range(25))
def test_cost_equals_the_old_astar(seed, connectivity):
    rng, blocked, _, free = random_case(1000 + seed)
    if len(free) < 2:
        pytest.skip('no free cells')
    for _ in range(6):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2))
        try:
            _, expected = oracle_astar(blocked, s, g, connectivity=connectivity)
        except NoPathError:
            with pytest.raises(NoPathError):
                astar(blocked, s, g, connectivity=connectivity)
            continue
        cells, cost = astar(blocked, s, g, connectivity=connectivity)
        assert cost == pytest.approx(expected, abs=1e-9)
        assert_valid_path(blocked, cells, s, g, path_length(cells))


@pytest.mark.parametrize('connectivity', [8, 16])
@pytest.mark.parametrize('seed', range(20))
def test_cost_layer_optimal_against_dijkstra(seed, connectivity):
    """With a cost layer the cost is the reference optimum and never below the length-only one."""
    rng, blocked, cell_cost, free = random_case(2000 + seed)
    if len(free) < 2:
        pytest.skip('no free cells')
    weight = float(rng.choice([0.5, 3.0, 10.0, 50.0]))
    for _ in range(5):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2))
        best = dijkstra(blocked, s, g, connectivity, cell_cost=cell_cost, cost_weight=weight)
        if math.isinf(best):
            with pytest.raises(NoPathError):
                astar(blocked, s, g, connectivity=connectivity, cell_cost=cell_cost,
                      cost_weight=weight)
            continue
        cells, cost = astar(blocked, s, g, connectivity=connectivity, cell_cost=cell_cost,
                            cost_weight=weight)
        assert cost == pytest.approx(best, rel=1e-9)
        assert cost >= astar(blocked, s, g, connectivity=connectivity)[1] - 1e-9
        assert_valid_path(blocked, cells, s, g, path_length(cells))
        if connectivity == 8:
            # The cells carry the cost: no hidden moves.
            assert cost == pytest.approx(path_cost(cells, cell_cost=cell_cost,
                                                   cost_weight=weight), rel=1e-9)


def test_cost_weight_zero_is_the_length_only_search():
    blocked = np.zeros((30, 40), bool)
    blocked[5:25, 10] = blocked[5:25, 25] = True
    for connectivity in (8, 16):
        plain = astar(blocked, (0, 0), (29, 39), connectivity=connectivity)
        zero = astar(blocked, (0, 0), (29, 39), connectivity=connectivity,
                     cell_cost=np.ones((30, 40), np.float32) * 0.5, cost_weight=0.0)
        assert np.array_equal(plain[0], zero[0]) and plain[1] == zero[1]


def test_cost_layer_moves_the_path_off_a_costly_band():
    blocked = np.zeros((9, 20), bool)
    cell_cost = np.zeros((9, 20), np.float32)
    cell_cost[3:6, :] = 0.9   # a band across the middle rows
    cells, cost = astar(blocked, (4, 0), (4, 19))
    assert set(cells[:, 0].tolist()) == {4}
    cells, cost = astar(blocked, (4, 0), (4, 19), cell_cost=cell_cost, cost_weight=20.0)
    assert (cells[:, 0] < 3).any() or (cells[:, 0] > 5).any()
    assert cost == pytest.approx(dijkstra(blocked, (4, 0), (4, 19), cell_cost=cell_cost,
                                          cost_weight=20.0))


def test_bad_cost_layer_is_refused():
    blocked = np.zeros((3, 3), bool)
    with pytest.raises(ValueError, match='shape'):
        astar(blocked, (0, 0), (2, 2), cell_cost=np.zeros((2, 3)), cost_weight=1.0)
    with pytest.raises(ValueError, match=r'\[0, 1\)'):
        astar(blocked, (0, 0), (2, 2), cell_cost=np.ones((3, 3)), cost_weight=1.0)
    with pytest.raises(ValueError, match='cost_weight'):
        astar(blocked, (0, 0), (2, 2), cell_cost=np.zeros((3, 3)), cost_weight=-1.0)


def test_endpoints_outside_the_grid_raise():
    with pytest.raises(NoPathError):
        astar(np.zeros((3, 3), bool), (0, 0), (3, 0))
    with pytest.raises(NoPathError):
        astar(np.zeros((3, 3), bool), (-1, 0), (2, 2))


# ---------------------------------------------------------------------------
# Stopping


def serpentine() -> np.ndarray:
    """Return a map whose only path winds through far more than 1024 cells."""
    blocked = np.zeros((120, 120), dtype=bool)
    blocked[1::4, :-1] = True
    blocked[3::4, 1:] = True
    return blocked


@pytest.mark.parametrize('connectivity', [8, 16])
@pytest.mark.parametrize('value, error', [(CANCELLED, PlanningCancelledError),
                                          (OUT_OF_TIME, PlanningTimeoutError)])
def test_stop_flag_set_by_hand(value, error, connectivity):
    signal = StopSignal()
    signal.flag[0] = value
    with pytest.raises(error) as info:
        astar(serpentine(), (0, 0), (119, 0), connectivity=connectivity, stop=signal)
    assert info.value.code == ('cancelled' if value == CANCELLED else 'timeout')
    signal.flag[0] = 0
    cells, length = astar(serpentine(), (0, 0), (119, 0), connectivity=connectivity,
                          stop=signal)
    assert length > 119 * 30


def test_should_stop_still_cancels():
    with pytest.raises(PlanningCancelledError):
        astar(serpentine(), (0, 0), (119, 0), should_stop=lambda: True)
    cells, length = astar(serpentine(), (0, 0), (119, 0), should_stop=lambda: False,
                          deadline=time.perf_counter() + 60.0)
    assert length > 119 * 30


def test_flag_raised_while_the_kernel_runs():
    """A flag set from another thread mid-search stops it (the kernel releases the GIL)."""
    import threading
    blocked = np.zeros((1500, 1500), dtype=bool)
    blocked[1::4, :-1] = True
    blocked[3::4, 1:] = True
    signal = StopSignal()
    timer = threading.Timer(0.02, lambda: signal.flag.__setitem__(0, CANCELLED))
    timer.start()
    try:
        with pytest.raises(PlanningCancelledError, match='expansions'):
            astar(blocked, (0, 0), (1499, 0), stop=signal)
    finally:
        timer.cancel()


# ---------------------------------------------------------------------------
# A real map

NAV2_WAREHOUSE = third_party_maps_dir() / 'ros' / 'nav2_bringup' / 'warehouse.yaml'


@pytest.mark.skipif(not NAV2_WAREHOUSE.is_file(),
                    reason=str(missing_maps_reason('ros', 'nav2_bringup')))
@pytest.mark.parametrize('connectivity', [8, 16])
def test_nav2_warehouse_equals_the_old_astar(connectivity):
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml
    blocked = inflate(load_map_server_yaml(NAV2_WAREHOUSE).to_grid(), 0.3).blocked
    start, goal = (18, 175), (1087, 786)
    assert not blocked[start] and not blocked[goal]
    _, expected = oracle_astar(blocked, start, goal, connectivity=connectivity)
    cells, cost = astar(blocked, start, goal, connectivity=connectivity)
    assert cost == pytest.approx(expected, abs=1e-6)
    assert_valid_path(blocked, cells, start, goal, path_length(cells))


# ---------------------------------------------------------------------------
# Kernel internals that decide the speed


def kernel_expansions(blocked, start, goal):
    """Return the number of cells the compiled kernel expands (through its private API)."""
    import sys
    from aaco_planner.core.moves import move_table
    module = sys.modules['aaco_planner.core.astar']
    height, width = blocked.shape
    stride = width + 2
    free = np.zeros((height + 2, stride), np.uint8)
    free[1:-1, 1:-1] = ~blocked
    offsets, lengths, cross_a, cross_b = move_table(8, stride)
    status, _, cost, expansions = module._astar_kernel(
        free.ravel(), np.zeros(1, np.float32), 0.0,
        np.int64((start[0] + 1) * stride + start[1] + 1),
        np.int64((goal[0] + 1) * stride + goal[1] + 1), np.int64(stride),
        2.0 ** 36 / (height + width), offsets, lengths, cross_a, cross_b,
        NEIGHBOUR_OFFSETS[:, 0].copy(), NEIGHBOUR_OFFSETS[:, 1].copy(),
        np.zeros(1, np.int8))
    assert status == 0
    return expansions, cost


def test_ties_of_f_go_to_the_cell_nearer_the_goal():
    """On an open room every cell between start and goal ties on f; h must break the ties."""
    blocked = np.zeros((400, 250), bool)
    expansions, cost = kernel_expansions(blocked, (0, 0), (399, 249))
    assert cost == pytest.approx(249 * SQRT2 + 150)
    # One expansion per step of the path, not the ~60 000 cells of the parallelogram.
    assert expansions <= 2 * 400


def test_every_kernel_is_compiled_by_warm_up():
    """In a fresh process, ``warm_up`` alone compiles every search kernel."""
    import subprocess
    import sys
    code = '\n'.join([
        'import sys',
        'from aaco_planner.core import jit',
        'import aaco_planner.core.field',
        'astar = sys.modules["aaco_planner.core.astar"]',
        'field = sys.modules["aaco_planner.core.field"]',
        'kernels = [astar._astar_kernel, field._field_kernel, field._descend_kernel]',
        'assert not any(k.signatures for k in kernels)',
        'jit.warm_up()',
        'print([len(k.signatures) for k in kernels])',
    ])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    # One A* and one field version; the descent for the planner's float32 fields (a
    # float64 field compiles its own on first use).
    assert out.stdout.split() == ['[1,', '1,', '1]']


def test_move_model_tables():
    """The knight and flat move tables agree with the move rules the oracle spells out."""
    from aaco_planner.core.moves import (CONNECTIVITIES, KNIGHT_COSTS, KNIGHT_CROSSED,
                                         KNIGHT_OFFSETS, move_table)
    from oracle_search import _moves
    assert CONNECTIVITIES == (8, 16)
    assert np.allclose(KNIGHT_COSTS, np.hypot(*KNIGHT_OFFSETS.T))
    rules = {(dr, dc): sorted(need) for dr, dc, need in _moves(16)}
    for (dr, dc), crossed in zip(KNIGHT_OFFSETS.tolist(), KNIGHT_CROSSED.tolist()):
        assert sorted(tuple(c) for c in crossed) == rules[(dr, dc)]
        # In the order the move passes them: the first touches the source's row or column.
        assert 0 in crossed[0] and 0 not in crossed[1]
    stride = 10
    for connectivity in CONNECTIVITIES:
        offsets, lengths, cross_a, cross_b = move_table(connectivity, stride)
        assert len(offsets) == connectivity == len(set(offsets.tolist()))
        for off, length, a, b in zip(offsets, lengths, cross_a, cross_b):
            dr, dc = divmod(int(off) + 2 * stride + 2, stride)
            dr, dc = dr - 2, dc - 2
            assert length == pytest.approx(math.hypot(dr, dc))
            need = sorted({divmod(int(x) + 2 * stride + 2, stride) for x in (a, b)})
            need = sorted((r - 2, c - 2) for r, c in need if (r - 2, c - 2) != (0, 0))
            assert need == rules[(dr, dc)]
    with pytest.raises(ValueError, match='8 or 16'):
        move_table(4, stride)


def test_threads_in_parallel_get_the_same_answers():
    """The kernels release the GIL and share no state: parallel calls equal serial ones."""
    from concurrent.futures import ThreadPoolExecutor
    from aaco_planner.core.field import cost_to_go
    cases = []
    for seed in range(8):
        rng = np.random.default_rng(500 + seed)
        blocked = rng.random((120, 90)) < 0.3
        blocked[0, 0] = blocked[119, 89] = False
        cases.append((blocked, 8 if seed % 2 else 16))

    def run(case):
        blocked, connectivity = case
        try:
            cells, cost = astar(blocked, (0, 0), (119, 89), connectivity=connectivity)
        except NoPathError:
            cells, cost = None, math.inf
        return cells, cost, cost_to_go(blocked, (119, 89))

    serial = [run(case) for case in cases]
    with ThreadPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(run, cases))
    for (cells_a, cost_a, field_a), (cells_b, cost_b, field_b) in zip(serial, parallel):
        assert cost_a == cost_b and np.array_equal(field_a, field_b)
        assert (cells_a is None and cells_b is None) or np.array_equal(cells_a, cells_b)
    assert any(math.isfinite(cost) for _, cost, _ in serial)
