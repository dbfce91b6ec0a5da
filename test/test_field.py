"""Tests of aaco_planner.core.field: the cost-to-go field against a reference Dijkstra."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from aaco_planner.core.astar import astar
from aaco_planner.core.errors import NoPathError, PlanningCancelledError, PlanningTimeoutError
from aaco_planner.core.field import cost_to_go, descend
from aaco_planner.core.line_of_sight import segments_cost
from aaco_planner.core.moves import KNIGHT_CROSSED, KNIGHT_OFFSETS, NEIGHBOUR_OFFSETS
from aaco_planner.core.moves import weighted_knight_step, weighted_step
from third_party_maps import missing_maps_reason, third_party_maps_dir
from aaco_planner.core.stop import CANCELLED, OUT_OF_TIME, StopSignal
from oracle_search import path_cost, rasterise16, reference_dijkstra

NAV2_WAREHOUSE = third_party_maps_dir() / 'ros' / 'nav2_bringup' / 'warehouse.yaml'


def random_case(seed: int):
    """Return a random map, a cost layer in [0, 1), a weight, a corridor mask, a free goal."""
    rng = np.random.default_rng(seed)
    height, width = (int(v) for v in rng.integers(2, 26, size=2))
    blocked = rng.random((height, width)) < rng.uniform(0.0, 0.4)
    cell_cost = (rng.random((height, width)) * 0.999).astype(np.float32)
    mask = rng.random((height, width)) < 0.85
    free = np.argwhere(~blocked & mask)
    goal = tuple(int(v) for v in free[rng.integers(len(free))]) if len(free) else None
    return rng, blocked, cell_cost, float(rng.choice([0.5, 2.0, 8.0])), mask, goal


def assert_walk(blocked, cells, start, goal):
    """Check a walk is 8-connected, free, corner-free and goes from start to goal."""
    cells = np.asarray(cells)
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    assert not blocked[cells[:, 0], cells[:, 1]].any()
    steps = np.diff(cells, axis=0)
    assert np.all(np.abs(steps).max(axis=1) == 1)
    for (r, c), (dr, dc) in zip(cells[:-1], steps):
        if dr and dc:
            assert not blocked[r + dr, c] and not blocked[r, c + dc], 'corner cut'


@pytest.mark.parametrize('seed', range(30))
def test_field_equals_reference_dijkstra(seed):
    _, blocked, _, _, _, goal = random_case(seed)
    if goal is None:
        pytest.skip('no free cell')
    field = cost_to_go(blocked, goal)
    expected = reference_dijkstra(blocked, goal)
    assert field.shape == blocked.shape and field.dtype == np.float64
    assert np.array_equal(np.isinf(field), np.isinf(expected))
    assert np.allclose(field[np.isfinite(field)], expected[np.isfinite(expected)],
                       rtol=1e-12, atol=1e-9)
    assert field[goal] == 0.0 and np.isinf(field[blocked]).all()


@pytest.mark.parametrize('seed', range(30))
def test_field_with_cost_layer_and_mask_equals_reference(seed):
    _, blocked, cell_cost, weight, mask, goal = random_case(100 + seed)
    if goal is None:
        pytest.skip('no free cell')
    field = cost_to_go(blocked, goal, cell_cost=cell_cost, cost_weight=weight, node_mask=mask)
    expected = reference_dijkstra(blocked, goal, cell_cost=cell_cost, cost_weight=weight,
                                  node_mask=mask)
    assert np.array_equal(np.isinf(field), np.isinf(expected))
    assert np.allclose(field[np.isfinite(field)], expected[np.isfinite(expected)],
                       rtol=1e-12, atol=1e-9)
    assert np.isinf(field[~mask]).all()


@pytest.mark.parametrize('seed', range(20))
def test_field_is_the_astar_cost_from_every_start(seed):
    """The field from the goal equals A* forward: the step costs are symmetric."""
    rng, blocked, cell_cost, weight, _, goal = random_case(200 + seed)
    if goal is None:
        pytest.skip('no free cell')
    field = cost_to_go(blocked, goal, cell_cost=cell_cost, cost_weight=weight)
    reachable = np.argwhere(np.isfinite(field))
    for i in rng.choice(len(reachable), min(5, len(reachable)), replace=False):
        start = tuple(int(v) for v in reachable[i])
        _, cost = astar(blocked, start, goal, cell_cost=cell_cost, cost_weight=weight)
        assert field[start] == pytest.approx(cost, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize('weighted', [False, True])
@pytest.mark.parametrize('seed', range(20))
def test_descend_is_optimal(seed, weighted):
    rng, blocked, cell_cost, weight, _, goal = random_case(300 + seed)
    if goal is None:
        pytest.skip('no free cell')
    cost = dict(cell_cost=cell_cost, cost_weight=weight) if weighted else {}
    field = cost_to_go(blocked, goal, **cost)
    for start in np.argwhere(np.isfinite(field))[::3]:
        start = tuple(int(v) for v in start)
        cells = descend(field, start, blocked=blocked, **cost)
        assert cells.dtype == np.intp
        assert_walk(blocked, cells, start, goal)
        assert path_cost(cells, **cost) == pytest.approx(field[start], rel=1e-9, abs=1e-9)


def test_float32_field_still_descends():
    blocked = np.zeros((40, 60), bool)
    blocked[5:35, 20] = blocked[5:35, 40] = True
    field = cost_to_go(blocked, (39, 59), dtype=np.float32)
    assert field.dtype == np.float32
    cells = descend(field, (0, 0), blocked=blocked)
    assert_walk(blocked, cells, (0, 0), (39, 59))
    assert path_cost(cells) == pytest.approx(float(field[0, 0]), rel=1e-5)


def test_descend_from_an_unreachable_start_raises():
    blocked = np.zeros((5, 5), bool)
    blocked[:, 2] = True
    field = cost_to_go(blocked, (0, 0))
    assert np.isinf(field[:, 3:]).all() and np.isfinite(field[:, :2]).all()
    with pytest.raises(NoPathError):
        descend(field, (4, 4), blocked=blocked)
    with pytest.raises(NoPathError):
        descend(field, (0, 2), blocked=blocked)   # blocked itself
    with pytest.raises(NoPathError):
        descend(field, (9, 9), blocked=blocked)   # outside


def test_descend_refuses_a_field_with_a_pit():
    """A field that is not a cost-to-go (a local minimum off the goal) ends in NoPathError."""
    blocked = np.zeros((3, 3), bool)
    field = np.full((3, 3), 5.0)
    field[1, 1] = 1.0
    with pytest.raises(NoPathError, match='no lower neighbour'):
        descend(field, (0, 0), blocked=blocked)


def test_goal_blocked_or_outside_the_mask_raises():
    blocked = np.zeros((4, 4), bool)
    blocked[0, 0] = True
    with pytest.raises(NoPathError):
        cost_to_go(blocked, (0, 0))
    with pytest.raises(NoPathError):
        cost_to_go(blocked, (4, 0))
    mask = np.ones((4, 4), bool)
    mask[3, 3] = False
    with pytest.raises(NoPathError):
        cost_to_go(blocked, (3, 3), node_mask=mask)
    with pytest.raises(ValueError, match='shape'):
        cost_to_go(blocked, (1, 1), node_mask=np.ones((3, 3), bool))


def test_no_corner_cutting_in_the_field():
    blocked = np.zeros((2, 2), bool)
    blocked[0, 1] = blocked[1, 0] = True
    field = cost_to_go(blocked, (0, 0))
    assert np.isinf(field[1, 1])


def test_large_cost_weight_keeps_the_field_exact():
    """Steps far longer than one bucket (weight 50) still settle in the right order."""
    _, blocked, cell_cost, _, _, goal = random_case(11)
    field = cost_to_go(blocked, goal, cell_cost=cell_cost, cost_weight=50.0)
    expected = reference_dijkstra(blocked, goal, cell_cost=cell_cost, cost_weight=50.0)
    finite = np.isfinite(expected)
    assert np.array_equal(np.isfinite(field), finite)
    assert np.allclose(field[finite], expected[finite], rtol=1e-12)


def serpentine(size: int = 120) -> np.ndarray:
    """Return a map whose free cells form one long winding corridor."""
    blocked = np.zeros((size, size), dtype=bool)
    blocked[1::4, :-1] = True
    blocked[3::4, 1:] = True
    return blocked


@pytest.mark.parametrize('value, error', [(CANCELLED, PlanningCancelledError),
                                          (OUT_OF_TIME, PlanningTimeoutError)])
def test_stop_flag_set_by_hand(value, error):
    signal = StopSignal()
    signal.flag[0] = value
    with pytest.raises(error):
        cost_to_go(serpentine(), (0, 0), stop=signal)
    field = cost_to_go(serpentine(), (0, 0))
    with pytest.raises(error):
        descend(field, (119, 0), blocked=serpentine(), stop=signal)
    signal.flag[0] = 0
    assert len(descend(field, (119, 0), blocked=serpentine(), stop=signal)) > 119 * 30


def test_flag_raised_while_the_field_runs():
    signal = StopSignal()
    # Set before or while the kernel runs: either way the kernel must see it.
    timer = threading.Timer(0.005, lambda: signal.flag.__setitem__(0, OUT_OF_TIME))
    timer.start()
    try:
        with pytest.raises(PlanningTimeoutError):
            cost_to_go(np.zeros((2500, 2500), bool), (0, 0), stop=signal)
    finally:
        timer.cancel()


@pytest.mark.skipif(not NAV2_WAREHOUSE.is_file(),
                    reason=str(missing_maps_reason('ros', 'nav2_bringup')))
def test_nav2_warehouse_field_matches_astar_and_descends():
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml
    blocked = inflate(load_map_server_yaml(NAV2_WAREHOUSE).to_grid(), 0.3).blocked
    start, goal = (18, 175), (1087, 786)
    field = cost_to_go(blocked, goal)
    _, cost = astar(blocked, start, goal)
    assert field[start] == pytest.approx(cost, rel=1e-12)
    cells = descend(field, start, blocked=blocked)
    assert_walk(blocked, cells, start, goal)
    assert path_cost(cells) == pytest.approx(cost, rel=1e-9)
    assert np.isinf(field[blocked]).all()


# ---------------------------------------------------------------------------
# 16-connected field (knight moves) and its descent


def assert_moves16(blocked, nodes, field):
    """Check each step of ``nodes`` is one allowed 16-connected move down ``field``."""
    nodes = np.asarray(nodes)
    for (r, c), (nr, nc) in zip(nodes[:-1].tolist(), nodes[1:].tolist()):
        dr, dc = nr - r, nc - c
        assert max(abs(dr), abs(dc)) <= 2 and math.gcd(abs(dr), abs(dc)) == 1
        assert not blocked[nr, nc] and field[nr, nc] < field[r, c]
        if abs(dr) + abs(dc) == 3:
            sr, sc = int(np.sign(dr)), int(np.sign(dc))
            a = (r, c + sc) if abs(dc) == 2 else (r + sr, c)
            for cell in (a, (r + sr, c + sc)):
                # free and inside the field's node mask
                assert not blocked[cell] and np.isfinite(field[cell]), 'knight over a bad cell'


@pytest.mark.parametrize('seed', range(30))
def test_field16_equals_reference_dijkstra(seed):
    _, blocked, _, _, _, goal = random_case(400 + seed)
    if goal is None:
        pytest.skip('no free cell')
    field = cost_to_go(blocked, goal, connectivity=16)
    expected = reference_dijkstra(blocked, goal, connectivity=16)
    assert field.shape == blocked.shape and field.dtype == np.float64
    assert np.array_equal(np.isinf(field), np.isinf(expected))
    assert np.allclose(field[np.isfinite(field)], expected[np.isfinite(expected)],
                       rtol=1e-12, atol=1e-9)
    assert field[goal] == 0.0 and np.isinf(field[blocked]).all()
    # Knight moves only ever shorten: never above the 8-connected field.
    assert np.all(field <= cost_to_go(blocked, goal) + 1e-9)


@pytest.mark.parametrize('seed', range(30))
def test_field16_with_cost_layer_and_mask_equals_reference(seed):
    _, blocked, cell_cost, weight, mask, goal = random_case(500 + seed)
    if goal is None:
        pytest.skip('no free cell')
    field = cost_to_go(blocked, goal, cell_cost=cell_cost, cost_weight=weight, node_mask=mask,
                       connectivity=16)
    expected = reference_dijkstra(blocked, goal, connectivity=16, cell_cost=cell_cost,
                                  cost_weight=weight, node_mask=mask, crossed_in_mask=True)
    assert np.array_equal(np.isinf(field), np.isinf(expected))
    assert np.allclose(field[np.isfinite(field)], expected[np.isfinite(expected)],
                       rtol=1e-12, atol=1e-9)
    assert np.isinf(field[~mask]).all()


@pytest.mark.parametrize('density', [0.0, 0.05, 0.2])
def test_field16_on_a_larger_map_equals_reference(density):
    """Wide wavefronts: many cells settle from one bucket, in any order (the knight pruning)."""
    rng = np.random.default_rng(int(density * 100))
    blocked = rng.random((60, 80)) < density
    blocked[30, 40] = False
    field = cost_to_go(blocked, (30, 40), connectivity=16)
    expected = reference_dijkstra(blocked, (30, 40), connectivity=16)
    finite = np.isfinite(expected)
    assert np.array_equal(np.isfinite(field), finite)
    assert np.allclose(field[finite], expected[finite], rtol=1e-12, atol=1e-9)


def test_field16_knight_moves_need_their_crossed_cells_inside_the_mask():
    blocked = np.zeros((2, 3), bool)
    mask = np.ones((2, 3), bool)
    assert cost_to_go(blocked, (0, 0), connectivity=16)[1, 2] == pytest.approx(math.sqrt(5))
    mask[1, 1] = False   # crossed by (0, 0) -> (1, 2), free but outside the mask
    field = cost_to_go(blocked, (0, 0), node_mask=mask, connectivity=16)
    # (0, 1) then the diagonal, whose side cell (1, 1) need only be free
    assert field[1, 2] == pytest.approx(1.0 + math.sqrt(2))
    cells = descend(field, (1, 2), blocked=blocked, connectivity=16)
    assert mask[cells[:, 0], cells[:, 1]].all()


@pytest.mark.parametrize('seed', range(20))
def test_field16_is_the_astar16_cost_from_every_start(seed):
    rng, blocked, cell_cost, weight, _, goal = random_case(600 + seed)
    if goal is None:
        pytest.skip('no free cell')
    for cost in ({}, dict(cell_cost=cell_cost, cost_weight=weight)):
        field = cost_to_go(blocked, goal, connectivity=16, **cost)
        reachable = np.argwhere(np.isfinite(field))
        for i in rng.choice(len(reachable), min(5, len(reachable)), replace=False):
            start = tuple(int(v) for v in reachable[i])
            _, expected = astar(blocked, start, goal, connectivity=16, **cost)
            assert field[start] == pytest.approx(expected, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize('dtype', [np.float64, np.float32])
@pytest.mark.parametrize('case', ['plain', 'cost', 'mask'])
@pytest.mark.parametrize('seed', range(15))
def test_descend16_is_optimal_and_rasterised_like_astar(seed, case, dtype):
    _, blocked, cell_cost, weight, mask, goal = random_case(700 + seed)
    if goal is None:
        pytest.skip('no free cell')
    cost = dict(cell_cost=cell_cost, cost_weight=weight) if case == 'cost' else {}
    node_mask = mask if case == 'mask' else None
    field = cost_to_go(blocked, goal, connectivity=16, node_mask=node_mask, dtype=dtype, **cost)
    assert field.dtype == dtype
    rel = 1e-9 if dtype == np.float64 else 1e-5
    for start in np.argwhere(np.isfinite(field))[::3]:
        start = tuple(int(v) for v in start)
        nodes = descend(field, start, blocked=blocked, connectivity=16, rasterise=False,
                        **cost)
        assert tuple(nodes[0]) == start and tuple(nodes[-1]) == goal
        assert_moves16(blocked, nodes, field)
        assert path_cost(nodes, **cost) == pytest.approx(float(field[start]), rel=rel,
                                                         abs=1e-9)
        cells = descend(field, start, blocked=blocked, connectivity=16, **cost)
        assert cells.dtype == np.intp
        assert_walk(blocked, cells, start, goal)
        assert np.array_equal(cells, rasterise16(blocked, nodes))
        if node_mask is not None:
            assert node_mask[cells[:, 0], cells[:, 1]].all()


def knight_cases():
    """Yield (blocked, start, goal): one knight move, every orientation, every free pattern."""
    for dr, dc in [(-1, -2), (-2, -1), (-1, 2), (-2, 1), (1, -2), (2, -1), (1, 2), (2, 1)]:
        height, width = abs(dr) + 1, abs(dc) + 1
        start = (0 if dr > 0 else height - 1, 0 if dc > 0 else width - 1)
        goal = (start[0] + dr, start[1] + dc)
        others = [(r, c) for r in range(height) for c in range(width)
                  if (r, c) not in (start, goal)]
        for bits in range(1 << len(others)):
            blocked = np.zeros((height, width), bool)
            for k, cell in enumerate(others):
                blocked[cell] = bool(bits >> k & 1)
            yield blocked, start, goal


def test_descend16_rasterises_a_knight_move_exactly_as_astar16():
    """Where the one knight move is the only optimum, descend and A* return the same cells."""
    n_knight = 0
    for blocked, start, goal in knight_cases():
        field = cost_to_go(blocked, goal, connectivity=16)
        if not np.isfinite(field[start]):
            continue
        cells, cost = astar(blocked, start, goal, connectivity=16)
        assert field[start] == pytest.approx(cost, rel=1e-12)
        if cost == pytest.approx(math.sqrt(5)):
            n_knight += 1
            assert descend(field, start, blocked=blocked, connectivity=16).tolist() \
                == cells.tolist()
    assert n_knight == 8 * 4   # the two crossed cells free, the other two either way


def test_descend16_open_grid_is_knight_moves():
    field = cost_to_go(np.zeros((5, 9), bool), (4, 8), connectivity=16)
    assert field[0, 0] == pytest.approx(4 * math.sqrt(5))
    nodes = descend(field, (0, 0), blocked=np.zeros((5, 9), bool), connectivity=16,
                    rasterise=False)
    assert nodes.tolist() == [[0, 0], [1, 2], [2, 4], [3, 6], [4, 8]]
    cells = descend(field, (0, 0), blocked=np.zeros((5, 9), bool), connectivity=16)
    assert len(cells) == 9


def test_connectivity_other_than_8_or_16_is_refused():
    with pytest.raises(ValueError, match='8 or 16'):
        cost_to_go(np.zeros((3, 3), bool), (0, 0), connectivity=4)
    with pytest.raises(ValueError, match='8 or 16'):
        descend(np.zeros((3, 3)), (0, 0), blocked=np.zeros((3, 3), bool), connectivity=4)


def test_stop_flag_stops_the_field16():
    signal = StopSignal()
    signal.flag[0] = CANCELLED
    with pytest.raises(PlanningCancelledError):
        cost_to_go(serpentine(), (0, 0), stop=signal, connectivity=16)
    field = cost_to_go(serpentine(), (0, 0), connectivity=16)
    with pytest.raises(PlanningCancelledError):
        descend(field, (119, 0), blocked=serpentine(), stop=signal, connectivity=16)


def test_warm_up_compiles_the_16_connected_field_and_descent():
    """In a fresh process, after ``warm_up`` the 16-connected variants compile nothing."""
    import subprocess
    import sys
    code = '\n'.join([
        'import numpy as np',
        'from aaco_planner.core import jit',
        'from aaco_planner.core import field as f',
        # (_field_run and _field_run16 are compiled into _field_kernel, as callees)
        'kernels = [f._field_kernel, f._descend_kernel]',
        'assert not any(k.signatures for k in kernels)',
        'jit.warm_up()',
        'before = [len(k.signatures) for k in kernels]',
        'blocked = np.zeros((30, 40), bool)',
        'blocked[5:25, 20] = True',
        'cost = np.full((30, 40), 0.5, np.float32)',
        # The planner's float32 fields (a float64 field compiles its descent on first use).
        'for dtype in (np.float32,):',
        '    for kw in ({}, dict(cell_cost=cost, cost_weight=2.0)):',
        '        d = f.cost_to_go(blocked, (29, 39), connectivity=16, dtype=dtype, **kw)',
        '        f.descend(d, (0, 0), blocked=blocked, connectivity=16, **kw)',
        '        f.descend(d, (0, 0), blocked=blocked, connectivity=16, rasterise=False, **kw)',
        'after = [len(k.signatures) for k in kernels]',
        'assert before == after, (before, after)',
        'print(after)',
    ])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    # One field version (8 and 16 share it), one descent (float32 fields).
    assert out.stdout.split() == ['[1,', '1]']


@pytest.mark.skipif(not NAV2_WAREHOUSE.is_file(),
                    reason=str(missing_maps_reason('ros', 'nav2_bringup')))
def test_nav2_warehouse_field16_matches_astar16_and_descends():
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml
    blocked = inflate(load_map_server_yaml(NAV2_WAREHOUSE).to_grid(), 0.3).blocked
    start, goal = (18, 175), (1087, 786)
    field = cost_to_go(blocked, goal, connectivity=16, dtype=np.float32)
    _, cost = astar(blocked, start, goal, connectivity=16)
    assert float(field[start]) == pytest.approx(cost, rel=1e-6)
    nodes = descend(field, start, blocked=blocked, connectivity=16, rasterise=False)
    assert path_cost(nodes) == pytest.approx(cost, rel=1e-5)
    cells = descend(field, start, blocked=blocked, connectivity=16)
    assert_walk(blocked, cells, start, goal)
    assert np.array_equal(cells, rasterise16(blocked, nodes))
    assert np.isinf(field[blocked]).all()


@pytest.mark.parametrize('weighted', [False, True])
@pytest.mark.parametrize('seed', range(10))
def test_detour_of_every_8_connected_move_on_a_16_connected_field_is_not_negative(seed,
                                                                                  weighted):
    """``c_ij + D_j - D_i >= 0`` for every allowed 8-move: each is a 16-move of that cost."""
    _, blocked, cell_cost, weight, _, goal = random_case(800 + seed)
    if goal is None:
        pytest.skip('no free cell')
    cost = dict(cell_cost=cell_cost, cost_weight=weight) if weighted else {}
    field = cost_to_go(blocked, goal, connectivity=16, **cost)
    height, width = blocked.shape
    for r, c in np.argwhere(np.isfinite(field)).tolist():
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= nr < height and 0 <= nc < width) \
                        or blocked[nr, nc] or (dr and dc and (blocked[r + dr, c]
                                                              or blocked[r, c + dc])):
                    continue
                step = path_cost([(r, c), (nr, nc)], **cost)
                assert step + field[nr, nc] - field[r, c] >= -1e-9


def test_a_reused_workspace_gives_the_same_field():
    from aaco_planner.core.scratch import Scratch
    rng = np.random.default_rng(4)
    workspace = Scratch()
    for size, connectivity in ((30, 8), (50, 16), (20, 16)):  # shrinking reuses the bigger one
        blocked = rng.random((size, size)) < 0.2
        blocked[0, 0] = False
        want = cost_to_go(blocked, (0, 0), connectivity=connectivity)
        got = cost_to_go(blocked, (0, 0), connectivity=connectivity, workspace=workspace)
        assert np.array_equal(got, want)
        assert not np.shares_memory(got, workspace.array('field_dist', 1, np.float64))


def test_every_move_costs_its_segments_exact_cost_integral():
    # A move weighs the cost along its segment as the smoothing integrates it: half in
    # each end cell for straight and diagonal moves, a quarter in each of the four cells
    # a knight move passes (not just its two ends, which let guides graze cost bands).
    rng = np.random.default_rng(4)
    weight = 3.0
    for _ in range(20):
        cost = rng.random((5, 5)).astype(np.float32) * 0.99
        for (dr, dc) in NEIGHBOUR_OFFSETS.tolist():
            c_a, c_b = float(cost[2, 2]), float(cost[2 + dr, 2 + dc])
            step = weighted_step(math.hypot(dr, dc), weight, c_a, c_b)
            along = segments_cost(cost, [(2, 2)], [(2 + dr, 2 + dc)])[0]
            assert step == pytest.approx(math.hypot(dr, dc) + weight * along, rel=1e-6)
        for (dr, dc), ((ar, ac), (br, bc)) in zip(KNIGHT_OFFSETS.tolist(),
                                                  KNIGHT_CROSSED.tolist()):
            step = weighted_knight_step(weight, float(cost[2, 2]), float(cost[2 + ar, 2 + ac]),
                                        float(cost[2 + br, 2 + bc]), float(cost[2 + dr, 2 + dc]))
            along = segments_cost(cost, [(2, 2)], [(2 + dr, 2 + dc)])[0]
            assert step == pytest.approx(math.sqrt(5) + weight * along, rel=1e-6)


def test_a_guide_does_not_graze_a_cost_band_with_knight_moves():
    # A band of cost beside a straight corridor: knight moves along its edge would pass
    # its cells; weighed by the cells they pass, the descent keeps off it.
    blocked = np.zeros((6, 40), dtype=bool)
    cost = np.zeros((6, 40), dtype=np.float32)
    cost[3:, :] = 0.5
    cost[:, :3] = cost[:, 37:] = 0.0
    field = cost_to_go(blocked, (4, 39), connectivity=16, cell_cost=cost, cost_weight=3.0)
    cells = descend(field, (4, 0), blocked=blocked, connectivity=16, cell_cost=cost,
                    cost_weight=3.0)
    assert np.all(cost[cells[:, 0], cells[:, 1]] == 0.0)
