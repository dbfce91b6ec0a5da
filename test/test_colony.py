"""Tests of aaco_planner.core.colony: the compiled walk, the heuristics and each switch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.astar import astar, path_length
from aaco_planner.core.colony import _node_log_eta, make_region, run_colony
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.errors import PlanningCancelledError
from aaco_planner.core.field import cost_to_go
from aaco_planner.core.heuristics import HEURISTIC_REGISTRY, heuristic_log_eta
from aaco_planner.core.stop import CANCELLED, OUT_OF_TIME, StopSignal


def _map(seed: int, size: int = 14, density: float = 0.2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    blocked = rng.random((size, size)) < density
    blocked[:2, :2] = False
    blocked[-2:, -2:] = False
    return blocked


def _connected_map(seed: int, size: int = 14, density: float = 0.2):
    for s in range(seed, seed + 50):
        blocked = _map(s, size, density)
        try:
            cells, length = astar(blocked, (0, 0), (size - 1, size - 1))
        except Exception:  # noqa: B902 - not connected, try the next one
            continue
        return blocked, cells, length
    raise AssertionError('no connected map')


def _trad(**overrides):
    base = dict(algorithm='aco', astar_init=False, heuristic='goal', elite_weight=0.0,
                pruning_k=8, stagnation_limit=0, smoothing='none')
    base.update(overrides)
    return base


def _run(blocked, start, goal, seed=0, guide=None, **cfg):
    config = PlannerConfig(**cfg)
    field = None
    region = None
    if HEURISTIC_REGISTRY[config.heuristic].needs_field:
        field = cost_to_go(blocked, goal)
        region = make_region(blocked, np.isfinite(field))
    return run_colony(blocked, start, goal, config, np.random.default_rng(seed),
                      region=region, field=field, guide_cells=guide)


def assert_valid_path(blocked, cells, start, goal):
    cells = np.asarray(cells)
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert len({tuple(c) for c in cells.tolist()}) == len(cells), 'an ant revisited a cell'
    steps = np.diff(cells, axis=0)
    assert np.abs(steps).max() == 1 and np.all(np.abs(steps).sum(axis=1) >= 1)
    assert not blocked[cells[:, 0], cells[:, 1]].any()
    for (r, c), (dr, dc) in zip(cells[:-1], steps):
        if dr and dc:  # no corner cutting
            assert not blocked[r + dr, c] and not blocked[r, c + dc]


def assert_valid_outcome(blocked, out, start, goal, scored_raw=True):
    for _, _, cells in out.candidates:
        assert_valid_path(blocked, cells, start, goal)
    scores = [c[0] for c in out.candidates]
    assert scores == sorted(scores)
    assert scores[0] == pytest.approx(out.best_length)
    if scored_raw:
        assert out.best_length == pytest.approx(path_length(out.best_cells))
    hist = out.history
    assert len(hist) == out.iterations_run
    assert np.all(np.diff(hist) <= 1e-12), 'history must not increase'
    assert hist[-1] == pytest.approx(out.best_length)
    b = out.best_iteration
    assert 1 <= b <= out.iterations_run
    assert 0 <= out.ants_arrived <= out.ants_total
    assert out.pheromone.shape == blocked.shape
    assert np.all(out.pheromone[blocked] == 0.0)


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('heuristic', ['goal', 'bidirectional', 'bidirectional_enhanced',
                                       'detour'])
def test_outcome_valid_on_random_maps(seed, heuristic):
    blocked, cells, _ = _connected_map(seed)
    out = _run(blocked, (0, 0), (13, 13), seed, guide=cells, heuristic=heuristic)
    assert_valid_outcome(blocked, out, (0, 0), (13, 13))


def test_traditional_aco_valid():
    blocked, _, _ = _connected_map(3)
    out = _run(blocked, (0, 0), (13, 13), 1, **_trad(max_iterations=5))
    assert out.iterations_run == 5 and out.ants_total == 5 * PlannerConfig().ant_count
    assert_valid_outcome(blocked, out, (0, 0), (13, 13))


@pytest.mark.parametrize('seed', range(5))
def test_detour_ants_all_arrive_and_near_optimal(seed):
    # The detour heuristic: an optimal move has eta 1, so ants do not get lost.
    blocked, cells, length = _connected_map(seed, size=60, density=0.25)
    out = _run(blocked, (0, 0), (59, 59), seed, guide=cells, heuristic='detour')
    assert out.ants_arrived / out.ants_total >= 0.95
    assert out.best_length <= 1.02 * length


def test_paper_heuristic_loses_ants_where_detour_does_not():
    # A long U trap: the goal lies behind a wall; Euclidean pull leads into the U.
    blocked = np.zeros((40, 40), dtype=bool)
    blocked[5:35, 25] = True
    blocked[5, 10:26] = True
    blocked[34, 10:26] = True
    paper = _run(blocked, (20, 15), (20, 35), 0, heuristic='goal', stagnation_limit=0,
                 max_iterations=3)
    detour = _run(blocked, (20, 15), (20, 35), 0, heuristic='detour', stagnation_limit=0,
                  max_iterations=3)
    assert detour.ants_arrived == detour.ants_total
    assert paper.ants_arrived < detour.ants_arrived


def test_node_log_eta_kernel_matches_reference():
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 50, size=(40, 2))
    start, goal = (3, 4), (40, 41)
    for name in ('goal', 'bidirectional', 'bidirectional_enhanced'):
        code = HEURISTIC_REGISTRY[name].code
        ref = heuristic_log_eta(cells, start, goal, name, w_start=0.3, w_goal=0.9,
                                epsilon=0.5, gamma=2.0)
        got = [_node_log_eta(code, r, c, start[0], start[1], goal[0], goal[1], 0.3, 0.9,
                             0.5, 2.0) for r, c in cells]
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_unreachable_goal_no_ant_arrives_and_says_so():
    blocked = np.zeros((10, 10), dtype=bool)
    blocked[:, 5] = True
    out = _run(blocked, (0, 0), (9, 9), 0, **_trad(max_iterations=3))
    assert out.ants_arrived == 0 and out.best_cells is None
    assert out.best_length == math.inf and out.candidates == []
    assert 'no ant reached the goal' in out.stop_reason


def test_same_seed_same_outcome_different_seeds_differ():
    blocked, cells, _ = _connected_map(2, size=30, density=0.2)
    a = _run(blocked, (0, 0), (29, 29), 5, guide=cells, **_trad(max_iterations=4, ant_count=50))
    b = _run(blocked, (0, 0), (29, 29), 5, guide=cells, **_trad(max_iterations=4, ant_count=50))
    c = _run(blocked, (0, 0), (29, 29), 6, guide=cells, **_trad(max_iterations=4, ant_count=50))
    assert np.array_equal(a.history, b.history) and np.array_equal(a.pheromone, b.pheromone)
    assert not np.array_equal(a.pheromone, c.pheromone)


def test_astar_init_makes_ants_follow_the_guide():
    blocked, cells, _ = _connected_map(1, size=20)
    # No heuristic pull (beta 0), a strong A* seed: the first ants follow its moves.
    seeded = _run(blocked, (0, 0), (19, 19), 0, guide=cells, heuristic='goal', beta=0.0,
                  tau_base=1e-3, tau_astar=1e3, max_iterations=1, stagnation_limit=0)
    assert seeded.ants_arrived == seeded.ants_total
    assert np.array_equal(seeded.best_cells, cells)
    plain = _run(blocked, (0, 0), (19, 19), 0, guide=cells, heuristic='goal', beta=0.0,
                 astar_init=False, max_iterations=1, stagnation_limit=0)
    assert plain.ants_arrived < plain.ants_total


def test_pruning_one_with_detour_walks_an_optimal_path():
    blocked, cells, length = _connected_map(4, size=30)
    out = _run(blocked, (0, 0), (29, 29), 0, heuristic='detour', pruning_k=1,
               max_iterations=2, stagnation_limit=0)
    assert out.ants_arrived == out.ants_total
    assert out.best_length == pytest.approx(length)


def test_stagnation_limit_stops_early():
    blocked, cells, _ = _connected_map(0)
    out = _run(blocked, (0, 0), (13, 13), 0, guide=cells, stagnation_limit=2,
               max_iterations=100)
    assert out.iterations_run < 100 and 'stagnation_limit = 2' in out.stop_reason


def test_elite_changes_the_pheromone():
    blocked, cells, _ = _connected_map(0)
    a = _run(blocked, (0, 0), (13, 13), 0, guide=cells, elite_weight=0.0, max_iterations=2,
             stagnation_limit=0)
    b = _run(blocked, (0, 0), (13, 13), 0, guide=cells, elite_weight=5.0, max_iterations=2,
             stagnation_limit=0)
    assert b.pheromone.max() > a.pheromone.max()


@pytest.mark.parametrize('rho', [0.0, 0.5, 1.0])
def test_any_evaporation_rate_runs(rho):
    blocked, cells, _ = _connected_map(0)
    out = _run(blocked, (0, 0), (13, 13), 0, guide=cells, rho=rho, max_iterations=40,
               stagnation_limit=0)
    assert_valid_outcome(blocked, out, (0, 0), (13, 13))
    assert np.all(np.isfinite(out.pheromone))


@pytest.mark.parametrize('rho, iterations', [(0.0, 5), (0.5, 20), (0.9, 200), (1.0, 5)])
def test_pheromone_map_is_the_largest_move_of_each_cell(rho, iterations):
    # The map skips the cells no deposit reached: it must equal the full reduction
    # over every move (rho 0.9 for 200 iterations goes through the rescaling).
    blocked, cells, _ = _connected_map(0)
    config = PlannerConfig(rho=rho, max_iterations=iterations, stagnation_limit=0, ant_count=4)
    field = cost_to_go(blocked, (13, 13))
    region = make_region(blocked, np.isfinite(field))
    out = run_colony(blocked, (0, 0), (13, 13), config, np.random.default_rng(1),
                     region=region, field=field, guide_cells=cells, keep_tau=True)
    height, width = blocked.shape
    want = np.zeros((height + 2) * (width + 2), dtype=np.float32)
    want[region.cells] = out.tau.reshape(-1, 8).max(axis=1)
    want = want.reshape(height + 2, width + 2)[1:-1, 1:-1]
    np.testing.assert_allclose(out.pheromone, want, rtol=1e-6, atol=0.0)
    if rho < 0.9:   # deposits differ from the rest (0.9 for 200 iterations leaves ~0)
        assert len(np.unique(out.pheromone[~blocked])) > 2


def test_many_iterations_of_strong_evaporation_stay_finite():
    # rho 0.9 over 200 iterations: the lazy evaporation factor is rescaled, never 0.
    blocked, cells, _ = _connected_map(0)
    out = _run(blocked, (0, 0), (13, 13), 0, guide=cells, rho=0.9, max_iterations=200,
               stagnation_limit=0, ant_count=3)
    assert np.isfinite(out.pheromone).all() and out.pheromone.max() > 0


def test_cancel_raises_and_timeout_returns():
    blocked, cells, _ = _connected_map(0)
    config = PlannerConfig(heuristic='goal')
    stop = StopSignal()
    stop.flag[0] = CANCELLED
    with pytest.raises(PlanningCancelledError):
        run_colony(blocked, (0, 0), (13, 13), config, np.random.default_rng(0), stop=stop)
    stop = StopSignal()
    stop.flag[0] = OUT_OF_TIME
    out = run_colony(blocked, (0, 0), (13, 13), config, np.random.default_rng(0), stop=stop)
    assert out.timed_out and out.iterations_run == 1 and out.best_cells is None


def test_smoothed_deposit_scores_by_smoothed_length():
    blocked, cells, _ = _connected_map(2, size=20)
    out = _run(blocked, (0, 0), (19, 19), 0, guide=cells, deposit_length='smoothed')
    assert_valid_outcome(blocked, out, (0, 0), (19, 19), scored_raw=False)
    assert out.best_length < path_length(out.best_cells)


def test_region_restricts_the_ants():
    blocked = np.zeros((12, 12), dtype=bool)
    mask = np.zeros_like(blocked)
    mask[0, :] = True
    mask[:, 11] = True
    region = make_region(blocked, mask)
    out = run_colony(blocked, (0, 0), (11, 11), PlannerConfig(heuristic='goal'),
                     np.random.default_rng(0), region=region)
    for _, _, cells in out.candidates:
        assert mask[cells[:, 0], cells[:, 1]].all()
    with pytest.raises(ValueError, match='colony region'):
        run_colony(blocked, (5, 5), (11, 11), PlannerConfig(heuristic='goal'),
                   np.random.default_rng(0), region=region)


def test_detour_without_field_is_refused():
    with pytest.raises(ValueError, match='cost-to-go'):
        run_colony(np.zeros((3, 3), bool), (0, 0), (2, 2), PlannerConfig(heuristic='detour'),
                   np.random.default_rng(0))


def test_inputs_not_mutated():
    blocked, cells, _ = _connected_map(0)
    before_b, before_c = blocked.copy(), cells.copy()
    _run(blocked, (0, 0), (13, 13), 0, guide=cells)
    assert np.array_equal(blocked, before_b) and np.array_equal(cells, before_c)


def test_a_reused_scratch_gives_the_same_run_and_lends_one_set_per_run():
    from aaco_planner.core.scratch import Scratch, ScratchPool
    blocked, cells, _ = _connected_map(2)
    field = cost_to_go(blocked, (13, 13))
    region = make_region(blocked, np.isfinite(field))
    config = PlannerConfig(max_iterations=6, stagnation_limit=0, ant_count=5)

    def run(scratch):
        return run_colony(blocked, (0, 0), (13, 13), config, np.random.default_rng(3),
                          region=region, field=field, guide_cells=cells, keep_tau=True,
                          scratch=scratch)

    fresh = run(None)
    scratch = Scratch()
    for _ in range(2):  # the second run finds the first one's values in the arrays
        again = run(scratch)
        assert np.array_equal(again.history, fresh.history)
        assert np.array_equal(again.tau, fresh.tau)
        assert np.array_equal(again.pheromone, fresh.pheromone)
    # The kept pheromone is the caller's, not a view of the scratch a next run overwrites.
    assert not np.shares_memory(again.tau, scratch.array('tau', 1, np.float32))
    pool = ScratchPool()
    with pool.borrow() as a, pool.borrow() as b:
        assert a is not b
    with pool.borrow() as c:
        assert c in (a, b)
