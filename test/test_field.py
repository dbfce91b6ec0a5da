"""Tests of aaco_planner.core.field: the cost-to-go field against a reference Dijkstra."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from aaco_planner.core.astar import astar
from aaco_planner.core.errors import NoPathError, PlanningCancelledError, PlanningTimeoutError
from aaco_planner.core.field import cost_to_go, descend
from aaco_planner.core.maps import missing_maps_reason, third_party_maps_dir
from aaco_planner.core.stop import CANCELLED, OUT_OF_TIME, StopSignal
from oracle_search import path_cost, reference_dijkstra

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
    from aaco_planner.core.maps import load_map_server_yaml
    blocked = inflate(load_map_server_yaml(NAV2_WAREHOUSE).to_grid(), 0.3).blocked
    start, goal = (18, 175), (1087, 786)
    field = cost_to_go(blocked, goal)
    _, cost = astar(blocked, start, goal)
    assert field[start] == pytest.approx(cost, rel=1e-12)
    cells = descend(field, start, blocked=blocked)
    assert_walk(blocked, cells, start, goal)
    assert path_cost(cells) == pytest.approx(cost, rel=1e-9)
    assert np.isinf(field[blocked]).all()
