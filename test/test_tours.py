"""Tests of aaco_planner.core.ordering and aaco_planner.core.tours: the order and the tour."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from aaco_planner.core import GridMap, Planner, PlannerConfig
from aaco_planner.core.errors import (PlanningCancelledError, PlanningTimeoutError,
                                      StartOccupiedError, StartOutsideMapError)
from aaco_planner.core.line_of_sight import segments_clear
from aaco_planner.core.ordering import (colony_order, held_karp_order,
                                        nearest_neighbour_order, order_cost, solve_order)
from aaco_planner.core.tours import (BadStopError, leg_costs, plan_tour, StopOccupiedError,
                                     StopOutsideMapError, StopUnreachableError,
                                     TooManyStopsError)

#: The colony may miss the optimum by this much on N = 8..12 (it met it on every matrix
#: below when this was written; the tolerance leaves room for a change of random stream).
COLONY_TOLERANCE = 0.01


def _matrix(n_nodes: int, seed: int) -> np.ndarray:
    """Return a random asymmetric cost matrix (node 0 the start)."""
    rng = np.random.default_rng(seed)
    matrix = rng.uniform(1.0, 100.0, (n_nodes, n_nodes))
    np.fill_diagonal(matrix, 0.0)
    return matrix


def _brute_force(matrix: np.ndarray, fixed_end: bool) -> float:
    size = matrix.shape[0]
    free = list(range(1, size - 1 if fixed_end else size))
    tail = [size - 1] if fixed_end else []
    best = np.inf
    for perm in itertools.permutations(free):
        best = min(best, order_cost(matrix, list(perm) + tail))
    return best


@pytest.mark.parametrize('fixed_end', [False, True])
@pytest.mark.parametrize('n_stops', range(1, 9))
def test_held_karp_is_the_brute_force_optimum(n_stops, fixed_end):
    for seed in range(3):
        matrix = _matrix(n_stops + 1, seed * 10 + n_stops)
        assert not np.allclose(matrix, matrix.T)
        result = held_karp_order(matrix, fixed_end=fixed_end)
        assert sorted(result.order.tolist()) == list(range(1, n_stops + 1))
        if fixed_end:
            assert result.order[-1] == n_stops
        assert result.exact
        assert result.cost == pytest.approx(order_cost(matrix, result.order))
        assert result.cost == pytest.approx(_brute_force(matrix, fixed_end), rel=1e-12)


def test_held_karp_reads_rows_as_departures():
    # From 0 the cheap way is 0 -> 2 -> 1; the transpose makes it 0 -> 1 -> 2.
    matrix = np.array([[0, 9, 1], [0, 0, 9], [0, 1, 0]], dtype=float)
    assert held_karp_order(matrix).order.tolist() == [2, 1]
    assert held_karp_order(matrix.T).order.tolist() == [1, 2]


def test_held_karp_refuses_too_many_stops_and_bad_matrices():
    with pytest.raises(ValueError, match='at most 16'):
        held_karp_order(_matrix(18, 0))
    with pytest.raises(ValueError, match='square'):
        held_karp_order(np.zeros((2, 3)))
    with pytest.raises(ValueError, match='non-negative'):
        held_karp_order(-np.ones((3, 3)))
    with pytest.raises(ValueError, match='exact_limit'):
        solve_order(_matrix(4, 0), exact_limit=17)


def test_matrix_is_not_modified():
    matrix = _matrix(10, 4)
    before = matrix.copy()
    matrix.setflags(write=False)
    colony_order(matrix, seed=1)
    held_karp_order(matrix, fixed_end=True)
    nearest_neighbour_order(matrix)
    assert np.array_equal(matrix, before)


@pytest.mark.parametrize('fixed_end', [False, True])
def test_colony_meets_the_exact_order(fixed_end):
    ratios = []
    for n_stops in range(8, 13):
        for seed in range(3):
            matrix = _matrix(n_stops + 1, 100 * n_stops + seed)
            exact = held_karp_order(matrix, fixed_end=fixed_end)
            found = colony_order(matrix, fixed_end=fixed_end, seed=seed)
            assert sorted(found.order.tolist()) == list(range(1, n_stops + 1))
            assert not found.exact and found.method == 'colony'
            ratios.append(found.cost / exact.cost)
    assert min(ratios) >= 1.0 - 1e-12
    assert max(ratios) <= 1.0 + COLONY_TOLERANCE
    assert np.median(ratios) == pytest.approx(1.0)


def test_colony_is_deterministic_with_a_seed_and_beats_nearest_neighbour():
    matrix = _matrix(41, 7)
    first = colony_order(matrix, seed=5)
    again = colony_order(matrix, seed=5)
    assert first.order.tolist() == again.order.tolist()
    assert first.iterations == again.iterations
    baseline = nearest_neighbour_order(matrix)
    assert first.cost <= baseline.cost


def test_colony_stops_on_its_budget():
    result = colony_order(_matrix(61, 2), seed=1, budget_s=0.0)
    assert result.timed_out and result.iterations == 0
    assert sorted(result.order.tolist()) == list(range(1, 61))


# -- tours on a small map --------------------------------------------------

def _warehouse_grid() -> GridMap:
    """Return a 40 x 60 map with racks, a sealed room and a blocked blob."""
    blocked = np.zeros((40, 60), dtype=bool)
    blocked[0, :] = blocked[-1, :] = blocked[:, 0] = blocked[:, -1] = True
    for col in range(8, 44, 8):
        blocked[6:30, col:col + 3] = True           # racks with aisles between
    blocked[30:39, 48:59] = True                    # a sealed room: walls ...
    blocked[31:38, 49:58] = False                   # ... around free cells
    blocked[3:12, 48:57] = True                     # a solid blob
    return GridMap(blocked, 0.05)


GRID = _warehouse_grid()
STOPS = [(3, 5), (35, 5), (20, 14), (3, 30), (35, 30), (20, 46), (5, 58 - 1), (25, 38),
         (15, 22), (33, 45)]
ASTAR = PlannerConfig(seed=1, algorithm='astar')
FAST_COLONY = PlannerConfig(seed=1, ant_count=8, max_iterations=8)


def _assert_passes_every_stop(tour, costs_cells, start):
    cells = tour.waypoints_cells
    assert tuple(cells[0]) == start
    visited = [costs_cells[i] for i in tour.order]
    if tour.costs.fixed_end:
        visited.append(tour.costs.stop_cells[-1])
    assert [tuple(cells[k]) for k in tour.stop_waypoint_index] == visited
    assert list(tour.stop_waypoint_index) == sorted(tour.stop_waypoint_index)
    assert not GRID.blocked[cells[:, 0], cells[:, 1]].any()
    assert segments_clear(GRID.blocked, cells[:-1], cells[1:]).all()
    steps = np.hypot(*np.diff(cells, axis=0).T).sum() * GRID.resolution_m
    assert tour.length_m == pytest.approx(steps)


@pytest.mark.parametrize('config', [ASTAR, FAST_COLONY], ids=['astar', 'aaco'])
def test_tour_passes_every_stop_in_order_and_is_no_longer_than_astar_legs(config):
    planner = Planner(GRID)
    start = (20, 4)
    tour = plan_tour(planner, start, STOPS, config)
    assert sorted(tour.order) == list(range(len(STOPS)))
    assert tour.order_exact and tour.order_method == 'held_karp'
    _assert_passes_every_stop(tour, STOPS, start)
    assert len(tour.legs) == len(STOPS)
    leg_by_leg = 0.0
    points = [start] + [STOPS[i] for i in tour.order]
    for a, b in zip(points[:-1], points[1:]):
        leg_by_leg += planner.plan(a, b, ASTAR).length_m
    assert tour.length_m <= leg_by_leg + 1e-9
    if config is ASTAR:
        assert tour.length_m == pytest.approx(leg_by_leg)
        assert all(leg.field_reused for leg in tour.legs)
    else:   # the planner's legs compute their own fields: none is kept for them
        assert tour.costs.fields == {}
    # The order is the optimum of the matrix.
    assert tour.order_cost == pytest.approx(held_karp_order(tour.matrix).cost)
    assert tour.time_fields_s > 0 and tour.time_legs_s > 0 and tour.time_total_s > 0


def test_tour_with_a_fixed_end_and_the_colony_above_the_exact_limit():
    planner = Planner(GRID)
    start, end = (20, 4), (37, 40)
    tour = plan_tour(planner, start, STOPS, ASTAR, end_cell=end, exact_limit=6, seed=3)
    assert tour.order_method == 'colony' and not tour.order_exact
    assert sorted(tour.order) == list(range(len(STOPS)))
    assert tuple(tour.waypoints_cells[-1]) == end
    assert tour.legs[-1].to_node == len(STOPS) + 1
    _assert_passes_every_stop(tour, STOPS, start)
    exact = held_karp_order(tour.matrix, fixed_end=True)
    assert tour.order_cost <= exact.cost * (1.0 + COLONY_TOLERANCE)
    again = plan_tour(planner, start, STOPS, ASTAR, end_cell=end, exact_limit=6, seed=3)
    assert again.order == tour.order


def test_matrix_columns_are_fields_from_the_arrival_stop():
    planner = Planner(GRID)
    costs = leg_costs(planner, (20, 4), STOPS[:4], ASTAR)
    assert costs.matrix.shape == (5, 5)
    for j in range(1, 5):
        field = costs.fields[j]
        assert field[costs.stop_cells[j - 1]] == 0.0
        for i, cell in enumerate((costs.start_cell,) + costs.stop_cells):
            if i != j:
                assert costs.matrix[i, j] == pytest.approx(float(field[cell]))
    # The step costs are symmetric: so is the matrix, up to float32 rounding.
    inner = costs.matrix[1:, 1:]
    assert np.allclose(inner, inner.T, rtol=1e-5)


def test_memory_budget_recomputes_the_fields_for_the_legs():
    planner = Planner(GRID)
    kept = plan_tour(planner, (20, 4), STOPS[:5], ASTAR)
    none = plan_tour(planner, (20, 4), STOPS[:5], ASTAR, field_memory_mb=0.0, workers=1)
    assert none.costs.fields == {} and not any(leg.field_reused for leg in none.legs)
    assert len(kept.costs.fields) == 5
    assert np.array_equal(kept.matrix, none.matrix)
    assert np.array_equal(kept.waypoints_cells, none.waypoints_cells)


def test_blocked_stops_move_to_a_free_cell_within_the_tolerance():
    planner = Planner(GRID)
    stop = (10, 9)                       # inside a rack, one cell from its aisle
    assert GRID.blocked[stop]
    tour = plan_tour(planner, (20, 4), [stop, (3, 5)], ASTAR.replace(goal_tolerance_m=0.1))
    moved = tour.costs.stop_cells[0]
    assert not GRID.blocked[moved] and max(abs(moved[0] - 10), abs(moved[1] - 9)) <= 2
    assert tour.costs.requested_cells[1] == stop


def test_bad_stops_are_named_with_their_index_and_why():
    planner = Planner(GRID)
    with pytest.raises(StopOutsideMapError, match=r'stop 1 \(99, 5\) is outside') as info:
        plan_tour(planner, (20, 4), [(3, 5), (99, 5)], ASTAR)
    assert info.value.index == 1 and info.value.why == 'outside_map'
    tight = ASTAR.replace(goal_tolerance_m=0.1)
    with pytest.raises(StopOccupiedError, match='stop 2 .* is blocked') as info:
        plan_tour(planner, (20, 4), [(3, 5), (3, 30), (7, 52)], tight)
    assert info.value.index == 2 and info.value.code == 'stop_occupied'
    with pytest.raises(StopUnreachableError, match='stop 0 .* cannot be reached') as info:
        plan_tour(planner, (20, 4), [(34, 53), (3, 5)], ASTAR)
    assert info.value.index == 0 and info.value.why == 'unreachable'
    # Every bad stop is named, the end too (index None).
    with pytest.raises(BadStopError) as info:
        plan_tour(planner, (20, 4), [(-1, 0), (3, 5), (7, 52)], tight, end_cell=(0, 70))
    assert [(index, why) for index, why, _ in info.value.problems] == [
        (0, 'outside_map'), (2, 'occupied'), (None, 'outside_map')]
    assert 'the end stop' in str(info.value)
    with pytest.raises(StopOutsideMapError, match='stop 0'):
        plan_tour(planner, (20, 4), [('a', 1)], ASTAR)


def test_bad_start_and_too_many_stops():
    planner = Planner(GRID)
    with pytest.raises(StartOutsideMapError):
        plan_tour(planner, (50, 4), STOPS, ASTAR)
    with pytest.raises(StartOccupiedError):
        plan_tour(planner, (7, 52), STOPS, ASTAR.replace(start_escape_m=0.1))
    with pytest.raises(TooManyStopsError, match='max_stops = 9'):
        plan_tour(planner, (20, 4), STOPS, ASTAR, max_stops=9)


def test_tiny_budget_times_out_in_the_fields_or_returns_a_tour_once_the_matrix_is_known():
    planner = Planner(GRID)
    with pytest.raises(PlanningTimeoutError, match='leg-cost fields'):
        plan_tour(planner, (20, 4), STOPS, ASTAR, budget_s=1e-9)
    costs = leg_costs(planner, (20, 4), STOPS, ASTAR)
    for config in (ASTAR, FAST_COLONY):
        tour = plan_tour(planner, (20, 4), STOPS, config, costs=costs, budget_s=1e-9)
        _assert_passes_every_stop(tour, STOPS, (20, 4))
        if config is FAST_COLONY:
            assert tour.status == 'timeout'
    # Above the exact limit the colony returns its best order so far.
    tour = plan_tour(planner, (20, 4), STOPS, ASTAR, costs=costs, budget_s=1e-9, exact_limit=3)
    assert tour.status == 'timeout' and tour.order_method == 'colony'
    _assert_passes_every_stop(tour, STOPS, (20, 4))
    with pytest.raises(ValueError, match='other stops'):
        plan_tour(planner, (20, 4), STOPS[:3], ASTAR, costs=costs)


def test_cancel_stops_the_tour():
    planner = Planner(GRID)
    with pytest.raises(PlanningCancelledError):
        plan_tour(planner, (20, 4), STOPS, ASTAR, should_stop=lambda: True)


def test_trivial_tours():
    planner = Planner(GRID)
    one = plan_tour(planner, (20, 4), [(3, 5)], ASTAR)
    assert one.order == (0,) and one.order_exact and len(one.legs) == 1
    same = plan_tour(planner, (20, 4), [(20, 4), (20, 4)], ASTAR)
    assert same.length_m == 0.0 and same.waypoints_cells.tolist() == [[20, 4]]
    only_end = plan_tour(planner, (20, 4), [], ASTAR, end_cell=(3, 5))
    assert only_end.order == () and tuple(only_end.waypoints_cells[-1]) == (3, 5)


def test_cost_weighted_tour_orders_by_the_weighted_legs():
    rng = np.random.default_rng(3)
    cost = np.where(GRID.blocked, 0.0, rng.uniform(0.0, 0.9, GRID.blocked.shape))
    planner = Planner(GRID.with_cost(cost.astype(np.float32)))
    config = ASTAR.replace(cost_weight=3.0)
    tour = plan_tour(planner, (20, 4), STOPS[:6], config)
    plain = leg_costs(Planner(GRID), (20, 4), STOPS[:6], ASTAR)
    assert tour.costs.cost_weight == 3.0
    off = ~np.eye(7, dtype=bool)
    off[:, 0] = False
    assert (tour.matrix[off] > plain.matrix[off]).all()
    assert tour.order_cost == pytest.approx(held_karp_order(tour.matrix).cost)
    _assert_passes_every_stop(tour, STOPS[:6], (20, 4))
    # J of the joined path is the sum of the legs' J, each as Planner.plan gives it.
    points = [(20, 4)] + [STOPS[i] for i in tour.order]
    legs = [planner.plan(a, b, config) for a, b in zip(points[:-1], points[1:])]
    assert tour.objective == pytest.approx(sum(leg.objective for leg in legs))
