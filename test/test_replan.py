"""Replanning to the same goal: the per-goal cache of the Planner (issue 12)."""

from __future__ import annotations

import numpy as np
import pytest

from aaco_planner.core import GridMap, inflate, PlannerConfig, PlanningError
from aaco_planner.core.astar import astar
from aaco_planner.core.planner import Planner, ReplanCache
from aaco_planner.core.smoothing import path_is_clear


def _grid(seed: int = 0, size: int = 80, density: float = 0.25) -> GridMap:
    """Return the first connected random map from ``seed`` on."""
    for s in range(seed, seed + 100):
        rng = np.random.default_rng(s)
        blocked = rng.random((size, size)) < density
        blocked[:3, :3] = False
        blocked[-3:, -3:] = False
        try:
            astar(blocked, (0, 0), (size - 1, size - 1))
        except PlanningError:
            continue
        return GridMap(blocked, 0.05)
    raise AssertionError('no connected map')


def _assert_ok(grid, result, start, goal):
    assert tuple(result.waypoints_cells[0]) == start
    assert tuple(result.waypoints_cells[-1]) == goal
    assert path_is_clear(grid.blocked, result.waypoints_cells)


def _free_start(grid, near):
    free = np.argwhere(~grid.blocked)
    return tuple(int(v) for v in free[np.argmin(np.abs(free - near).sum(axis=1))])


def test_second_plan_to_the_same_goal_reuses_and_equals_a_cold_plan():
    grid = _grid()
    goal = (79, 79)
    cached = Planner(grid, replan_cache_mb=100)
    first = cached.plan((0, 0), goal, PlannerConfig(seed=1))
    assert not first.reused and len(cached.cache) == 1
    start = _free_start(grid, (40, 0))
    config = PlannerConfig(seed=2, replan_iterations=100)  # the full colony on the replan
    again = cached.plan(start, goal, config)
    cold = Planner(grid).plan(start, goal, config)
    assert again.reused and not cold.reused
    assert 'reused the cached cost-to-go field' in again.reason
    _assert_ok(grid, again, start, goal)
    # Same field, same seed, same colony, and the rest of the last path besides.
    assert again.length_cells <= cold.length_cells + 1e-9
    if again.source != 'last_plan':
        assert np.array_equal(again.waypoints_cells, cold.waypoints_cells)
    assert again.time_field_s < cold.time_field_s or cold.time_field_s < 1e-3


def test_replan_iterations_bound_the_colony_and_zero_is_the_guide():
    grid = _grid(1)
    goal = (79, 79)
    planner = Planner(grid, replan_cache_mb=100)
    planner.plan((0, 0), goal, PlannerConfig(seed=1))
    start = _free_start(grid, (40, 0))
    two = planner.plan(start, goal, PlannerConfig(seed=1, replan_iterations=2,
                                                  stagnation_limit=0))
    assert two.reused and two.iterations_run == 2
    zero = planner.plan(start, goal, PlannerConfig(seed=1, replan_iterations=0))
    assert zero.reused and zero.iterations_run == 0 and zero.source in ('astar', 'last_plan')
    ref = Planner(grid).plan(start, goal, PlannerConfig(seed=1, algorithm='astar'))
    assert zero.length_cells <= ref.length_cells + 1e-9
    if zero.source == 'astar':
        assert np.array_equal(zero.waypoints_cells, ref.waypoints_cells)
    assert two.length_cells <= ref.length_cells + 1e-9


def test_goal_one_cell_away_uses_the_cached_goal_and_ends_at_the_asked_one():
    grid = _grid(2)
    planner = Planner(grid, replan_cache_mb=100)
    planner.plan((0, 0), (78, 78), PlannerConfig(seed=1))
    for goal in ((79, 79), (78, 79), (77, 78)):
        if grid.blocked[goal]:
            continue
        result = planner.plan((0, 0), goal, PlannerConfig(seed=1))
        assert result.reused
        _assert_ok(grid, result, (0, 0), goal)
    assert len(planner.cache) == 1
    # Two cells away is another goal: a new entry.
    far = planner.plan((0, 0), (76, 76) if not grid.blocked[76, 76] else (79, 77),
                       PlannerConfig(seed=1))
    assert not far.reused and len(planner.cache) == 2


def test_warm_start_starts_from_the_cached_pheromone():
    grid = _grid(3)
    planner = Planner(grid, replan_cache_mb=100)
    config = PlannerConfig(seed=1, warm_start=True, replan_iterations=3)
    planner.plan((0, 0), (79, 79), config)
    start = _free_start(grid, (40, 0))
    warm = planner.plan(start, (79, 79), config, pheromone=True)
    assert 'warm-started' in warm.reason
    cold = planner.plan(start, (79, 79), config.replace(warm_start=False), pheromone=True)
    assert 'warm-started' not in cold.reason
    assert not np.array_equal(warm.pheromone, cold.pheromone)
    _assert_ok(grid, warm, start, (79, 79))


def test_other_downsample_factor_is_another_key():
    grid = _grid(4, size=90)
    planner = Planner(grid, replan_cache_mb=100)
    planner.plan((0, 0), (89, 89), PlannerConfig(seed=1))
    coarse = planner.plan((0, 0), (89, 89), PlannerConfig(seed=1, downsample_factor=3))
    if 'full resolution' not in coarse.reason:
        assert not coarse.reused
        assert len(planner.cache) == 2


def test_new_map_or_radius_means_a_new_planner_and_no_stale_state():
    # The cache belongs to the Planner of one inflated grid; a changed radius is
    # another grid.  A stale field would give a path through the new obstacles.
    blocked = np.zeros((40, 40), dtype=bool)
    grid = GridMap(blocked, 0.05)
    first = Planner(grid, replan_cache_mb=100)
    first.plan((0, 20), (39, 20), PlannerConfig(seed=1))
    walled = blocked.copy()
    walled[20, 5:] = True
    walled_grid = inflate(GridMap(walled, 0.05), 0.1)
    second = Planner(walled_grid, replan_cache_mb=100)
    result = second.plan((0, 20), (39, 20), PlannerConfig(seed=1))
    assert not result.reused
    _assert_ok(walled_grid, result, (0, 20), (39, 20))


def test_replan_from_a_point_on_the_last_path_keeps_its_rest():
    grid = _grid(7)
    planner = Planner(grid, replan_cache_mb=100)
    first = planner.plan((0, 0), (79, 79), PlannerConfig(seed=1))
    way = first.waypoints_cells
    # A robot halfway along the first segment longer than 10 cells.
    seg = next(k for k in range(len(way) - 1)
               if np.hypot(*(way[k + 1] - way[k])) > 10)
    mid = tuple(int(v) for v in np.round((way[seg] + way[seg + 1]) / 2))
    if grid.blocked[mid]:
        pytest.skip('rounded midpoint blocked')
    again = planner.plan(mid, (79, 79), PlannerConfig(seed=1))
    _assert_ok(grid, again, mid, (79, 79))
    assert again.source in ('last_plan', 'astar')
    rest = first.length_cells - np.hypot(*(np.asarray(mid) - way[0])) \
        if seg == 0 else None
    if again.source == 'last_plan' and rest is not None:
        assert again.length_cells <= rest + 1e-6


def test_cache_memory_bound_and_lru_order():
    grid = _grid(5, size=60)
    one = Planner(grid, replan_cache_mb=100)
    one.plan((0, 0), (59, 59), PlannerConfig(seed=1))
    entry = one.cache.nbytes
    assert entry > 0
    bound_mb = 2.5 * entry / 1e6  # room for two entries, not three
    planner = Planner(grid, replan_cache_mb=bound_mb)
    goals = [g for g in ((59, 59), (59, 50), (50, 59), (45, 45)) if not grid.blocked[g]][:3]
    for goal in goals:
        planner.plan((0, 0), goal, PlannerConfig(seed=1))
        assert planner.cache.nbytes <= planner.cache.max_bytes
    assert len(planner.cache) == 2
    # The oldest goal was dropped; the newest two are there.
    key = (1, 0.0, PlannerConfig().astar_connectivity)  # factor, cost_weight, connectivity
    assert planner.cache.lookup(key, goals[0]) is None or goals[0] == goals[1]
    assert planner.cache.lookup(key, goals[2]) is not None


def test_zero_bound_caches_nothing_and_oversized_entries_are_not_kept():
    grid = _grid(6, size=40)
    planner = Planner(grid)
    planner.plan((0, 0), (39, 39), PlannerConfig(seed=1))
    assert len(planner.cache) == 0
    cache = ReplanCache(1e-6)
    cache.store((1,), (0, 0), type('S', (), {'nbytes': 10**6})())
    assert len(cache) == 0


@pytest.mark.parametrize('seed', range(3))
def test_replans_never_longer_than_guide_plus_smoothing(seed):
    grid = _grid(10 + seed)
    planner = Planner(grid, replan_cache_mb=100)
    planner.plan((0, 0), (79, 79), PlannerConfig(seed=seed))
    for near in ((20, 10), (40, 30), (60, 60)):
        start = _free_start(grid, near)
        result = planner.plan(start, (79, 79), PlannerConfig(seed=seed))
        ref = Planner(grid).plan(start, (79, 79), PlannerConfig(seed=seed, algorithm='astar'))
        assert result.reused
        _assert_ok(grid, result, start, (79, 79))
        assert result.length_cells <= ref.length_cells + 1e-9


def test_the_guides_programme_is_kept_counted_and_lent_to_the_next_replan():
    grid = _grid(4)
    goal = (79, 79)
    planner = Planner(grid, replan_cache_mb=100)
    config = PlannerConfig(seed=1)
    planner.plan((0, 0), goal, config)
    key = (1, 0.0, config.astar_connectivity)
    state = planner.cache.lookup(key, goal)[1]
    programme = state.programme
    # Smoothed from the goal backwards: its first point is the goal.
    assert programme is not None and tuple(programme.points[0]) == goal
    assert state.nbytes >= state.field.nbytes + programme.nbytes
    for near in ((10, 5), (30, 20)):
        start = _free_start(grid, near)
        again = planner.plan(start, goal, config)
        ref = Planner(grid).plan(start, goal, config.replace(algorithm='astar'))
        _assert_ok(grid, again, start, goal)
        assert again.length_cells <= ref.length_cells * (1 + 1e-12)
        kept = planner.cache.lookup(key, goal)[1].programme
        assert kept is not programme and tuple(kept.points[-1]) == start
        programme = kept
