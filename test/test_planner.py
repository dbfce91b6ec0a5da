"""Tests of aaco_planner.core.planner: the plan() facade (world points: test_request.py)."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from aaco_planner.core import (GoalOccupiedError, GoalOutsideMapError, GridMap, inflate,
                               InvalidConfigError, NoPathError, PlannerConfig, PlanningError,
                               StartOccupiedError, StartOutsideMapError)
from aaco_planner.core.astar import astar, path_length
from aaco_planner.core.errors import PlanningTimeoutError
from aaco_planner.core.line_of_sight import segments_clear
from aaco_planner.core.planner import coarsen, effective_config, nearest_free_cell, plan
from aaco_planner.core.smoothing import path_is_clear


def _random_grid(seed: int, size: int = 20, density: float = 0.2, res: float = 0.05,
                 origin=(0.0, 0.0)) -> GridMap:
    rng = np.random.default_rng(seed)
    blocked = rng.random((size, size)) < density
    blocked[0, 0] = blocked[size - 1, size - 1] = False
    return GridMap(blocked, res, *origin)


def _connected(seed: int, size: int = 20, density: float = 0.2, **kw) -> GridMap:
    for s in range(seed, seed + 100):
        grid = _random_grid(s, size, density, **kw)
        try:
            astar(grid.blocked, (0, 0), (size - 1, size - 1))
        except NoPathError:
            continue
        return grid
    raise AssertionError('no connected map')


FAST = dict(ant_count=10, max_iterations=10, seed=1)


def assert_consistent(grid: GridMap, result, start=None, goal=None):
    blocked = grid.blocked
    raw, way = result.raw_cells, result.waypoints_cells
    assert result.status in ('success', 'timeout')
    assert isinstance(result.reason, str) and result.reason
    assert raw.dtype == np.intp and way.dtype == np.intp
    assert tuple(raw[0]) == result.start_cell and tuple(raw[-1]) == result.goal_cell
    assert tuple(way[0]) == result.start_cell and tuple(way[-1]) == result.goal_cell
    if start is not None:
        assert result.requested_start_cell == tuple(start)
    if goal is not None:
        assert result.requested_goal_cell == tuple(goal)
    assert path_is_clear(blocked, way)
    if len(way) > 1:
        assert segments_clear(blocked, way[:-1], way[1:]).all()
    assert result.length_cells == pytest.approx(path_length(way))
    assert result.length_m == pytest.approx(result.length_cells * grid.resolution_m)
    assert result.raw_length_cells == pytest.approx(path_length(raw))
    assert result.length_cells <= result.raw_length_cells + 1e-9
    assert np.allclose(result.waypoints_world, grid.cells_to_world(way))
    for (r, c), (x, y) in zip(way.tolist(), result.waypoints_world.tolist()):
        assert (x, y) == pytest.approx(grid.cell_to_world(r, c))
        assert grid.world_to_cell(x, y) == (r, c)
    assert 0 <= result.iterations <= result.iterations_run
    hist = result.best_length_per_iteration
    assert len(hist) == result.iterations_run
    if len(hist) > 1:
        finite = hist[np.isfinite(hist)]
        assert np.all(np.diff(finite) <= 1e-9)
    assert result.dead_ants >= 0
    for name in ('time_astar_s', 'time_colony_s', 'time_smoothing_s'):
        assert 0.0 <= getattr(result, name) <= result.time_total_s
    assert result.source in ('astar', 'colony')
    if result.source == 'astar':
        assert result.iterations == 0


# ---------------------------------------------------------------------------
# Algorithms and presets


@pytest.mark.parametrize('algorithm', ['aaco', 'aco', 'astar'])
def test_algorithms_give_consistent_results(algorithm):
    grid = _connected(1)
    result = plan(grid, (0, 0), (19, 19), PlannerConfig(algorithm=algorithm, **FAST),
                  pheromone=True)
    assert_consistent(grid, result, (0, 0), (19, 19))
    _, optimum = astar(grid.blocked, (0, 0), (19, 19))
    assert result.raw_length_cells >= optimum - 1e-9
    if algorithm == 'astar':
        assert result.source == 'astar' and result.iterations_run == 0
        assert result.raw_length_cells == pytest.approx(optimum)
        assert result.pheromone is None and result.time_colony_s == 0.0
    else:
        assert result.iterations_run >= 1
        assert result.pheromone is not None and result.pheromone.shape == grid.shape
        # Not asked for, the full-map array is not made.
        assert plan(grid, (0, 0), (19, 19), PlannerConfig(algorithm=algorithm, **FAST)
                    ).pheromone is None
    if algorithm == 'aco':
        # The traditional colony: no A*, no smoothing.
        assert result.astar_length_cells is None and result.time_astar_s == 0.0
        assert result.source == 'colony'
        assert np.array_equal(result.waypoints_cells, result.raw_cells)
    else:
        assert result.astar_length_cells == pytest.approx(optimum)


def test_aco_forces_traditional_switches():
    cfg = effective_config(PlannerConfig(algorithm='aco', pruning_k=3, elite_weight=5.0,
                                         smoothing='exact', beta=4.0, ant_count=9))
    assert (cfg.astar_init, cfg.heuristic, cfg.elite_weight, cfg.pruning_k,
            cfg.stagnation_limit, cfg.smoothing) == (False, 'goal', 0.0, 8, 0, 'none')
    assert cfg.beta == 4.0 and cfg.ant_count == 9
    aaco = PlannerConfig(pruning_k=3)
    assert effective_config(aaco) == aaco


@pytest.mark.parametrize('preset', ['paper', 'traditional'])
def test_presets_plan(preset):
    grid = _connected(2, 12)
    result = plan(grid, (0, 0), (11, 11), PlannerConfig.preset(preset, seed=3, ant_count=10,
                                                               max_iterations=8))
    assert_consistent(grid, result, (0, 0), (11, 11))
    if preset == 'traditional':
        assert np.array_equal(result.waypoints_cells, result.raw_cells)
        assert result.iterations_run == 8        # no stagnation stop
    else:
        assert result.astar_length_cells is not None


def test_default_config_is_used():
    grid = _connected(3, 10)
    result = plan(grid, (0, 0), (9, 9))
    assert_consistent(grid, result)


@pytest.mark.parametrize('seed', range(8))
def test_aaco_never_longer_than_astar_plus_smoothing(seed):
    grid = _connected(10 + seed, 20, 0.25)
    for shortcut in ('greedy', 'optimal'):
        common = dict(ant_count=15, max_iterations=15, seed=seed, shortcut=shortcut)
        ref = plan(grid, (0, 0), (19, 19), PlannerConfig(algorithm='astar', **common))
        res = plan(grid, (0, 0), (19, 19), PlannerConfig(algorithm='aaco', **common))
        assert_consistent(grid, res)
        assert res.length_cells <= ref.length_cells + 1e-9


def test_same_seed_same_path_and_seeds_differ():
    grid = _connected(4, 16, 0.2)
    cfg = PlannerConfig.preset('traditional', ant_count=6, max_iterations=4)
    a = plan(grid, (0, 0), (15, 15), cfg.replace(seed=7))
    b = plan(grid, (0, 0), (15, 15), cfg.replace(seed=7))
    assert np.array_equal(a.raw_cells, b.raw_cells)
    assert np.array_equal(a.waypoints_cells, b.waypoints_cells)
    assert np.array_equal(a.best_length_per_iteration, b.best_length_per_iteration)
    assert a.dead_ants == b.dead_ants
    raws = {plan(grid, (0, 0), (15, 15), cfg.replace(seed=s)).raw_cells.tobytes()
            for s in range(6)}
    assert len(raws) > 1
    # seed = -1 draws a fresh seed and still plans.
    assert_consistent(grid, plan(grid, (0, 0), (15, 15), cfg.replace(seed=-1)))


def test_start_equals_goal():
    grid = _connected(5, 8)
    result = plan(grid, (0, 0), (0, 0), PlannerConfig(**FAST))
    assert result.raw_cells.tolist() == [[0, 0]]
    assert result.waypoints_cells.tolist() == [[0, 0]]
    assert result.length_cells == 0.0 and result.status == 'success'


# ---------------------------------------------------------------------------
# Errors


def _walled(res: float = 0.1) -> GridMap:
    blocked = np.zeros((9, 9), dtype=bool)
    blocked[:, 4] = True
    return GridMap(blocked, res)


@pytest.mark.parametrize('start, error', [((-1, 0), StartOutsideMapError),
                                          ((0, 9), StartOutsideMapError),
                                          ((9, 0), StartOutsideMapError),
                                          ((0, -3), StartOutsideMapError)])
def test_start_outside(start, error):
    with pytest.raises(error) as info:
        plan(_walled(), start, (0, 0), PlannerConfig(**FAST))
    msg = str(info.value)
    assert str(start[0]) in msg and str(start[1]) in msg and '9 x 9' in msg
    assert info.value.code == 'start_outside_map'


@pytest.mark.parametrize('goal', [(-1, 0), (0, 9), (100, 100)])
def test_goal_outside(goal):
    with pytest.raises(GoalOutsideMapError) as info:
        plan(_walled(), (0, 0), goal, PlannerConfig(**FAST))
    assert str(goal[0]) in str(info.value) and info.value.code == 'goal_outside_map'


@pytest.mark.parametrize('cell', [(0.5, 1), ('a', 1), (1,), (1, 2, 3), None, (True, 0),
                                  (float('nan'), 0)])
def test_malformed_cells(cell):
    with pytest.raises(StartOutsideMapError):
        plan(_walled(), cell, (0, 0))
    with pytest.raises(GoalOutsideMapError):
        plan(_walled(), (0, 0), cell)


def test_integral_floats_and_numpy_ints_accepted():
    grid = _walled()
    result = plan(grid, (np.int64(0), 1.0), (np.int32(8), 3), PlannerConfig(**FAST))
    assert result.start_cell == (0, 1) and result.goal_cell == (8, 3)


def test_no_path():
    with pytest.raises(NoPathError) as info:
        plan(_walled(), (4, 0), (4, 8), PlannerConfig(**FAST))
    assert '(row 4, col 0)' in str(info.value) and '(row 4, col 8)' in str(info.value)
    assert info.value.code == 'no_path'
    with pytest.raises(NoPathError, match='no ant reached the goal'):
        plan(_walled(), (4, 0), (4, 8), PlannerConfig.preset('traditional', ant_count=3,
                                                             max_iterations=3))


def _blob(res: float = 0.1) -> GridMap:
    """Return a 5 x 5 blocked square in the middle of a free 11 x 11 map."""
    blocked = np.zeros((11, 11), dtype=bool)
    blocked[3:8, 3:8] = True
    return GridMap(blocked, res)


def test_start_occupied_beyond_escape():
    with pytest.raises(StartOccupiedError) as info:
        plan(_blob(), (5, 5), (0, 0), PlannerConfig(start_escape_m=0.25, **FAST))
    msg = str(info.value)
    assert 'row 5' in msg and 'col 5' in msg and 'start_escape_m = 0.25' in msg
    assert info.value.code == 'start_occupied'
    with pytest.raises(StartOccupiedError):
        plan(_blob(), (5, 5), (0, 0), PlannerConfig(start_escape_m=0.0, **FAST))


def test_goal_occupied_beyond_tolerance():
    with pytest.raises(GoalOccupiedError) as info:
        plan(_blob(), (0, 0), (5, 5), PlannerConfig(goal_tolerance_m=0.25, **FAST))
    msg = str(info.value)
    assert 'row 5' in msg and 'col 5' in msg and 'goal_tolerance_m = 0.25' in msg
    assert info.value.code == 'goal_occupied'


def test_goal_moved_within_tolerance():
    grid = _blob(0.1)
    # (3, 5) is on the blob's edge: (2, 5) is one cell (0.1 m) away.
    result = plan(grid, (0, 0), (3, 5), PlannerConfig(goal_tolerance_m=0.1, **FAST))
    assert result.requested_goal_cell == (3, 5)
    assert result.goal_cell == (2, 5)
    assert tuple(result.waypoints_cells[-1]) == (2, 5)
    assert 'goal moved' in result.reason
    assert_consistent(grid, result)
    with pytest.raises(GoalOccupiedError):
        plan(grid, (0, 0), (3, 5), PlannerConfig(goal_tolerance_m=0.09, **FAST))
    # From the blob's centre the nearest free cells are 3 cells away.
    with pytest.raises(GoalOccupiedError):
        plan(grid, (0, 0), (5, 5), PlannerConfig(goal_tolerance_m=0.29, **FAST))
    far = plan(grid, (0, 0), (5, 5), PlannerConfig(goal_tolerance_m=0.3, **FAST))
    assert math.dist(far.goal_cell, (5, 5)) == pytest.approx(3.0)
    assert not grid.blocked[far.goal_cell]


def test_start_escape_within_radius():
    grid = _blob(0.1)
    result = plan(grid, (4, 3), (10, 10), PlannerConfig(start_escape_m=0.15, **FAST))
    assert result.requested_start_cell == (4, 3) and result.start_cell == (4, 2)
    assert tuple(result.raw_cells[0]) == (4, 2)
    assert 'start moved' in result.reason
    assert_consistent(grid, result)
    with pytest.raises(StartOccupiedError):
        plan(grid, (4, 4), (10, 10), PlannerConfig(start_escape_m=0.15, **FAST))


def test_nearest_free_cell():
    grid = _blob(1.0)
    assert nearest_free_cell(grid.blocked, (0, 0), 0.0) == (0, 0)
    assert nearest_free_cell(grid.blocked, (5, 5), 2.9) is None
    got = nearest_free_cell(grid.blocked, (5, 5), 3.0)
    assert got in {(2, 5), (8, 5), (5, 2), (5, 8)}
    assert got == (2, 5)       # ties: smaller row first
    diag = nearest_free_cell(grid.blocked, (3, 3), 1.5)
    assert diag == (2, 3)


def test_tiny_sample_step():
    # A step that would need billions of samples per segment is refused up front.
    with pytest.raises(InvalidConfigError, match='los_sample_step'):
        PlannerConfig(algorithm='astar', smoothing='sampled', los_sample_step=1e-9)
    grid = GridMap(np.zeros((5, 5), dtype=bool))
    config = PlannerConfig(algorithm='astar', smoothing='sampled', los_sample_step=0.01)
    result = plan(grid, (0, 0), (4, 3), config)
    assert path_is_clear(grid.blocked, result.waypoints_cells)


def test_invalid_config_is_a_planning_error():
    with pytest.raises(InvalidConfigError):
        PlannerConfig(downsample_factor=2)
    assert issubclass(InvalidConfigError, PlanningError)


# ---------------------------------------------------------------------------
# Anytime budget


def test_budget_out_in_the_colony_gives_timeout_with_a_safe_path():
    grid = _connected(6, 60, 0.2)
    # A colony that would run for minutes; the guide takes milliseconds.
    config = PlannerConfig(max_planning_time_s=0.3, seed=2, ant_count=1000,
                           max_iterations=10000, stagnation_limit=0)
    result = plan(grid, (0, 0), (59, 59), config)
    assert result.status == 'timeout'
    assert 'ran out' in result.reason and 'max_planning_time' in result.reason
    assert_consistent(grid, result, (0, 0), (59, 59))
    assert result.iterations_run < 10000
    ref = plan(grid, (0, 0), (59, 59), PlannerConfig(algorithm='astar'))
    assert result.length_cells <= ref.length_cells + 1e-9


def test_budget_out_before_any_path_is_a_timeout_error():
    grid = _connected(6, 30, 0.2)
    with pytest.raises(PlanningTimeoutError) as info:
        plan(grid, (0, 0), (29, 29), PlannerConfig(max_planning_time_s=1e-9, seed=2))
    assert info.value.code == 'timeout'


def test_budget_callable_overrides_the_config_while_the_plan_runs():
    grid = _connected(6, 60, 0.2)
    config = PlannerConfig(max_planning_time_s=0.0, seed=2, ant_count=1000,
                           max_iterations=10000, stagnation_limit=0)
    budget = {'s': 0.0}
    timer = threading.Timer(0.3, lambda: budget.update(s=0.5))
    timer.start()
    try:
        result = plan(grid, (0, 0), (59, 59), config, budget_s=lambda: budget['s'])
    finally:
        timer.cancel()
    # No budget at the start; the one set at 0.3 s (0.5 s from the plan's start) ends it.
    assert result.status == 'timeout' and 'max_planning_time' in result.reason, result.reason
    assert result.iterations_run < config.max_iterations


def test_generous_budget_is_success():
    grid = _connected(6, 12, 0.2)
    result = plan(grid, (0, 0), (11, 11), PlannerConfig(max_planning_time_s=60.0, **FAST))
    assert result.status == 'success'


# ---------------------------------------------------------------------------
# Coarse planning and the corridor


@pytest.mark.parametrize('factor', [3, 5])
@pytest.mark.parametrize('seed', range(4))
def test_downsample_paths_clear_on_full_grid(factor, seed):
    grid = inflate(_connected(30 + seed, 60, 0.006, res=0.05), 0.05)
    free = np.argwhere(~grid.blocked)
    rng = np.random.default_rng(seed)
    coarse_used = 0
    for _ in range(3):
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2))
        try:
            result = plan(grid, s, g, PlannerConfig(downsample_factor=factor, ant_count=8,
                                                    max_iterations=8, seed=seed))
        except NoPathError:
            with pytest.raises(NoPathError):
                astar(grid.blocked, s, g)
            continue
        assert_consistent(grid, result, s, g)
        assert result.start_cell == s and result.goal_cell == g
        # A coarse plan's raw points are coarse centres, more than one cell apart.
        coarse_used += bool(len(result.raw_cells) > 2 and np.abs(
            np.diff(result.raw_cells, axis=0)).max() == factor)
    assert coarse_used > 0


def test_even_factor_regression():
    # With factor 2 this map once produced [(1, 1), (3, 9)], clipping blocked (2, 3).
    blocked = np.zeros((4, 10), dtype=bool)
    blocked[2:4, 2:4] = True
    grid = GridMap(blocked)
    with pytest.raises(InvalidConfigError, match='odd'):
        PlannerConfig(downsample_factor=2)
    for factor in (1, 3):
        result = plan(grid, (1, 1), (3, 9), PlannerConfig(algorithm='astar',
                                                          downsample_factor=factor, seed=1))
        assert path_is_clear(blocked, result.waypoints_cells)


@pytest.mark.parametrize('seed', range(5))
def test_downsample_narrow_gaps(seed):
    """Maps with 1-cell gaps the coarse grid closes: still clear or a typed error."""
    rng = np.random.default_rng(seed)
    blocked = np.zeros((31, 31), dtype=bool)
    for col in (7, 15, 23):
        blocked[:, col] = True
        blocked[int(rng.integers(0, 31)), col] = False
    grid = GridMap(blocked)
    result = plan(grid, (15, 0), (15, 30), PlannerConfig(downsample_factor=3, **FAST))
    assert_consistent(grid, result, (15, 0), (15, 30))


def test_coarsen():
    blocked = np.zeros((7, 5), dtype=bool)
    blocked[4, 1] = True
    coarse = coarsen(blocked, 3)
    assert coarse.shape == (3, 2)
    assert coarse.tolist() == [[False, True], [True, True], [True, True]]


@pytest.mark.parametrize('radius', [1, 2, 5])
def test_corridor_paths_clear(radius):
    grid = _connected(40, 30, 0.2)
    result = plan(grid, (0, 0), (29, 29), PlannerConfig(corridor_radius_cells=radius, **FAST))
    assert_consistent(grid, result, (0, 0), (29, 29))
    astar_cells, _ = astar(grid.blocked, (0, 0), (29, 29),
                           connectivity=PlannerConfig().astar_connectivity)
    # Every raw cell lies within the corridor around the A* path.
    d = np.hypot(*(result.raw_cells[:, None, :] - astar_cells[None, :, :]).transpose(2, 0, 1))
    assert np.all(d.min(axis=1) <= radius + 1e-9)


# ---------------------------------------------------------------------------
# Inputs


def test_inputs_not_mutated():
    grid = _connected(7, 15)
    blocked_before = grid.blocked.copy()
    start, goal = [0, 0], np.array([14, 14])
    cfg = PlannerConfig(**FAST)
    cfg_before = cfg.as_dict()
    plan(grid, start, goal, cfg)
    assert np.array_equal(grid.blocked, blocked_before)
    assert start == [0, 0] and goal.tolist() == [14, 14]
    assert cfg.as_dict() == cfg_before


_NOTHING_LEFT_TO_COMPILE = r'''
import importlib, json
import numpy as np
from numba.core.registry import CPUDispatcher
from aaco_planner.core import jit, GridMap, PlannerConfig
from aaco_planner.core.inflation import planning_grid
from aaco_planner.core.planner import Planner
jit.warm_up()
modules = [importlib.import_module('aaco_planner.core.' + name) for name in
           ('astar', 'colony', 'costs', 'endpoints', 'field', 'inflation', 'line_of_sight',
            'moves', 'objective', 'planner', 'smoothing')]
def signatures():
    return {f'{m.__name__}.{k}': [str(s) for s in v.signatures]
            for m in modules for k, v in vars(m).items() if isinstance(v, CPUDispatcher)}
before = signatures()
blocked = np.zeros((60, 60), dtype=bool)
blocked[10:50, 28:32] = True
raw = GridMap(blocked, 0.05)            # GridMap arrays are read-only, as a node's are
grid = planning_grid(raw, 0.1, 0.4, 3.0)
planner = Planner(grid, 50, raw_grid=raw)
for config in (PlannerConfig(seed=1), PlannerConfig(seed=1, cost_weight=3.0, turn_weight=1.0),
               PlannerConfig(seed=1, warm_start=True, replan_iterations=2),
               PlannerConfig(seed=1, downsample_factor=3, cost_weight=3.0),
               PlannerConfig(seed=1, algorithm='astar', cost_weight=3.0)):
    for start in ((5, 5), (8, 6)):
        planner.plan(start, (55, 55), config)
after = signatures()
print(json.dumps({k: v for k, v in after.items() if v != before.get(k)}))
'''


def test_after_the_warm_up_a_plan_compiles_nothing():
    # A kernel specialised on first use (a read-only map, a cost layer) would cost a
    # user's first plan seconds of compiling, inside its time budget.
    import json
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-c', _NOTHING_LEFT_TO_COMPILE], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


#: Times the first warm-up (jit's cold-cache test) and counts what this process compiled.
_TIMED_WARM_UP = '''
import functools, time
first_warm_up, first_s = jit._WARM_UPS[0], [0.0]
@functools.wraps(first_warm_up)
def timed_first_warm_up():
    begun = time.perf_counter()
    first_warm_up()
    first_s[0] = time.perf_counter() - begun
jit._WARM_UPS[0] = timed_first_warm_up
jit.warm_up()
'''
_REPORT_WARM_UP = '''
compiled = sum(sum(v.stats.cache_misses.values()) for m in modules for v in vars(m).values()
               if isinstance(v, CPUDispatcher))
print(json.dumps({'helper': jit._helper_used, 'first_s': first_s[0], 'compiled': compiled,
                  'cold_first_s': jit._COLD_FIRST_S}))
'''


@pytest.mark.slow
def test_a_cold_warm_up_shares_the_compiling_with_a_helper_and_leaves_nothing_to_compile(
        tmp_path):
    # On a cold cache a helper process compiles the smoothing into it; this process then
    # loads those kernels, and a plan afterwards still compiles nothing. On the now warm
    # cache this process compiles nothing. (Two whole compiles: slow.)
    import json
    import os
    import subprocess
    import sys
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip('the helper needs two cores')
    script = _NOTHING_LEFT_TO_COMPILE.replace('jit.warm_up()', _TIMED_WARM_UP, 1) \
        + _REPORT_WARM_UP
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path)}
    env.pop('AACO_WARM_UP_HELPER', None)
    for cold in (True, False):
        out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                             timeout=600, env=env)
        assert out.returncode == 0, out.stderr[-2000:]
        changed, report = (json.loads(line) for line in out.stdout.strip().splitlines()[-2:])
        assert changed == {}
        if cold:
            # Compiling the first warm-up always takes longer than the cold threshold.
            assert report['helper'] is True and report['compiled'] > 0, report
        else:
            # Everything loaded, nothing compiled. jit decides warm or cold by the first
            # warm-up's time: a helper here only when a busy machine made that load slow.
            assert report['compiled'] == 0, report
            assert not report['helper'] or report['first_s'] > 0.9 * report['cold_first_s'], \
                report
    assert any(name.startswith('smoothing.') for _, _, names in os.walk(tmp_path)
               for name in names)


@pytest.mark.slow
def test_a_failed_warm_up_helper_is_reported_and_this_process_compiles_its_share(tmp_path):
    # A whole cold compile in one process: slow. The quick variant below fails the helper
    # on the warm cache of this process.
    import json
    import os
    import subprocess
    import sys
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip('the helper needs two cores')
    broken = "jit._HELPER_SCRIPT = 'raise SystemExit(3)'\njit.warm_up()"
    script = _NOTHING_LEFT_TO_COMPILE.replace('jit.warm_up()', broken, 1)
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path)}
    env.pop('AACO_WARM_UP_HELPER', None)
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'the warm-up helper process failed (exit code 3)' in out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


@pytest.mark.parametrize('helper_fails', [False, True], ids=['helper', 'failed_helper'])
def test_a_warm_up_that_looks_cold_uses_a_helper_and_still_ends(monkeypatch, helper_fails):
    # The quick variant of the two cold-cache tests above, in this process (warm cache):
    # made to look cold, the warm-up starts the helper; a helper that fails is reported
    # and this process runs the helper's share itself.
    import os
    import warnings
    from aaco_planner.core import jit
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip('the helper needs two cores')
    if jit.CACHE_DIR is None:
        pytest.skip('no kernel cache: no helper')
    jit.warm_up()
    monkeypatch.delenv('AACO_WARM_UP_HELPER', raising=False)
    monkeypatch.setattr(jit, '_COLD_FIRST_S', -1.0)  # every first warm-up looks cold
    if helper_fails:
        monkeypatch.setattr(jit, '_HELPER_SCRIPT', 'raise SystemExit(3)')
    monkeypatch.setattr(jit, '_warm', False)
    monkeypatch.setattr(jit, '_helper_used', False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        jit.warm_up()
    failed = [str(w.message) for w in caught if 'warm-up helper process failed' in str(w.message)]
    assert jit.is_warm() and jit._helper_used
    if helper_fails:
        assert len(failed) == 1 and '(exit code 3)' in failed[0], failed
    else:
        assert not failed, failed


def test_sampled_smoothing_keeps_collinear_waypoints_its_test_needs():
    # Found by the slow property run: (8, 0) -> (2, 0) -> (1, 0) passes the sampled test
    # at step 2, but the merged (8, 0) -> (1, 0) samples rows 8, 6, 4, 2 and 1 only, and
    # its verdict differs: merging collinear waypoints is for the exact test alone.
    from aaco_planner.core.line_of_sight import segments_clear_sampled
    blocked = np.zeros((9, 8), dtype=bool)
    blocked[5, 0] = blocked[5, 2] = blocked[4, 4] = blocked[3, 3:5] = True
    grid = GridMap(blocked, 0.05)
    config = PlannerConfig(smoothing='sampled', los_sample_step=2.0, shortcut='greedy',
                           heuristic='goal', astar_connectivity=8, seed=1)
    result = plan(grid, (8, 0), (1, 0), config)
    way = result.waypoints_cells
    assert segments_clear_sampled(blocked, way[:-1], way[1:], 2.0).all(), way.tolist()
