"""Tests of aaco_planner.core.objective: J and its parts, clearance, the benchmark cost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.objective import (_obstacle_distances, _row_obstacles, _samples,
                                         mean_inflation_cost, Objective, path_clearance,
                                         path_objective)


def sampled_cost_integral(points: np.ndarray, grid: GridMap, step_m: float) -> float:
    """Midpoint rule with pieces of at most ``step_m``: an independent, converging estimate."""
    total = 0.0
    for a, b in zip(points[:-1], points[1:]):
        length = math.hypot(*(b - a))
        if length == 0.0:
            continue
        n = math.ceil(length / step_m)
        t = (np.arange(n) + 0.5) / n
        xy = a + t[:, None] * (b - a)
        cols = np.clip(np.floor((xy[:, 0] - grid.origin_x_m) / grid.resolution_m).astype(int),
                       0, grid.width - 1)
        rows = np.clip(np.floor((xy[:, 1] - grid.origin_y_m) / grid.resolution_m).astype(int),
                       0, grid.height - 1)
        total += float(grid.cost[rows, cols].astype(np.float64).sum()) * length / n
    return total


def grid_lines_crossed(points: np.ndarray, grid: GridMap) -> int:
    """Count the grid lines a polyline crosses (an upper bound on the cost's jumps)."""
    u = (points[:, 0] - grid.origin_x_m) / grid.resolution_m
    v = (points[:, 1] - grid.origin_y_m) / grid.resolution_m
    return int((np.abs(np.diff(np.floor(u))) + np.abs(np.diff(np.floor(v)))).sum())


# --- path_objective -----------------------------------------------------------------------

def test_length_and_turn_on_hand_worked_paths():
    grid = GridMap(np.zeros((10, 10), bool))
    square = [(1, 1), (4, 1), (4, 5), (1, 5)]  # 3 + 4 + 3, two left turns of 90 degrees
    j = path_objective(square, grid, 0.0, 0.0)
    # No cost layer, no turn weight; the parts are reported unweighted.
    assert j == Objective(10.0, 10.0, 0.0, math.pi)
    j = path_objective(square, grid, 5.0, 2.0)
    assert j.length_m == 10.0 and j.cost == 0.0
    assert j.turn == pytest.approx(math.pi)
    assert j.objective == pytest.approx(10.0 + 2.0 * math.pi)
    # A zig-zag turns left then right: the absolute values add up.
    zigzag = path_objective([(1, 1), (2, 2), (3, 1), (4, 2)], grid, 0.0, 1.0)
    assert zigzag.turn == pytest.approx(math.pi)  # 90 + 90 degrees
    # Going back the same way is a turn of pi.
    assert path_objective([(1, 1), (3, 1), (2, 1)], grid, 0, 1).turn == pytest.approx(math.pi)
    # Collinear and repeated points do not turn.
    straight = path_objective([(1, 1), (2, 1), (2, 1), (3, 1), (5, 1)], grid, 0.0, 1.0)
    assert straight.turn == 0.0 and straight.length_m == 4.0
    single = path_objective([(1, 1)], grid, 1.0, 1.0)
    assert single == Objective(0.0, 0.0, 0.0, 0.0)


def test_cost_integral_on_hand_worked_paths():
    # 3 x 4 cells of 0.5 m from origin (-1, 2); cost by cell.
    cost = np.array([[0.0, 0.2, 0.4, 0.6],
                     [0.1, 0.3, 0.5, 0.7],
                     [0.0, 0.0, 0.9, 0.0]], np.float32)
    grid = GridMap(np.zeros((3, 4), bool), 0.5, -1.0, 2.0, cost=cost)

    def world(col, row):
        return (-1.0 + 0.5 * col, 2.0 + 0.5 * row)

    # Along row 0 from the centre of col 0 to the centre of col 3:
    # 0.25 m in col 0, 0.5 m in cols 1 and 2, 0.25 m in col 3.
    j = path_objective([world(0.5, 0.5), world(3.5, 0.5)], grid, 2.0, 0.0)
    expected = 0.25 * 0.0 + 0.5 * 0.2 + 0.5 * 0.4 + 0.25 * 0.6
    assert j.cost == pytest.approx(expected, rel=1e-6)
    assert j.length_m == pytest.approx(1.5)
    assert j.objective == pytest.approx(1.5 + 2.0 * expected, rel=1e-6)
    # The diagonal through the corners of (0, 0), (1, 1), (2, 2): sqrt(2)/2 m in each.
    diagonal = path_objective([world(0, 0), world(3, 3)], grid, 1.0, 0.0)
    assert diagonal.cost == pytest.approx(math.sqrt(0.5) * (0.0 + 0.3 + 0.9), rel=1e-6)
    # On the grid line between rows 0 and 1 a piece counts for the row above (1).
    on_line = path_objective([world(0, 1), world(4, 1)], grid, 1.0, 0.0)
    assert on_line.cost == pytest.approx(0.5 * (0.1 + 0.3 + 0.5 + 0.7), rel=1e-6)
    # Backwards gives the same integral.
    back = path_objective([world(3, 3), world(0, 0)], grid, 1.0, 0.0)
    assert back.cost == pytest.approx(diagonal.cost, rel=1e-12)
    # A steep segment inside one column: 0.25 m in row 0 (0.2), 0.5 m in row 1 (0.3),
    # 0.25 m in row 2 (0.0).
    steep = path_objective([world(1.5, 0.5), world(1.5, 2.5)], grid, 1.0, 0.0)
    assert steep.cost == pytest.approx(0.25 * 0.2 + 0.5 * 0.3, rel=1e-6)


@pytest.mark.parametrize('seed', range(6))
def test_cost_integral_matches_sampling_as_the_step_shrinks(seed):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(3, 30, size=2)
    resolution = float(rng.choice([0.05, 0.1, 1.0]))
    grid = GridMap(np.zeros((height, width), bool), resolution, -3.0, 1.5,
                   cost=rng.random((height, width)) * 0.999)
    size = np.array([width, height]) * resolution
    points = np.array([-3.0, 1.5]) + rng.random((int(rng.integers(2, 8)), 2)) * size
    exact = path_objective(points, grid, 1.0, 0.0).cost
    jumps = grid_lines_crossed(points, grid) + len(points)
    errors = []
    for step_m in (resolution / 10, resolution / 100, resolution / 1000):
        error = abs(sampled_cost_integral(points, grid, step_m) - exact)
        # Each jump of the piecewise-constant cost spoils at most one sample piece.
        assert error <= jumps * step_m + 1e-9
        errors.append(error)
    assert errors[-1] <= 1e-3 * jumps * resolution + 1e-9


def test_zero_weights_give_the_length_exactly():
    rng = np.random.default_rng(3)
    grid = GridMap(np.zeros((20, 20), bool), 0.05, cost=rng.random((20, 20)) * 0.9)
    points = rng.random((12, 2))
    j = path_objective(points, grid, 0.0, 0.0)
    steps = np.diff(points, axis=0)
    assert j.objective == float(np.hypot(steps[:, 0], steps[:, 1]).sum()) == j.length_m
    assert j.cost > 0.0 and j.turn > 0.0


def test_objective_refuses_bad_input():
    grid = GridMap(np.zeros((4, 4), bool), 0.5, cost=np.zeros((4, 4)))
    with pytest.raises(ValueError, match='outside'):
        path_objective([(0.1, 0.1), (2.1, 0.1)], grid, 1.0, 1.0)
    with pytest.raises(ValueError, match='outside'):
        path_objective([(-0.1, 0.1)], grid, 1.0, 1.0)
    path_objective([(0.0, 0.0), (2.0, 2.0)], grid, 1.0, 1.0)  # the map's corners are on it
    for bad in ([], [(0, 0, 0)], [(math.nan, 0)]):
        with pytest.raises(ValueError):
            path_objective(bad, grid, 1.0, 1.0)
    for weights in ((-1.0, 0.0), (0.0, math.inf), ('a', 0.0)):
        with pytest.raises(InvalidConfigError):
            path_objective([(0.1, 0.1)], grid, *weights)


# --- sampling -----------------------------------------------------------------------------

def test_samples_are_at_most_a_step_apart_and_weigh_the_length():
    points = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.1, 0.0234], [0.5, 0.3]])
    samples, weights = _samples(points, 0.01)
    gaps = np.hypot(*np.diff(samples, axis=0).T)
    assert gaps.max() <= 0.01 + 1e-12 and gaps.min() > 0.0
    for vertex in points:
        assert np.hypot(*(samples - vertex).T).min() < 1e-12
    assert weights.sum() == pytest.approx(0.1 + 0.0234 + math.hypot(0.4, 0.3 - 0.0234))
    only, w = _samples(points[:1], 0.01)
    assert only.tolist() == [[0.0, 0.0]] and w.tolist() == [0.0]


# --- clearance ----------------------------------------------------------------------------

def brute_force_obstacle_distance(blocked, u, v, to_square):
    obstacles = np.argwhere(blocked) + 0.5  # (row, col) centres in cells
    if len(obstacles) == 0:
        return np.full(len(u), np.inf)
    dx = np.abs(u[:, None] - obstacles[None, :, 1])
    dy = np.abs(v[:, None] - obstacles[None, :, 0])
    if to_square:
        dx, dy = np.maximum(dx - 0.5, 0.0), np.maximum(dy - 0.5, 0.0)
    return np.sqrt(dx ** 2 + dy ** 2).min(axis=1)


@pytest.mark.parametrize('seed', range(10))
@pytest.mark.parametrize('to_square', [False, True])
def test_obstacle_distances_match_brute_force(seed, to_square):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(1, 30, size=2)
    blocked = rng.random((height, width)) < rng.choice([0.0, 0.01, 0.05, 0.3])
    # Points inside the map, on cell centres and edges, and outside it.
    u = rng.uniform(-3, width + 3, 200)
    v = rng.uniform(-3, height + 3, 200)
    u[:20] = np.round(u[:20] * 2) / 2
    got = _obstacle_distances(*_row_obstacles(blocked), u, v, to_square)
    np.testing.assert_allclose(got, brute_force_obstacle_distance(blocked, u, v, to_square),
                               rtol=1e-12, atol=1e-12)


def test_clearance_tells_the_robot_radius_from_one_centimetre_less():
    blocked = np.zeros((40, 60), bool)
    blocked[20, 30] = True  # one obstacle cell, centre at (1.525, 1.025) with origin 0
    raw = GridMap(blocked, 0.05)
    cx, cy = raw.cell_to_world(20, 30)
    for offset_m in (0.30, 0.29):
        # A straight path passing the obstacle's centre at offset_m; no vertex above it.
        path = [(cx - 1.2345, cy + offset_m), (cx + 0.9876, cy + offset_m)]
        low, mean = path_clearance(path, raw)
        assert offset_m <= low < offset_m + 1e-4
        assert mean > low
        low_square, _ = path_clearance(path, raw, to_square=True)
        assert low_square == pytest.approx(offset_m - 0.025, abs=1e-4)
    assert path_clearance([(cx, cy + 0.3)], raw) == pytest.approx((0.3, 0.3), abs=1e-12)


def mean_over_wall_offsets(function, distance_m, spacing_m=0.05):
    """Average ``function`` of the distance along a line parallel to a row of centres."""
    along = np.linspace(0.0, spacing_m / 2, 100_001)  # distance to the nearest centre along
    return float(np.mean(function(np.hypot(distance_m, along))))


def test_clearance_along_a_wall_and_without_obstacles():
    blocked = np.zeros((30, 50), bool)
    blocked[0, :] = True  # a wall whose centres lie at y = 0.025 m, x = 0.025 + 0.05 k
    raw = GridMap(blocked, 0.05, 0.0, 0.0)
    # 0.4 m from the wall's line of centres; samples every 0.01 m from x = 0.2, so the
    # nearest sample to a centre's abscissa (0.225, ...) is 0.005 m from it.
    path = [(0.2, 0.425), (2.2, 0.425)]
    low, mean = path_clearance(path, raw)
    assert low == pytest.approx(math.hypot(0.4, 0.005), abs=1e-12)
    # The samples see the centres at offsets 0.025, 0.015, 0.005, 0.005, 0.015 m along.
    offsets = np.array([0.025, 0.015, 0.005, 0.005, 0.015])
    assert mean == pytest.approx(np.hypot(0.4, offsets).mean(), abs=1e-6)
    # Finer samples converge to the mean over the continuous line.
    _, fine_mean = path_clearance(path, raw, step_m=0.0005)
    assert fine_mean == pytest.approx(mean_over_wall_offsets(lambda d: d, 0.4), abs=1e-6)
    assert fine_mean - 0.4 == pytest.approx(0.025 ** 2 / 3 / (2 * 0.4), rel=0.01)
    # To the cells' squares the distance is constant: 0.4 - 0.025 m.
    assert path_clearance(path, raw, to_square=True) == pytest.approx((0.375, 0.375), abs=1e-12)
    # Moving away from a centre (x = 1.025) linearly from 0.4 m to 1.0 m: the mean is 0.7 m.
    low, mean = path_clearance([(1.025, 0.425), (1.025, 1.025)], raw)
    assert low == pytest.approx(0.4, abs=1e-12) and mean == pytest.approx(0.7, abs=1e-9)
    empty = GridMap(np.zeros((5, 5), bool), 0.05)
    assert path_clearance(path, empty) == (math.inf, math.inf)
    with pytest.raises(ValueError):
        path_clearance(path, raw, step_m=0.0)


def test_mean_inflation_cost_along_hand_worked_paths():
    blocked = np.zeros((40, 80), bool)
    blocked[0, :] = True
    raw = GridMap(blocked, 0.05)
    wall_y = 0.025

    def along(distance_m):
        return [(0.5, wall_y + distance_m), (3.5, wall_y + distance_m)]

    def nav2(d):
        return np.where(d <= 0.55, np.exp(-3.0 * (d - 0.3)), 0.0)

    for distance_m in (0.31, 0.4, 0.5):
        expected = mean_over_wall_offsets(nav2, distance_m)
        cost = mean_inflation_cost(along(distance_m), raw, 0.3, 0.55, 3.0)
        assert cost == pytest.approx(expected, rel=1e-3) and cost < 1.0
        fine = mean_inflation_cost(along(distance_m), raw, 0.3, 0.55, 3.0, step_m=0.0005)
        assert fine == pytest.approx(expected, rel=1e-5)
    assert mean_inflation_cost(along(0.6), raw, 0.3, 0.55, 3.0) == 0.0
    # Straight away from a centre, from 0.3 m to 0.9 m: the integral of
    # exp(-3 (d - 0.3)) over [0.3, 0.55], divided by 0.6 m.
    ramp = [(1.025, wall_y + 0.3), (1.025, wall_y + 0.9)]
    expected = (1.0 - math.exp(-3.0 * 0.25)) / 3.0 / 0.6
    # The trapezoid rule smears the cost's jump to 0 at 0.55 m over one step.
    jump = math.exp(-3.0 * 0.25) / 0.6
    for step_m in (0.01, 0.001, 0.0001):
        cost = mean_inflation_cost(ramp, raw, 0.3, 0.55, 3.0, step_m=step_m)
        assert cost == pytest.approx(expected, abs=jump * step_m / 2 + 1e-6)
