"""Memory estimate (core/budget.py) and the whole-plan time budget of ``plan(budget_s=...)``."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from aaco_planner.core import budget as B
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.errors import PlanningTimeoutError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.planner import plan


def test_estimate_counts_every_array_of_the_layout():
    h, w, free = 100, 200, 15000
    cells = h * w
    expected = ((B.FIELD_BYTES_PER_CELL + B.ASTAR_BYTES_PER_CELL + B.GRAPH_BYTES_PER_CELL)
                * cells + (B.PHEROMONE_BYTES_PER_NODE + B.GRAPH_BYTES_PER_NODE) * free)
    assert B.estimate_plan_memory_mb(h, w, free, PlannerConfig()) == pytest.approx(
        expected / 2**20)
    assert B.estimate_plan_memory_mb(h, w, free) == pytest.approx(
        B.estimate_map_memory_mb(h, w, free) + B.estimate_request_memory_mb(h, w, free))


def test_estimate_of_the_issue_maps():
    # 8000 x 8000 all free: far beyond a 1 GiB budget (the issue saw 6.9 GB and a MemoryError).
    assert B.estimate_plan_memory_mb(8000, 8000, 64_000_000) > 4000.0
    # 1 x 100000: a few MiB.
    assert B.estimate_plan_memory_mb(1, 100_000, 100_000) < 20.0


def test_downsampling_shrinks_the_estimate():
    full = B.estimate_plan_memory_mb(1000, 1000, 900_000, PlannerConfig())
    coarse = B.estimate_plan_memory_mb(1000, 1000, 900_000, PlannerConfig(downsample_factor=5))
    assert coarse == pytest.approx(full / 25, rel=0.01)


def test_negative_sizes_are_refused():
    with pytest.raises(ValueError):
        B.estimate_plan_memory_mb(-1, 10, 0)


SLOW = PlannerConfig(max_iterations=10000, stagnation_limit=0, ant_count=200, seed=1)


def test_budget_changed_during_a_plan_applies_to_it():
    grid = GridMap(np.zeros((100, 100), dtype=bool), 0.1)
    budget = [0.0]  # no budget at the start
    timer = threading.Timer(0.5, lambda: budget.__setitem__(0, 1.0))
    timer.start()
    result = plan(grid, (5, 5), (95, 90), SLOW, budget_s=lambda: budget[0])
    timer.join()
    # 10000 iterations would take minutes and end in success; the new 1 s budget ends it.
    assert result.status == 'timeout' and 'max_planning_time' in result.reason, result.reason
    assert result.iterations_run < SLOW.max_iterations


def test_budget_overrides_the_config_and_bounds_a_star_too():
    blocked = np.zeros((600, 600), dtype=bool)
    blocked[:599, 300] = True  # A* must search around a long wall
    grid = GridMap(blocked, 0.1)
    with pytest.raises(PlanningTimeoutError, match='planning time ran out') as info:
        # max_planning_time_s says no budget; budget_s says next to none.
        plan(grid, (0, 0), (0, 599), SLOW.replace(algorithm='astar', max_planning_time_s=0.0),
             budget_s=lambda: 1e-9)
    assert info.value.code == 'timeout'
