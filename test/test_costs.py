"""Tests of aaco_planner.core.costs and of the cost layer carried by GridMap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.costs import (cost_from_occupancy, cost_layer, distance_to_obstacles,
                                     inflation_cost, MAX_COST)
from aaco_planner.core.errors import InvalidConfigError, InvalidMapError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.inflation import inflate, planning_grid


def brute_force_distance(blocked: np.ndarray) -> np.ndarray:
    """Distance [cells] from every centre to every blocked centre, minimised (O(N M))."""
    obstacles = np.argwhere(blocked)
    if len(obstacles) == 0:
        return np.full(blocked.shape, np.inf)
    rows, cols = np.indices(blocked.shape)
    d2 = ((rows[..., None] - obstacles[:, 0]) ** 2 + (cols[..., None] - obstacles[:, 1]) ** 2)
    return np.sqrt(d2.min(axis=-1).astype(np.float64))


# --- distance transform --------------------------------------------------------------------

@pytest.mark.parametrize('seed', range(16))
def test_distance_matches_brute_force_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(1, 40, size=2)
    blocked = rng.random((height, width)) < rng.choice([0.0, 0.005, 0.03, 0.2, 0.7])
    expected = brute_force_distance(blocked)
    got = distance_to_obstacles(blocked)
    assert got.dtype == np.float64 and got.shape == blocked.shape
    # Integer squared distances: exact, not merely close.
    np.testing.assert_array_equal(got, expected)


def test_distance_special_cases():
    assert np.isinf(distance_to_obstacles(np.zeros((3, 4), bool))).all()
    assert (distance_to_obstacles(np.ones((3, 4), bool)) == 0).all()
    one = np.zeros((5, 7), bool)
    one[0, 6] = True
    d = distance_to_obstacles(one)
    assert d[4, 0] == math.hypot(4, 6)
    assert d[0, 6] == 0.0 and d[1, 6] == 1.0 and d[1, 5] == math.sqrt(2)


def test_distance_does_not_modify_a_read_only_input():
    blocked = np.zeros((6, 6), bool)
    blocked[2, 3] = True
    blocked.setflags(write=False)
    distance_to_obstacles(blocked[:, ::-1])  # a non-contiguous view too
    assert blocked.sum() == 1 and blocked[2, 3]


def test_distance_refuses_non_2d():
    with pytest.raises(InvalidMapError):
        distance_to_obstacles(np.zeros(5, bool))


# --- inflation cost -----------------------------------------------------------------------

def test_inflation_cost_follows_nav2_formula():
    d = np.array([0.0, 0.2999, 0.3, 0.4, 0.55, 0.5501, 10.0, np.inf])
    cost = inflation_cost(d, 0.3, 0.55, 3.0)
    assert cost.dtype == np.float32
    assert cost[0] == cost[1] == cost[2] == np.float32(MAX_COST)  # inside and on the radius
    assert cost[3] == pytest.approx(math.exp(-3.0 * 0.1), rel=1e-6)
    assert cost[4] == pytest.approx(math.exp(-3.0 * 0.25), rel=1e-6)
    assert cost[5] == cost[6] == cost[7] == 0.0
    assert (cost < 1.0).all() and (cost >= 0.0).all()
    # Monotone non-increasing with distance.
    fine = inflation_cost(np.linspace(0, 1, 1001), 0.3, 0.55, 3.0)
    assert (np.diff(fine) <= 0).all()


def test_inflation_cost_never_reaches_one():
    # Just beyond the robot radius exp(...) rounds to 1.0 in float32.
    cost = inflation_cost([0.3 + 1e-12, 0.3 + 1e-9], 0.3, 0.55, 3.0)
    assert (cost < 1.0).all()
    # Zero scaling: a flat plateau of (almost) 1 up to the inflation radius.
    assert (inflation_cost([0.3, 0.5], 0.3, 0.55, 0.0) == np.float32(MAX_COST)).all()


def test_inflation_cost_without_band_has_no_gradient():
    cost = inflation_cost([0.1, 0.3, 0.31, 1.0], 0.3, 0.3, 3.0)
    assert cost.tolist() == [np.float32(MAX_COST), np.float32(MAX_COST), 0.0, 0.0]


@pytest.mark.parametrize('args', [(-0.1, 0.55, 3.0), (0.3, math.nan, 3.0), (0.3, 0.55, -1.0),
                                  (0.3, 0.55, math.inf), ('x', 0.55, 3.0)])
def test_inflation_cost_refuses_bad_parameters(args):
    with pytest.raises(InvalidConfigError):
        inflation_cost([0.5], *args)


def test_inflation_cost_refuses_bad_distances():
    with pytest.raises(ValueError):
        inflation_cost([0.5, -0.1], 0.3, 0.55, 3.0)
    with pytest.raises(ValueError):
        inflation_cost([math.nan], 0.3, 0.55, 3.0)


# --- costs from an OccupancyGrid (a Nav2 costmap) ------------------------------------------

def test_cost_from_occupancy_values():
    values = np.array([-1, 0, 1, 49, 98, 99, 100], dtype=np.int8)
    at_99 = cost_from_occupancy(values, occupied_threshold=99)
    assert at_99.dtype == np.float32
    expected = [0.0, 0.0, 1 / 99, 49 / 99, 98 / 99, 0.0, 0.0]
    np.testing.assert_allclose(at_99, expected, rtol=1e-6)
    at_65 = cost_from_occupancy(values, occupied_threshold=65)
    np.testing.assert_allclose(at_65, [0, 0, 1 / 65, 49 / 65, 0, 0, 0], rtol=1e-6)
    assert (cost_from_occupancy(np.arange(-1, 101), 100) < 1.0).all()
    assert cost_from_occupancy(np.arange(-1, 101), 1).max() == 0.0


@pytest.mark.parametrize('threshold', [0, 101])
def test_cost_from_occupancy_refuses_bad_threshold(threshold):
    with pytest.raises(InvalidConfigError):
        cost_from_occupancy([0, 50], threshold)


# --- the combined layer -------------------------------------------------------------------

def test_cost_layer_from_a_binary_map_is_the_inflation_gradient():
    blocked = np.zeros((9, 40), bool)
    blocked[:, 0] = True  # a wall along x = 0
    layer = cost_layer(blocked, 0.05, 0.3, 0.55, 3.0)
    assert layer.dtype == np.float32 and layer.shape == blocked.shape
    d_m = 0.05 * np.arange(40)
    expected = np.where(d_m <= 0.3 + 1e-12, MAX_COST,
                        np.where(d_m <= 0.55 + 1e-12, np.exp(-3.0 * (d_m - 0.3)), 0.0))
    for row in layer:
        np.testing.assert_allclose(row, expected, rtol=1e-6, atol=0)
    assert (layer < 1).all()


def test_cost_layer_takes_the_larger_of_the_two_sources():
    blocked = np.zeros((3, 30), bool)
    blocked[:, 0] = True
    given = np.zeros((3, 30), np.float32)
    given[:, 4] = 0.01   # below the gradient at 0.2 m (the gradient is MAX_COST there)
    given[:, 8] = 0.9    # above the gradient at 0.4 m (0.74)
    given[:, 20] = 0.3   # where the gradient is 0
    only_gradient = cost_layer(blocked, 0.05, 0.3, 0.55, 3.0)
    both = cost_layer(blocked, 0.05, 0.3, 0.55, 3.0, occupancy_cost=given)
    np.testing.assert_array_equal(both, np.maximum(only_gradient, given))
    assert both[1, 4] == only_gradient[1, 4]
    assert both[1, 8] == np.float32(0.9) > only_gradient[1, 8] > 0.5
    assert both[1, 20] == np.float32(0.3) and only_gradient[1, 20] == 0.0


def test_cost_layer_without_band_keeps_only_the_map_costs():
    blocked = np.zeros((4, 10), bool)
    blocked[0, 0] = True
    given = np.full((4, 10), 0.25, np.float32)
    assert not cost_layer(blocked, 0.05, 0.3, 0.3, 3.0).any()
    np.testing.assert_array_equal(cost_layer(blocked, 0.05, 0.3, 0.2, 3.0, given), given)
    # No obstacle at all: no gradient either.
    assert not cost_layer(np.zeros((4, 10), bool), 0.05, 0.3, 0.55, 3.0).any()


def test_cost_layer_refuses_bad_inputs():
    blocked = np.zeros((4, 5), bool)
    with pytest.raises(InvalidMapError):
        cost_layer(blocked, 0.05, 0.3, 0.55, 3.0, np.zeros((5, 4)))
    with pytest.raises(InvalidMapError):
        cost_layer(blocked, 0.05, 0.3, 0.55, 3.0, np.ones((4, 5)))
    with pytest.raises(InvalidConfigError):
        cost_layer(blocked, 0.0, 0.3, 0.55, 3.0)
    with pytest.raises(InvalidConfigError):
        cost_layer(blocked, 0.05, 0.3, -0.55, 3.0)


# --- GridMap.cost -------------------------------------------------------------------------

def test_grid_cost_defaults_to_none_and_is_validated():
    blocked = np.zeros((2, 3), bool)
    assert GridMap(blocked).cost is None
    grid = GridMap(blocked, cost=np.full((2, 3), 0.5))
    assert grid.cost.dtype == np.float32 and not grid.cost.flags.writeable
    for bad in (np.full((3, 2), 0.5), np.full((2, 3), 1.0), np.full((2, 3), -0.01),
                np.full((2, 3), np.nan), np.full((2, 3), np.inf),
                np.full((2, 3), 1.0 - 1e-12)):  # rounds to 1.0 in float32
        with pytest.raises(InvalidMapError):
            GridMap(blocked, cost=bad)
    with pytest.raises(InvalidMapError):
        GridMap(blocked, cost=[['a', 'b', 'c'], ['d', 'e', 'f']])


def test_grid_cost_is_a_copy():
    source = np.full((2, 3), 0.25, np.float32)
    grid = GridMap(np.zeros((2, 3), bool), cost=source)
    source[:] = 0.75
    assert (grid.cost == np.float32(0.25)).all()


def test_with_cost_with_blocked_and_inflate_keep_the_layer():
    blocked = np.zeros((7, 7), bool)
    blocked[3, 3] = True
    layer = cost_layer(blocked, 0.1, 0.1, 0.35, 3.0)
    grid = GridMap(blocked, 0.1, 1.0, 2.0).with_cost(layer)
    np.testing.assert_array_equal(grid.cost, layer)
    assert (grid.resolution_m, grid.origin_x_m, grid.origin_y_m) == (0.1, 1.0, 2.0)
    moved = grid.with_blocked(np.zeros((7, 7), bool))
    np.testing.assert_array_equal(moved.cost, layer)
    inflated = inflate(grid, 0.1)
    assert inflated.blocked.sum() == 5
    np.testing.assert_array_equal(inflated.cost, layer)
    assert grid.with_cost(None).cost is None


def test_from_occupancy_reads_a_costmap_and_ignores_a_binary_map():
    values = np.array([[0, 10, 50, 98],
                       [99, 100, -1, 0]], dtype=np.int8)
    costmap = GridMap.from_occupancy(values.reshape(-1), 4, 2, 0.05, occupied_threshold=99)
    np.testing.assert_allclose(costmap.cost, [[0, 10 / 99, 50 / 99, 98 / 99], [0, 0, 0, 0]],
                               rtol=1e-6)
    assert costmap.blocked.tolist() == [[False, False, False, False], [True, True, True, False]]
    binary = np.array([0, 100, -1, 0, 0, 100], dtype=np.int8)
    assert GridMap.from_occupancy(binary, 3, 2, 0.05).cost is None
    # A value between free and occupied in a map_server map is a cost too.
    assert GridMap.from_occupancy(np.array([0, 30], np.int8), 2, 1, 0.05).cost is not None


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('resolution_m, robot_radius_m',
                         [(0.05, 0.3), (0.05, 0.25), (0.1, 0.35), (0.03, 0.3)])
def test_the_full_cost_band_is_what_inflation_blocks(seed, resolution_m, robot_radius_m):
    # "Blocked after inflation" and "inside the robot radius" are the same cells, ties included
    # (0.25 m at 0.05 m/cell is 5 cells, reached at offsets (3, 4) and (5, 0)).
    rng = np.random.default_rng(seed)
    blocked = rng.random((30, 40)) < 0.02
    layer = cost_layer(blocked, resolution_m, robot_radius_m, robot_radius_m + 0.25, 3.0)
    inflated = inflate(GridMap(blocked, resolution_m), robot_radius_m).blocked
    np.testing.assert_array_equal(layer == np.float32(MAX_COST), inflated)


@pytest.mark.parametrize('seed', range(6))
def test_cost_layer_kernel_agrees_with_inflation_cost_of_the_distance(seed):
    rng = np.random.default_rng(seed)
    blocked = rng.random((35, 45)) < rng.choice([0.005, 0.02, 0.1])
    resolution_m = float(rng.choice([0.03, 0.05, 0.1]))
    robot, reach, scale = 0.3, float(rng.uniform(0.31, 1.5)), float(rng.uniform(0.0, 10.0))
    layer = cost_layer(blocked, resolution_m, robot, reach, scale)
    reference = inflation_cost(distance_to_obstacles(blocked) * resolution_m, robot, reach, scale)
    np.testing.assert_allclose(layer, reference, rtol=1e-6, atol=0)
    assert ((layer > 0) == (reference > 0)).all()


# --- planning_grid: the one map preparation of the node and aaco_plan ----------------------

def _raw_with_wall() -> GridMap:
    blocked = np.zeros((20, 30), bool)
    blocked[:12, 14] = True
    return GridMap(blocked, 0.05, -1.0, 2.0)


def test_planning_grid_without_a_cost_source_is_plain_inflation():
    raw = _raw_with_wall()
    before = raw.blocked.copy()
    for reach in (0.0, 0.1, 0.15):  # at most robot_radius: no gradient
        grid = planning_grid(raw, 0.15, reach, 3.0)
        assert grid.cost is None
        np.testing.assert_array_equal(grid.blocked, inflate(raw, 0.15).blocked)
        assert (grid.shape, grid.resolution_m, grid.origin_x_m, grid.origin_y_m) == \
            (raw.shape, 0.05, -1.0, 2.0)
    np.testing.assert_array_equal(raw.blocked, before)
    assert raw.cost is None


def test_planning_grid_with_a_gradient_carries_the_cost_layer():
    raw = _raw_with_wall()
    grid = planning_grid(raw, 0.15, 0.55, 3.0)
    np.testing.assert_array_equal(grid.cost, cost_layer(raw.blocked, 0.05, 0.15, 0.55, 3.0))
    np.testing.assert_array_equal(grid.blocked, inflate(raw, 0.15).blocked)
    assert grid.cost[5, 20] == pytest.approx(math.exp(-3.0 * (0.3 - 0.15)), rel=1e-6)
    assert raw.cost is None  # the raw map keeps no layer


def test_planning_grid_keeps_a_costmaps_own_costs():
    values = np.zeros((6, 8), dtype=np.int8)
    values[:, 4] = 100
    values[:, 3] = values[:, 5] = 50
    costmap = GridMap.from_occupancy(values.reshape(-1), 8, 6, 0.05, occupied_threshold=99)
    alone = planning_grid(costmap, 0.0, 0.0, 3.0)
    np.testing.assert_array_equal(alone.cost, costmap.cost)
    np.testing.assert_array_equal(alone.blocked, costmap.blocked)
    both = planning_grid(costmap, 0.0, 0.2, 3.0)
    np.testing.assert_array_equal(
        both.cost, np.maximum(costmap.cost, cost_layer(costmap.blocked, 0.05, 0.0, 0.2, 3.0)))


@pytest.mark.parametrize('args', [(-0.1, 0.5, 3.0), (math.nan, 0.5, 3.0), (0.1, 0.5, -1.0),
                                  (0.1, math.inf, 3.0)])
def test_planning_grid_refuses_bad_numbers(args):
    with pytest.raises(InvalidConfigError):
        planning_grid(_raw_with_wall(), *args)
