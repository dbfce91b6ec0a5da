"""
Property tests of the planning core over random maps and configurations.

Each case is a random small map (random size, obstacle density, resolution and
inflation), random start and goal (sometimes blocked or outside the map) and a
random configuration drawn field by field from ``CONFIG_FIELDS`` within its
ranges (sizes kept small so a case takes milliseconds).  The planner must then
either raise a :class:`PlanningError` subclass that the case justifies, or
return a path whose endpoints are right, whose every smoothed segment is clear
under the exact test on the grid, no longer than its raw path, a raw path no
shorter than the A* optimum, and the same path again for the same seed.

hypothesis drives the cases when installed (the ``test`` extra); otherwise
the same case builder runs from seeded ``random.Random`` loops.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from aaco_planner.core import (CONFIG_FIELDS, GoalOccupiedError, GoalOutsideMapError, GridMap,
                               inflate, InvalidConfigError, NoPathError, PlannerConfig,
                               PlanningError, StartOccupiedError, StartOutsideMapError,
                               validation_problems)
from aaco_planner.core.errors import PlanningTimeoutError
from aaco_planner.core.astar import astar, path_length
from aaco_planner.core.line_of_sight import segments_clear, segments_clear_sampled
from aaco_planner.core.planner import nearest_free_cell, plan

try:
    from hypothesis import given, HealthCheck, settings, strategies as st
except ImportError:  # pragma: no cover - exercised only without the test extra
    given = None

DEFAULT_CASES = 300
SLOW_CASES = 10_000

# Sizes that keep a case fast; every other numeric field uses its full table range.
SMALL_RANGES = {
    'ant_count': (1, 6),
    'max_iterations': (1, 6),
    'corridor_radius_cells': (0, 6),
    'seed': (0, 2**31 - 1),
}


class RandomSource:
    """Draws from a seeded ``random.Random`` (the fallback without hypothesis)."""

    def __init__(self, seed: int):
        self.rng = random.Random(seed)

    def integers(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)

    def floats(self, lo: float, hi: float, exclude_min: bool = False) -> float:
        pick = self.rng.random()
        if pick < 0.1:
            value = lo
        elif pick < 0.2:
            value = hi
        elif pick < 0.6 and hi > lo:      # small values are the interesting ones
            value = lo + (hi - lo) * self.rng.random() ** 6
        else:
            value = self.rng.uniform(lo, hi)
        if exclude_min and value <= lo:
            value = math.nextafter(lo, math.inf)
        return value

    def choice(self, options):
        return options[self.rng.randrange(len(options))]

    def boolean(self) -> bool:
        return self.rng.random() < 0.5


class HypothesisSource:
    """Draws from a hypothesis ``data`` object, so failures shrink."""

    def __init__(self, data):
        self.data = data

    def integers(self, lo: int, hi: int) -> int:
        return self.data.draw(st.integers(lo, hi))

    def floats(self, lo: float, hi: float, exclude_min: bool = False) -> float:
        return self.data.draw(st.floats(lo, hi, exclude_min=exclude_min, allow_nan=False,
                                        allow_infinity=False))

    def choice(self, options):
        return self.data.draw(st.sampled_from(list(options)))

    def boolean(self) -> bool:
        return self.data.draw(st.booleans())


def draw_config(src) -> dict:
    values = {}
    for spec in CONFIG_FIELDS:
        if spec.choices is not None:
            values[spec.name] = src.choice(spec.choices)
        elif spec.type is bool:
            values[spec.name] = src.boolean()
        elif spec.name == 'downsample_factor':
            values[spec.name] = src.choice([1, 1, 3, 5])
        elif spec.name == 'astar_connectivity':
            values[spec.name] = src.choice([8, 16])
        elif spec.name == 'max_planning_time_s':
            values[spec.name] = src.choice([0.0, 0.0, 0.0, src.floats(0.0, 0.002)])
        elif spec.name == 'stagnation_limit':
            continue
        elif spec.type is int:
            lo, hi = SMALL_RANGES.get(spec.name, (int(spec.min), int(spec.max)))
            values[spec.name] = src.integers(lo, hi)
        elif spec.name == 'los_sample_step':
            values[spec.name] = src.floats(float(spec.min), float(spec.max))
        elif spec.name in ('goal_tolerance_m', 'start_escape_m') and src.boolean():
            values[spec.name] = src.floats(0.0, 3.0)
        else:
            values[spec.name] = src.floats(float(spec.min), float(spec.max),
                                           exclude_min=spec.min_exclusive)
    values['stagnation_limit'] = src.integers(0, values['max_iterations'])
    if values['astar_init'] and values['tau_astar'] < values['tau_base']:
        values['tau_base'], values['tau_astar'] = values['tau_astar'], values['tau_base']
    return values


def draw_case(src):
    height, width = src.integers(1, 12), src.integers(1, 12)
    density = src.choice([0.0, 0.1, 0.2, 0.3, 0.5])
    rng = np.random.default_rng(src.integers(0, 2**32 - 1))
    resolution = src.choice([0.05, 0.1, 0.37, 1.0])
    grid = GridMap(rng.random((height, width)) < density, resolution, -1.5, 2.0)
    radius_cells = src.choice([0.0, 0.0, 0.5, 1.0, 1.5])
    if radius_cells:
        grid = inflate(grid, radius_cells * resolution)

    def cell():
        if src.integers(0, 19) == 0:      # now and then outside the map
            return (src.choice([-1, height]), src.integers(0, width - 1))
        return (src.integers(0, height - 1), src.integers(0, width - 1))

    return grid, cell(), cell(), draw_config(src)


def _contains(grid, cell):
    return 0 <= cell[0] < grid.height and 0 <= cell[1] < grid.width


def _moved(grid, cell, tolerance_m):
    return nearest_free_cell(grid.blocked, cell, tolerance_m / grid.resolution_m)


def _brute_nearest_free_exists(grid, cell, tolerance_m):
    free = np.argwhere(~grid.blocked)
    if len(free) == 0:
        return False
    d = np.hypot(free[:, 0] - cell[0], free[:, 1] - cell[1])
    return bool(d.min() <= tolerance_m / grid.resolution_m + 1e-9)


def check_error(grid, start, goal, config, err):
    """Check that the error is one the case justifies."""
    assert 'internal check' not in str(err), f'safety net fired: {err}'
    if isinstance(err, StartOutsideMapError):
        assert not _contains(grid, start)
    elif isinstance(err, GoalOutsideMapError):
        assert _contains(grid, start) and not _contains(grid, goal)
    elif isinstance(err, StartOccupiedError):
        assert _contains(grid, start) and _contains(grid, goal)
        assert grid.blocked[start]
        assert not _brute_nearest_free_exists(grid, start, config.start_escape_m)
    elif isinstance(err, GoalOccupiedError):
        assert grid.blocked[goal]
        assert not _brute_nearest_free_exists(grid, goal, config.goal_tolerance_m)
    elif isinstance(err, NoPathError):
        s = _moved(grid, start, config.start_escape_m)
        g = _moved(grid, goal, config.goal_tolerance_m)
        assert s is not None and g is not None
        if config.algorithm != 'aco':     # traditional ants may all die; A* may not
            with pytest.raises(NoPathError):
                astar(grid.blocked, s, g)
    elif isinstance(err, PlanningTimeoutError):
        assert config.max_planning_time_s > 0.0, 'a timeout without a budget'
    else:
        raise AssertionError(f'unexpected error type {type(err).__name__}: {err}')


def check_result(grid, start, goal, config, result):
    blocked = grid.blocked
    raw, way = result.raw_cells, result.waypoints_cells
    s, g = result.start_cell, result.goal_cell
    assert result.requested_start_cell == start and result.requested_goal_cell == goal
    assert s == _moved(grid, start, config.start_escape_m)
    assert g == _moved(grid, goal, config.goal_tolerance_m)
    assert tuple(raw[0]) == s and tuple(raw[-1]) == g
    assert tuple(way[0]) == s and tuple(way[-1]) == g
    assert not blocked[way[:, 0], way[:, 1]].any()
    if len(way) > 1:
        if config.smoothing == 'sampled':
            ok = segments_clear_sampled(blocked, way[:-1], way[1:], config.los_sample_step)
            steps = np.abs(np.diff(way, axis=0)).max(axis=1)
            assert np.all(ok | (steps <= config.downsample_factor))
        else:
            assert segments_clear(blocked, way[:-1], way[1:]).all(), way.tolist()
    assert result.length_cells <= result.raw_length_cells + 1e-9
    assert result.length_cells == pytest.approx(path_length(way))
    assert result.length_m == pytest.approx(result.length_cells * grid.resolution_m)
    assert result.status in ('success', 'timeout')
    assert 0 <= result.iterations <= result.iterations_run
    if s == g:
        assert result.length_cells == 0.0
        return
    _, optimum = astar(blocked, s, g)
    if result.raw_cells.shape[0] > 1 and np.abs(np.diff(raw, axis=0)).max() == 1:
        # An 8-connected raw path (full resolution): valid moves, so never below A*.
        for (r, c), (dr, dc) in zip(raw[:-1], np.diff(raw, axis=0)):
            assert not blocked[r + dr, c + dc]
            if dr and dc:
                assert not blocked[r + dr, c] and not blocked[r, c + dc]
        assert result.raw_length_cells >= optimum - 1e-9
    else:
        assert config.downsample_factor > 1
    assert result.length_cells >= math.dist(s, g) - 1e-9
    if config.algorithm != 'aco' and config.smoothing != 'sampled':
        ref = plan(grid, s, g, config.replace(algorithm='astar', downsample_factor=1,
                                              max_planning_time_s=0.0))
        if config.downsample_factor == 1:
            weighs = config.turn_weight > 0 or (config.cost_weight > 0 and grid.cost is not None)
            if weighs:
                # Ranked by J: never above A* + the same smoothing in J (not in length).
                assert result.objective <= ref.objective + 1e-9
            else:
                assert result.length_cells <= ref.length_cells + 1e-9


def check_case(grid, start, goal, values):
    problems = validation_problems(values)
    if problems:
        with pytest.raises(InvalidConfigError):
            PlannerConfig(**values)
        return 'invalid_config'
    config = PlannerConfig(**values)
    try:
        result = plan(grid, start, goal, config)
    except PlanningError as err:
        check_error(grid, start, goal, config, err)
        return err.code
    check_result(grid, start, goal, config, result)
    if config.max_planning_time_s == 0.0:
        again = plan(grid, start, goal, config)
        assert np.array_equal(again.raw_cells, result.raw_cells)
        assert np.array_equal(again.waypoints_cells, result.waypoints_cells)
        assert again.dead_ants == result.dead_ants
    return result.status


def _seeded_loop(count: int, offset: int):
    outcomes = {}
    for seed in range(offset, offset + count):
        case = draw_case(RandomSource(seed))
        try:
            code = check_case(*case)
        except AssertionError as exc:
            raise AssertionError(f'case seed {seed}: {exc}') from exc
        outcomes[code] = outcomes.get(code, 0) + 1
    return outcomes


def test_seeded_cases_cover_outcomes():
    """Seeded cases (no hypothesis needed): also check that they reach every outcome."""
    outcomes = _seeded_loop(150, 0)
    assert outcomes.get('success', 0) > 50
    for code in ('no_path', 'start_outside_map', 'goal_outside_map'):
        assert outcomes.get(code, 0) > 0, outcomes
    assert outcomes.get('start_occupied', 0) + outcomes.get('goal_occupied', 0) > 0, outcomes


if given is not None:
    @settings(max_examples=DEFAULT_CASES, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(st.data())
    def test_random_maps_and_configs(data):
        check_case(*draw_case(HypothesisSource(data)))

    @pytest.mark.slow
    @settings(max_examples=SLOW_CASES, deadline=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(st.data())
    def test_random_maps_and_configs_slow(data):
        check_case(*draw_case(HypothesisSource(data)))
else:  # pragma: no cover
    def test_random_maps_and_configs():
        _seeded_loop(DEFAULT_CASES, 10_000)

    @pytest.mark.slow
    def test_random_maps_and_configs_slow():
        _seeded_loop(SLOW_CASES, 100_000)


@pytest.mark.slow
def test_seeded_cases_slow():
    _seeded_loop(SLOW_CASES, 1_000_000)
