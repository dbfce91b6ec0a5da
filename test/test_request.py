"""Tests of aaco_planner.core.request: the one request path of the node and aaco_plan (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.budget import estimate_plan_memory_mb
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.endpoints import path_with_exact_ends, polyline_is_free, \
    polyline_length_m
from aaco_planner.core.errors import cell_text, GoalOccupiedError, GoalOutsideMapError, \
    InvalidRequestError, MemoryBudgetError, NoPathError, PathTooLongError, PlanningError, \
    StartEqualsGoalError, StartOccupiedError, StartOutsideMapError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.inflation import planning_grid
from aaco_planner.core.request import bounds_text, free_cell_count, plan_request, \
    prepare_map, PreparedMap, SAME_CELL_REASON, SAME_POINT_M

RES = 0.1
ORIGIN = (-1.0, 2.0)
RADIUS = 0.2
CONFIG = PlannerConfig(ant_count=10, max_iterations=10, seed=1)


def room_map() -> GridMap:
    """Return a 6 m x 6 m map: a solid block and a closed box (free inside, unreachable)."""
    blocked = np.zeros((60, 60), dtype=bool)
    blocked[5:25, 30:50] = True          # the block: x 2..4 m, y 2.5..4.5 m
    blocked[38, 3:23] = blocked[57, 3:23] = True
    blocked[38:58, 3] = blocked[38:58, 22] = True
    return GridMap(blocked, RES, *ORIGIN)


def world(row: float, col: float) -> tuple[float, float]:
    """Return the world point of (fractional) cell coordinates on room_map."""
    return (ORIGIN[0] + col * RES, ORIGIN[1] + row * RES)


FREE_A = world(5.3, 5.6)
FREE_B = world(52.2, 55.7)
IN_BLOCK = world(15.5, 40.5)        # 1 m from free space (more after inflation)
IN_BOX = world(47.5, 12.5)          # free, but inside the closed box


@pytest.fixture(scope='module')
def prepared() -> PreparedMap:
    return prepare_map(room_map(), robot_radius_m=RADIUS)


# ---------------------------------------------------------------------------
# prepare_map


def test_prepare_map_builds_what_depends_on_the_map():
    raw = room_map()
    ready = prepare_map(raw, robot_radius_m=RADIUS, inflation_radius_m=0.5,
                        cost_scaling_factor=2.0, replan_cache_mb=5.0)
    expected = planning_grid(raw, RADIUS, 0.5, 2.0)
    assert ready.raw is raw
    np.testing.assert_array_equal(ready.grid.blocked, expected.blocked)
    np.testing.assert_array_equal(ready.grid.cost, expected.cost)
    assert ready.planner.grid is ready.grid and ready.planner.raw_grid is raw
    assert ready.free_cells == int((~expected.blocked).sum()) < free_cell_count(raw)
    assert (ready.robot_radius_m, ready.inflation_radius_m, ready.cost_scaling_factor) == \
        (RADIUS, 0.5, 2.0)
    assert ready.bounds_text() == bounds_text(ready.grid) == \
        'x -1.000..5.000 m, y 2.000..8.000 m'


def test_prepare_map_refuses_a_map_too_large_for_its_cells_before_inflating(monkeypatch):
    from aaco_planner.core import request

    raw = room_map()
    estimate = estimate_plan_memory_mb(60, 60, 0, CONFIG)  # the cells alone, no free cell
    inflated = []
    monkeypatch.setattr(request, 'planning_grid', lambda *a: inflated.append(a))
    with pytest.raises(MemoryBudgetError) as info:
        prepare_map(raw, robot_radius_m=RADIUS, max_planning_memory_mb=estimate * 0.99,
                    config=CONFIG)
    assert inflated == []
    exc = info.value
    assert exc.code == 'memory_budget'
    assert exc.estimate_mb == pytest.approx(estimate) and exc.budget_mb == estimate * 0.99
    assert f'needs an estimated {estimate:.0f} MiB per plan for its cells alone' in str(exc)
    assert '60 x 60 map' in str(exc) and 'max_planning_memory_mb' in str(exc)


def test_prepare_map_estimates_from_the_inflated_free_cells():
    # Issue 20: the estimate of the grid the plans run on, not of the map before inflation.
    raw = room_map()
    inflated_free = free_cell_count(planning_grid(raw, RADIUS, 0.0, 3.0))
    assert inflated_free < free_cell_count(raw)
    estimate = estimate_plan_memory_mb(60, 60, inflated_free, CONFIG)
    before_inflation = estimate_plan_memory_mb(60, 60, free_cell_count(raw), CONFIG)
    ready = prepare_map(raw, robot_radius_m=RADIUS, config=CONFIG,
                        max_planning_memory_mb=(estimate + before_inflation) / 2.0)
    assert ready.free_cells == inflated_free
    with pytest.raises(MemoryBudgetError) as info:
        prepare_map(raw, robot_radius_m=RADIUS, max_planning_memory_mb=estimate * 0.99,
                    config=CONFIG)
    assert info.value.estimate_mb == pytest.approx(estimate)
    assert f'{inflated_free} free cells after inflation' in str(info.value)


# ---------------------------------------------------------------------------
# plan_request: a path


def test_a_plan_runs_from_the_exact_start_to_the_exact_goal(prepared):
    outcome = plan_request(prepared, FREE_A, FREE_B, CONFIG)
    assert outcome.code == 'success' and outcome.result is not None
    assert outcome.reason == outcome.result.reason
    points = outcome.points_xy
    assert points.dtype == np.float64 and points.shape[1] == 2 and len(points) >= 2
    assert tuple(points[0]) == FREE_A and tuple(points[-1]) == FREE_B
    assert outcome.length_m == polyline_length_m(points)
    assert outcome.length_m >= math.dist(FREE_A, FREE_B)
    np.testing.assert_array_equal(
        points, path_with_exact_ends(prepared.grid, outcome.result.waypoints_world, FREE_A,
                                     FREE_B))
    assert polyline_is_free(prepared.grid, points)
    again = plan_request(prepared, list(FREE_A), np.array(FREE_B), CONFIG)
    np.testing.assert_array_equal(again.points_xy, points)  # same seed, same answer


def test_two_points_in_one_free_cell_get_the_straight_segment(prepared):
    start = world(5.1, 5.2)
    goal = world(5.9, 5.7)
    assert prepared.grid.world_to_cell(*start) == prepared.grid.world_to_cell(*goal)
    outcome = plan_request(prepared, start, goal, CONFIG, max_planning_memory_mb=1e-9)
    assert (outcome.code, outcome.reason, outcome.result) == ('success', SAME_CELL_REASON, None)
    np.testing.assert_array_equal(outcome.points_xy, np.array([start, goal]))
    assert outcome.length_m == polyline_length_m(outcome.points_xy) == math.dist(start, goal)


def test_a_blocked_start_that_escapes_names_its_new_cell_with_metres(prepared):
    grid = prepared.grid
    # Just inside the inflation of the block's lower edge (row 5 is the block's first row).
    start = world(3.5, 40.5)
    assert grid.blocked[grid.world_to_cell(*start)]
    outcome = plan_request(prepared, start, FREE_A, CONFIG)
    result = outcome.result
    assert result.start_cell != result.requested_start_cell
    assert f'start moved to free cell {cell_text(result.start_cell, grid)}' in outcome.reason
    assert ' m' in cell_text(result.start_cell, grid)
    # The escaped start keeps its cell's centre: the exact point is in a blocked cell.
    assert tuple(outcome.points_xy[0]) == grid.cell_to_world(*result.start_cell)


def test_the_replan_cache_of_the_prepared_map_serves_the_second_request():
    ready = prepare_map(room_map(), robot_radius_m=RADIUS, replan_cache_mb=50.0)
    first = plan_request(ready, FREE_A, FREE_B, CONFIG)
    second = plan_request(ready, world(6.5, 8.5), FREE_B, CONFIG)
    assert not first.result.reused and second.result.reused


# ---------------------------------------------------------------------------
# plan_request: refusals, in their order


@pytest.mark.parametrize('point', [(math.nan, 3.0), (0.0, math.inf), (-math.inf, 1.0),
                                   ('a', 'b'), (1.0,), None, (1.0, 2.0, 3.0)])
def test_points_that_are_not_two_finite_numbers_are_invalid_requests(prepared, point):
    with pytest.raises(InvalidRequestError, match='start') as info:
        plan_request(prepared, point, FREE_B, CONFIG)
    assert info.value.code == 'invalid_request'
    with pytest.raises(InvalidRequestError, match='goal'):
        plan_request(prepared, FREE_A, point, CONFIG)
    # Checked before the bounds: a bad start with a goal outside is the start's error.
    with pytest.raises(InvalidRequestError, match='start'):
        plan_request(prepared, point, (100.0, 100.0), CONFIG)


@pytest.mark.parametrize('point', [(-1.01, 2.5), (2.0, 1.99), (5.0, 5.0), (1.0, 8.0),
                                   (100.0, 100.0), (1e308, 3.0), (2.0, -1e308)])
def test_points_outside_the_map_name_the_point_and_the_extent(prepared, point):
    # Issue 20: a huge coordinate in 7 digits, not 300.
    shown = [f'{v:.3f}' if abs(v) < 1e6 else f'{v:.7g}' for v in point]
    text = f'({shown[0]}, {shown[1]}) m is outside the map ' \
           f'(x -1.000..5.000 m, y 2.000..8.000 m)'
    with pytest.raises(StartOutsideMapError) as info:
        plan_request(prepared, point, FREE_B, CONFIG)
    assert str(info.value) == f'start {text}'
    assert info.value.code == 'start_outside_map' and info.value.point_xy_m == point
    assert info.value.cell is None
    with pytest.raises(GoalOutsideMapError) as info:
        plan_request(prepared, FREE_A, point, CONFIG)
    assert str(info.value) == f'goal {text}'
    assert info.value.code == 'goal_outside_map' and info.value.point_xy_m == point
    # The start is checked first, and both before start = goal.
    with pytest.raises(StartOutsideMapError):
        plan_request(prepared, point, point, CONFIG)


def test_start_equal_to_goal_is_refused(prepared):
    with pytest.raises(StartEqualsGoalError) as info:
        plan_request(prepared, FREE_A, FREE_A, CONFIG)
    exc = info.value
    assert exc.code == 'start_equals_goal' and exc.point_xy_m == FREE_A
    assert str(exc) == (f'start and goal are the same point ({FREE_A[0]:.3f}, '
                        f'{FREE_A[1]:.3f}) m: nothing to plan')
    near = (FREE_A[0] + SAME_POINT_M * 0.5, FREE_A[1])
    with pytest.raises(StartEqualsGoalError):
        plan_request(prepared, FREE_A, near, CONFIG)
    # A blocked point equal to itself is refused the same way, before the planner looks.
    with pytest.raises(StartEqualsGoalError):
        plan_request(prepared, IN_BLOCK, IN_BLOCK, CONFIG)


def test_a_blocked_start_beyond_the_escape_names_its_cell(prepared):
    grid = prepared.grid
    cell = grid.world_to_cell(*IN_BLOCK)
    with pytest.raises(StartOccupiedError) as info:
        plan_request(prepared, IN_BLOCK, FREE_B, CONFIG)
    exc = info.value
    assert exc.code == 'start_occupied' and exc.cell == cell
    assert exc.radius_m == CONFIG.start_escape_m
    x_m, y_m = grid.cell_to_world(*cell)
    assert f'start cell (row {cell[0]}, col {cell[1]}) at (x {x_m:.3f}, y {y_m:.3f}) m is ' \
           f'blocked' in str(exc)
    assert f'start_escape_m = {CONFIG.start_escape_m} m' in str(exc)


def test_a_blocked_goal_beyond_the_tolerance_names_its_cell(prepared):
    grid = prepared.grid
    cell = grid.world_to_cell(*IN_BLOCK)
    config = CONFIG.replace(goal_tolerance_m=0.8)
    with pytest.raises(GoalOccupiedError) as info:
        plan_request(prepared, FREE_A, IN_BLOCK, config)
    exc = info.value
    assert exc.code == 'goal_occupied' and exc.cell == cell and exc.radius_m == 0.8
    assert f'goal cell {cell_text(cell, grid)} is blocked' in str(exc)
    assert 'goal_tolerance_m = 0.8 m' in str(exc)
    # Within reach of free space the goal moves instead.
    moved = plan_request(prepared, FREE_A, IN_BLOCK, CONFIG.replace(goal_tolerance_m=2.0))
    assert 'goal moved to free cell (row ' in moved.reason and ' m' in moved.reason


def test_no_path_names_both_cells(prepared):
    grid = prepared.grid
    with pytest.raises(NoPathError) as info:
        plan_request(prepared, FREE_A, IN_BOX, CONFIG)
    exc = info.value
    assert exc.code == 'no_path'
    assert exc.start_cell == grid.world_to_cell(*FREE_A)
    assert exc.goal_cell == grid.world_to_cell(*IN_BOX)
    assert str(exc) == (f'no path from cell {cell_text(exc.start_cell, grid)} to cell '
                        f'{cell_text(exc.goal_cell, grid)}: they are not connected on the '
                        'inflated map')


def test_the_plan_memory_estimate_refuses_a_request(prepared):
    estimate = estimate_plan_memory_mb(60, 60, prepared.free_cells, CONFIG)
    with pytest.raises(MemoryBudgetError) as info:
        plan_request(prepared, FREE_A, FREE_B, CONFIG, max_planning_memory_mb=estimate * 0.99)
    exc = info.value
    assert exc.code == 'memory_budget' and exc.estimate_mb == pytest.approx(estimate)
    assert str(exc) == (f'this plan needs an estimated {estimate:.0f} MiB on the 60 x 60 map, '
                        f'over max_planning_memory_mb = {estimate * 0.99:g} MiB '
                        '(downsample_factor lowers it)')
    coarse = CONFIG.replace(downsample_factor=3)
    assert estimate_plan_memory_mb(60, 60, prepared.free_cells, coarse) < estimate * 0.99
    assert plan_request(prepared, FREE_A, FREE_B, coarse,
                        max_planning_memory_mb=estimate * 0.99).code == 'success'


# ---------------------------------------------------------------------------
# the structured errors


def test_cell_text_gives_row_col_and_the_centre():
    grid = GridMap(np.zeros((500, 300), dtype=bool), 0.01, origin_x_m=1.155, origin_y_m=-5.95)
    x_m, y_m = 1.155 + 205.5 * 0.01, -5.95 + 444.5 * 0.01
    assert cell_text((444, 205)) == '(row 444, col 205)'
    assert cell_text((444, 205), grid) == f'(row 444, col 205) at (x {x_m:.3f}, y {y_m:.3f}) m'
    assert cell_text(np.array([1, 2]), grid).startswith('(row 1, col 2) at (x 1.180, y -5.9')


def test_errors_take_only_their_own_fields():
    exc = PathTooLongError('too long', waypoints=12, max_poses=10)
    assert (exc.code, exc.waypoints, exc.max_poses, str(exc)) == \
        ('path_too_long', 12, 10, 'too long')
    assert StartOccupiedError('blocked').cell is None  # a plain message still works
    with pytest.raises(TypeError, match='no field'):
        NoPathError('x', cell=(1, 2))
    with pytest.raises(TypeError, match='no field'):
        PlanningError('x', code='other')


# ---------------------------------------------------------------------------
# aaco_plan answers through the request path


def _small_map_file(folder) -> str:
    """Write an 8 x 10 map_server map at 0.5 m/cell, origin (-1, -2), free but one block."""
    pixels = np.full((8, 10), 254, dtype=np.uint8)
    pixels[0:3, 7:10] = 0
    (folder / 'small.pgm').write_bytes(b'P5\n10 8\n255\n' + pixels.tobytes())
    path = folder / 'small.yaml'
    path.write_text('image: small.pgm\nresolution: 0.5\norigin: [-1.0, -2.0, 0.0]\n'
                    'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return str(path)


def _aaco_plan(capsys, *argv) -> tuple[int, dict]:
    import json

    from aaco_planner import cli

    code = cli.main([str(a) for a in argv] + ['--json'])
    return code, json.loads(capsys.readouterr().out)


def test_aaco_plan_gives_the_same_cell_answer_with_every_key_of_a_plan(tmp_path, capsys):
    map_file = _small_map_file(tmp_path)
    code, planned = _aaco_plan(capsys, map_file, '--world', '--start', 0.1, 0.1, '--goal',
                               3.3, 0.2, '--seed', 1)
    assert code == 0 and planned['source'] in ('astar', 'colony')
    code, same = _aaco_plan(capsys, map_file, '--world', '--start', 0.1, 0.1, '--goal', 0.3,
                            0.2)
    assert code == 0
    assert same.keys() == planned.keys()
    assert (same['status'], same['reason'], same['source']) == ('success', SAME_CELL_REASON, '')
    assert same['path_world'] == [[0.1, 0.1], [0.3, 0.2]]
    assert same['length_m'] == math.dist((0.1, 0.1), (0.3, 0.2))
    assert same['waypoints_cells'] == [[2, 4]] and same['iterations'] == 0


@pytest.mark.parametrize('ends, error_code', [
    (['--start', 1, 1, '--goal', 1, 1], 'start_equals_goal'),
    (['--world', '--start', 'nan', 0.1, '--goal', 3.3, 0.2], 'invalid_request'),
    (['--world', '--start', 0.1, 0.1, '--goal', 4.0, 0.2], 'goal_outside_map'),
])
def test_aaco_plan_refuses_with_the_request_paths_codes(tmp_path, capsys, ends, error_code):
    code, answer = _aaco_plan(capsys, _small_map_file(tmp_path), *ends)
    assert code == 2 and answer['status'] == 'error' and answer['code'] == error_code
