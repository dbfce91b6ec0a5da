"""Tests of aaco_planner.core.request.plan_tour_request: a tour in world coordinates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core import GridMap, PlannerConfig
from aaco_planner.core.endpoints import polyline_is_free, polyline_length_m
from aaco_planner.core.errors import (InvalidRequestError, MemoryBudgetError,
                                      PlanningCancelledError, StartOutsideMapError)
from aaco_planner.core.request import plan_tour_request, prepare_map
from aaco_planner.core.tours import (StopOccupiedError, StopOutsideMapError,
                                     StopUnreachableError, TooManyStopsError)

CONFIG = PlannerConfig(seed=1, algorithm='astar', goal_tolerance_m=0.0)


def _prepared(walls=True, split=False):
    """Return a 3 m x 2 m map at 0.1 m: a wall at x = 1.0..1.1 m, y = 0.5..1.5 m (and a split)."""
    blocked = np.zeros((20, 30), bool)
    if walls:
        blocked[5:15, 10] = True
    if split:
        blocked[:, 20] = True
    return prepare_map(GridMap(blocked, 0.1), robot_radius_m=0.0)


def test_the_polyline_passes_every_exact_stop_in_the_order():
    prepared = _prepared()
    start, stops, end = (0.05, 0.05), [(2.53, 1.52), (0.51, 1.83), (2.91, 0.12)], (1.57, 1.04)
    outcome = plan_tour_request(prepared, start, stops, CONFIG, end_xy=end)
    assert outcome.code == 'success'
    assert sorted(outcome.order) == [0, 1, 2]
    assert outcome.tour.order_exact
    points = outcome.points_xy
    assert points[0].tolist() == list(start) and points[-1].tolist() == list(end)
    visited = [stops[k] for k in outcome.order] + [end]
    assert len(outcome.stop_point_index) == len(visited)
    assert np.diff(outcome.stop_point_index).min() > 0
    for index, stop in zip(outcome.stop_point_index, visited):
        assert points[index].tolist() == list(stop)
    assert polyline_is_free(prepared.grid, points)
    assert outcome.length_m == pytest.approx(polyline_length_m(points))
    # Not shorter than the straight lines through the stops in that order.
    straight = polyline_length_m(np.array([start] + visited))
    assert outcome.length_m >= straight - 1e-9
    # The best order: no other order of the three free stops is shorter on the matrix.
    assert outcome.tour.order_cost == pytest.approx(min(
        outcome.tour.order_cost,
        *[plan_tour_request(prepared, start, [stops[k] for k in perm], CONFIG,
                            end_xy=end).tour.order_cost
          for perm in ((1, 0, 2), (2, 1, 0))]))


def test_a_stop_in_the_start_cell_and_a_repeated_stop_join_cleanly():
    prepared = _prepared()
    outcome = plan_tour_request(prepared, (0.05, 0.05), [(0.06, 0.07), (2.0, 0.3), (2.0, 0.3)],
                                CONFIG)
    points = outcome.points_xy
    assert np.all(np.any(np.diff(points, axis=0) != 0.0, axis=1))  # no repeated point
    assert [points[i].tolist() for i in outcome.stop_point_index] == \
        [[0.06, 0.07], [2.0, 0.3], [2.0, 0.3]]
    assert outcome.stop_point_index[1] == outcome.stop_point_index[2]


def test_every_bad_stop_is_named_with_its_index_and_why():
    prepared = _prepared()
    with pytest.raises(StopOutsideMapError) as caught:
        plan_tour_request(prepared, (0.05, 0.05), [(5.0, 5.0), (0.5, 0.5), (1.05, 1.0)],
                          CONFIG, end_xy=(-1.0, 0.0))
    exc = caught.value
    assert exc.code == 'stop_outside_map' and exc.index == 0
    assert [(index, why) for index, why, _ in exc.problems] == \
        [(0, 'outside_map'), (2, 'occupied'), (None, 'outside_map')]
    text = str(exc)
    assert text.startswith('3 bad stop(s): ')
    assert 'stop 0 (5.000, 5.000) m is outside the map' in text
    assert 'stop 2 (1.050, 1.000) m is blocked' in text
    assert 'the end stop (-1.000, 0.000) m is outside the map' in text
    assert 'x 0.000..3.000 m, y 0.000..2.000 m' in text
    with pytest.raises(StopOccupiedError) as caught:
        plan_tour_request(prepared, (0.05, 0.05), [(0.5, 0.5), (1.05, 1.0)], CONFIG)
    assert caught.value.index == 1 and 'goal_tolerance = 0 m' in str(caught.value)
    # Within the goal tolerance of a free cell a blocked stop moves there.
    moved = plan_tour_request(prepared, (0.05, 0.05), [(0.5, 0.5), (1.05, 1.0)],
                              CONFIG.replace(goal_tolerance_m=0.2))
    assert moved.code == 'success'


def test_an_unreachable_stop_is_named():
    prepared = _prepared(split=True)
    with pytest.raises(StopUnreachableError) as caught:
        plan_tour_request(prepared, (0.05, 0.05), [(0.5, 0.5), (2.5, 0.5), (2.6, 1.5)], CONFIG)
    exc = caught.value
    assert [(index, why) for index, why, _ in exc.problems] == \
        [(1, 'unreachable'), (2, 'unreachable')]
    assert 'stop 1 (2.500, 0.500) m cannot be reached from the start (0.050, 0.050) m' \
        in str(exc)


def test_the_request_checks_run_before_any_field():
    prepared = _prepared()
    stops = [(0.5, 0.5), (2.0, 1.0), (2.5, 0.3)]
    with pytest.raises(TooManyStopsError, match='4 stops .* max_tour_stops = 3'):
        plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG, end_xy=(1.5, 1.9), max_stops=3)
    assert plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG, max_stops=3).order
    with pytest.raises(InvalidRequestError, match='at least one stop'):
        plan_tour_request(prepared, (0.05, 0.05), [], CONFIG)
    with pytest.raises(InvalidRequestError, match='stop 1'):
        plan_tour_request(prepared, (0.05, 0.05), [(0.5, 0.5), (math.nan, 1.0)], CONFIG)
    with pytest.raises(StartOutsideMapError, match=r'x 0\.000\.\.3\.000 m'):
        plan_tour_request(prepared, (-0.5, 0.05), stops, CONFIG)
    with pytest.raises(MemoryBudgetError, match='max_planning_memory_mb'):
        plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG, max_planning_memory_mb=1e-3)
    with pytest.raises(PlanningCancelledError):
        plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG, should_stop=lambda: True)


def test_tour_exact_limit_decides_the_solver():
    prepared = _prepared()
    stops = [(0.5, 0.5), (2.0, 1.0), (2.5, 0.3), (0.4, 1.7), (2.8, 1.8)]
    exact = plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG)
    assert exact.tour.order_method == 'held_karp' and exact.tour.order_exact
    colony = plan_tour_request(prepared, (0.05, 0.05), stops, CONFIG.replace(tour_exact_limit=3))
    assert colony.tour.order_method == 'colony' and not colony.tour.order_exact
    assert colony.tour.order_cost >= exact.tour.order_cost - 1e-9


def test_what_the_front_ends_import_before_warm_up_registers_the_order_kernels():
    """aaco_plan imports core.request before jit.warm_up; so does the node (ros.requests)."""
    import subprocess
    import sys
    code = '\n'.join([
        'from aaco_planner.core import jit',
        'import aaco_planner.core.request',
        'print(sorted(f"{f.__module__}:{f.__name__}" for f in jit._WARM_UPS'
        ' if "ordering" in f.__module__))',
    ])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['aaco_planner.core.ordering:_warm_up']"
