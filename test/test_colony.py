"""Tests of aaco_planner.core.colony: graph, heuristic, and what each switch changes."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aaco_planner.core.astar import astar, NEIGHBOUR_OFFSETS, path_length, STEP_COSTS
from aaco_planner.core.colony import build_graph, heuristic_eta, run_colony, TAU_FLOOR
from aaco_planner.core.config import PlannerConfig


def _map(seed: int, size: int = 14, density: float = 0.2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    blocked = rng.random((size, size)) < density
    blocked[0, 0] = blocked[size - 1, size - 1] = False
    return blocked


def _connected_map(seed: int, size: int = 14, density: float = 0.2):
    for s in range(seed, seed + 50):
        blocked = _map(s, size, density)
        try:
            cells, length = astar(blocked, (0, 0), (size - 1, size - 1))
        except Exception:
            continue
        return blocked, cells, length
    raise AssertionError('no connected map')


def _trap() -> np.ndarray:
    """Return a U-shaped obstacle opening towards the start, goal behind it."""
    blocked = np.zeros((15, 15), dtype=bool)
    blocked[3:12, 9] = True
    blocked[3, 5:10] = True
    blocked[11, 5:10] = True
    return blocked


def _run(blocked, start, goal, seed=0, astar_cells=None, **cfg):
    config = PlannerConfig(**cfg)
    graph = build_graph(blocked)
    out = run_colony(graph, start, goal, config, np.random.default_rng(seed),
                     astar_cells=astar_cells)
    return graph, out


def _trad(**overrides):
    base = dict(algorithm='aco', astar_init=False, heuristic='goal', elite_weight=0.0,
                pruning_k=8, stagnation_limit=0, smoothing='none')
    base.update(overrides)
    return base


def assert_valid_outcome(graph, out, start, goal, scored_raw=True):
    s, g = graph.node(start), graph.node(goal)
    candidates = [out.best_nodes] + [nodes for _, _, nodes in out.candidates]
    for nodes in candidates:
        assert nodes[0] == s and nodes[-1] == g
        assert len(set(nodes.tolist())) == len(nodes)
        length = 0.0
        for u, v in zip(nodes[:-1], nodes[1:]):
            slots = np.flatnonzero(graph.neighbours[u] == v)
            assert len(slots) == 1, 'not a move of the graph'
            length += STEP_COSTS[slots[0]]
    lengths = [c[0] for c in out.candidates]
    assert lengths == sorted(lengths)
    assert lengths[0] == pytest.approx(out.best_length)
    nodes = out.best_nodes
    cells = graph.node_cells[nodes]
    if scored_raw:
        assert out.best_length == pytest.approx(float(np.hypot(*np.diff(cells, axis=0).T).sum()))
    hist = out.history
    assert len(hist) == out.iterations_run
    assert np.all(np.diff(hist) <= 1e-12), 'history must not increase'
    assert hist[-1] == pytest.approx(out.best_length)
    b = out.best_iteration
    assert 1 <= b <= out.iterations_run
    assert hist[b - 1] == pytest.approx(out.best_length)
    if b > 1:
        assert hist[b - 2] > out.best_length
    assert out.pheromone.shape == (len(graph.node_cells),)
    assert np.all(out.pheromone >= TAU_FLOOR)


# ---------------------------------------------------------------------------
# Graph


@pytest.mark.parametrize('seed', range(4))
def test_graph_matches_brute_force(seed):
    blocked = _map(seed, 9, 0.3)
    graph = build_graph(blocked)
    height, width = blocked.shape
    free = np.argwhere(~blocked)
    assert np.array_equal(graph.node_cells, free)
    for n, (r, c) in enumerate(free.tolist()):
        assert graph.node((r, c)) == n
        for d, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS.tolist()):
            nr, nc = r + dr, c + dc
            ok = 0 <= nr < height and 0 <= nc < width and not blocked[nr, nc]
            if ok and dr and dc:
                ok = not blocked[r + dr, c] and not blocked[r, c + dc]
            expected = graph.node((nr, nc)) if ok else -1
            assert graph.neighbours[n, d] == expected
    for r, c in np.argwhere(blocked).tolist():
        assert graph.node((r, c)) == -1


def test_graph_node_mask_and_corner_rule():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 1] = True
    mask = np.zeros((3, 3), dtype=bool)
    mask[0, 0] = mask[1, 1] = mask[2, 2] = mask[1, 0] = True
    graph = build_graph(blocked, mask)
    assert len(graph.node_cells) == 4
    assert graph.node((2, 1)) == -1 and graph.node((0, 2)) == -1
    n00 = graph.node((0, 0))
    # (0, 0) -> (1, 1) cuts the blocked (0, 1) corner: refused although both are nodes.
    assert graph.node((1, 1)) not in graph.neighbours[n00].tolist()
    # (1, 1) -> (2, 2) is fine: its side cells are free (though not nodes).
    assert graph.node((2, 2)) in graph.neighbours[graph.node((1, 1))].tolist()


def test_start_goal_must_be_nodes():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    with pytest.raises(ValueError):
        _run(blocked, (1, 1), (2, 2), **_trad(ant_count=2, max_iterations=1))


# ---------------------------------------------------------------------------
# Heuristic


def test_heuristic_variants_formulas():
    cells = np.argwhere(np.ones((6, 7), dtype=bool)).astype(np.intp)
    start, goal = (0, 1), (5, 4)
    d_s = np.hypot(cells[:, 0] - start[0], cells[:, 1] - start[1])
    d_g = np.hypot(cells[:, 0] - goal[0], cells[:, 1] - goal[1])
    eta = {h: heuristic_eta(cells, start, goal, PlannerConfig(heuristic=h))
           for h in ('goal', 'bidirectional', 'bidirectional_enhanced')}
    assert np.allclose(eta['goal'], 1.0 / np.maximum(d_g, 0.5))
    assert np.allclose(eta['bidirectional'], 1.0 / (d_s + d_g))
    d = PlannerConfig()
    assert np.allclose(eta['bidirectional_enhanced'],
                       (d.w_start * d_s + d.w_goal * d_g + d.heuristic_epsilon) ** -d.gamma)
    custom = PlannerConfig(w_start=2.0, w_goal=0.5, heuristic_epsilon=0.25, gamma=2.5)
    assert np.allclose(heuristic_eta(cells, start, goal, custom),
                       (2.0 * d_s + 0.5 * d_g + 0.25) ** -2.5)
    names = list(eta)
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = eta[names[i]], eta[names[j]]
            assert not np.allclose(a / a.max(), b / b.max()), (names[i], names[j])
    # The goal heuristic is finite at the goal itself.
    assert np.all(np.isfinite(eta['goal']))
    # The bidirectional heuristic is constant along the straight S-E segment... and lower off it.
    on_line = (d_s + d_g) - math.hypot(5, 3) < 1e-9
    off = ~on_line
    assert eta['bidirectional'][on_line].min() > eta['bidirectional'][off].max()


def test_heuristic_changes_walk():
    blocked, _, _ = _connected_map(1, 14, 0.2)
    goal = (13, 13)
    outs = []
    for h in ('goal', 'bidirectional', 'bidirectional_enhanced'):
        _, out = _run(blocked, (0, 0), goal, seed=3,
                      **_trad(heuristic=h, ant_count=10, max_iterations=3, beta=3.0))
        outs.append((tuple(out.history.round(9)), out.dead_ants,
                     tuple(out.best_nodes.tolist()) if out.best_nodes is not None else None,
                     tuple(np.round(out.pheromone, 9))))
    assert len(set(outs)) == 3


# ---------------------------------------------------------------------------
# Improvement 1: A*-seeded pheromone


def test_astar_init_sets_initial_pheromone():
    blocked, cells, _ = _connected_map(2)
    goal = (13, 13)
    common = dict(ant_count=4, max_iterations=1, rho=0.0, q=1e-9, elite_weight=0.0,
                  stagnation_limit=0)
    graph, seeded = _run(blocked, (0, 0), goal, astar_cells=cells, astar_init=True, **common)
    _, plain = _run(blocked, (0, 0), goal, astar_cells=cells, astar_init=False, **common)
    on_path = np.zeros(len(graph.node_cells), dtype=bool)
    on_path[[graph.node(tuple(c)) for c in cells[:-1].tolist()]] = True
    assert np.allclose(seeded.pheromone[on_path], 15.0, atol=1e-6)
    assert np.allclose(seeded.pheromone[~on_path], 2.0, atol=1e-6)
    assert np.allclose(plain.pheromone, 2.0, atol=1e-6)
    # tau_base / tau_astar are honoured.
    _, custom = _run(blocked, (0, 0), goal, astar_cells=cells, astar_init=True,
                     tau_base=0.5, tau_astar=40.0, **common)
    assert np.allclose(custom.pheromone[on_path], 40.0, atol=1e-6)
    assert np.allclose(custom.pheromone[~on_path], 0.5, atol=1e-6)


def test_astar_init_changes_first_iteration():
    blocked, cells, length = _connected_map(3, 16, 0.15)
    goal = (15, 15)
    common = dict(ant_count=20, max_iterations=1, beta=0.0, alpha=3.0, heuristic='goal',
                  pruning_k=8, elite_weight=0.0, stagnation_limit=0)
    _, seeded = _run(blocked, (0, 0), goal, seed=0, astar_cells=cells, astar_init=True,
                     **common)
    _, plain = _run(blocked, (0, 0), goal, seed=0, astar_cells=cells, astar_init=False,
                    **common)
    # Pheromone alone steers the first ants down the A* path; without it they wander.
    assert seeded.history[0] == pytest.approx(length)
    assert not plain.history[0] <= length + 1.0
    assert seeded.dead_ants < plain.dead_ants or plain.history[0] > 2 * length


# ---------------------------------------------------------------------------
# Improvement 4: elite reinforcement


def test_elite_weight_adds_pheromone_on_best_path():
    blocked, cells, _ = _connected_map(4)
    goal = (13, 13)
    common = dict(ant_count=8, max_iterations=1, stagnation_limit=0, astar_init=False)
    graph, plain = _run(blocked, (0, 0), goal, seed=5, elite_weight=0.0, **common)
    _, elite = _run(blocked, (0, 0), goal, seed=5, elite_weight=2.0, **common)
    assert np.array_equal(plain.best_nodes, elite.best_nodes)   # same walk in iteration 1
    diff = elite.pheromone - plain.pheromone
    on_best = np.zeros(len(graph.node_cells), dtype=bool)
    on_best[elite.best_nodes[:-1]] = True
    bonus = 2.0 * 1.0 / elite.best_length
    assert np.all(diff >= -1e-12)
    assert np.allclose(diff[~on_best], 0.0)
    assert np.all(diff[on_best] <= bonus + 1e-9)
    assert diff[on_best].sum() > 0.5 * bonus
    # The elite term changes the later walk too.
    common['max_iterations'] = 6
    _, plain6 = _run(blocked, (0, 0), goal, seed=5, elite_weight=0.0, **common)
    _, elite6 = _run(blocked, (0, 0), goal, seed=5, elite_weight=50.0, **common)
    assert not np.allclose(plain6.pheromone, elite6.pheromone)


# ---------------------------------------------------------------------------
# Improvement 5: pruning


def _steps_rank(graph, nodes, goal):
    """For each step, how many allowed neighbours were strictly nearer the goal."""
    cells = graph.node_cells.astype(float)
    d_goal = np.hypot(cells[:, 0] - goal[0], cells[:, 1] - goal[1])
    visited = set()
    ranks = []
    for u, v in zip(nodes[:-1], nodes[1:]):
        visited.add(int(u))
        allowed = [int(n) for n in graph.neighbours[u] if n >= 0 and int(n) not in visited]
        assert int(v) in allowed
        ranks.append(sum(1 for n in allowed if d_goal[n] < d_goal[v] - 1e-12))
    return ranks


def test_pruning_one_is_greedy_and_deterministic():
    blocked, cells, _ = _connected_map(5)
    goal = (13, 13)
    results = []
    for seed in range(4):
        graph, out = _run(blocked, (0, 0), goal, seed=seed, pruning_k=1, ant_count=5,
                          max_iterations=3, stagnation_limit=0, astar_init=False)
        results.append((tuple(out.best_nodes.tolist()), tuple(out.history), out.dead_ants))
        for _, _, nodes in out.candidates:
            assert max(_steps_rank(graph, nodes, goal)) == 0
    assert len(set(results)) == 1
    # Without pruning the seeds give different colonies.
    free = []
    for seed in range(4):
        _, out = _run(blocked, (0, 0), goal, seed=seed, pruning_k=8, ant_count=5,
                      max_iterations=3, stagnation_limit=0, astar_init=False, beta=1.0)
        free.append((tuple(out.history), out.dead_ants, tuple(np.round(out.pheromone, 9))))
    assert len(set(free)) > 1


@pytest.mark.parametrize('k', [2, 3, 5])
def test_pruning_k_limits_choices(k):
    blocked, _, _ = _connected_map(6)
    goal = (13, 13)
    graph, out = _run(blocked, (0, 0), goal, seed=1, pruning_k=k, ant_count=20,
                      max_iterations=3, stagnation_limit=0, beta=0.0, astar_init=False)
    ranks = [r for _, _, nodes in out.candidates for r in _steps_rank(graph, nodes, goal)]
    assert max(ranks) < k
    if k <= 3:
        _, wide = _run(blocked, (0, 0), goal, seed=1, pruning_k=8, ant_count=20,
                       max_iterations=3, stagnation_limit=0, beta=0.0, astar_init=False)
        wide_ranks = [r for _, _, nodes in wide.candidates
                      for r in _steps_rank(graph, nodes, goal)]
        assert max(wide_ranks) >= k


# ---------------------------------------------------------------------------
# Stopping


def test_stagnation_limit_stops_early():
    blocked, cells, _ = _connected_map(7)
    goal = (13, 13)
    _, out = _run(blocked, (0, 0), goal, seed=2, astar_cells=cells, ant_count=10,
                  max_iterations=60, stagnation_limit=3)
    assert out.iterations_run == out.best_iteration + 3
    assert out.iterations_run < 60
    assert 'stagnation_limit' in out.stop_reason and not out.timed_out
    _, full = _run(blocked, (0, 0), goal, seed=2, astar_cells=cells, ant_count=10,
                   max_iterations=12, stagnation_limit=0)
    assert full.iterations_run == 12 and 'max_iterations' in full.stop_reason


def test_unreachable_goal_all_ants_dead_and_stagnation_stops():
    blocked = np.zeros((6, 6), dtype=bool)
    blocked[:, 3] = True
    _, out = _run(blocked, (0, 0), (5, 5), ant_count=7, max_iterations=40, stagnation_limit=4,
                  astar_init=False)
    assert out.best_nodes is None and math.isinf(out.best_length)
    assert out.best_iteration == 0 and out.candidates == []
    assert out.iterations_run == 4
    assert out.dead_ants == 7 * 4


def test_deadline_in_the_past_times_out():
    blocked, cells, _ = _connected_map(8)
    graph = build_graph(blocked)
    out = run_colony(graph, (0, 0), (13, 13), PlannerConfig(ant_count=5),
                     np.random.default_rng(0), astar_cells=cells,
                     deadline=time.perf_counter() - 1.0)
    assert out.timed_out and out.iterations_run == 1
    assert 'max_planning_time_s' in out.stop_reason


# ---------------------------------------------------------------------------
# Dead ants


def test_dead_ants_counted_in_concave_trap():
    blocked = _trap()
    config = PlannerConfig.preset('traditional', ant_count=20, max_iterations=5)
    graph = build_graph(blocked)
    trap = run_colony(graph, (7, 1), (7, 13), config, np.random.default_rng(1))
    assert trap.dead_ants > 0
    assert trap.dead_ants <= 20 * trap.iterations_run
    assert trap.best_nodes is not None
    assert_valid_outcome(graph, trap, (7, 1), (7, 13))
    open_map = run_colony(build_graph(np.zeros_like(blocked)), (7, 1), (7, 13), config,
                          np.random.default_rng(1))
    assert open_map.dead_ants < trap.dead_ants


def test_dead_ants_in_a_corridor_with_a_dead_end():
    # Start in the middle of a 1-wide corridor, goal at one end: with beta = 0 about half
    # the ants walk to the other end, find no allowed move and die.
    blocked = np.zeros((1, 21), dtype=bool)
    _, out = _run(blocked, (0, 10), (0, 20), seed=4, ant_count=30, max_iterations=2,
                  **_trad(beta=0.0))
    assert 0 < out.dead_ants < 60
    assert out.best_length == pytest.approx(10.0)
    _, steered = _run(blocked, (0, 10), (0, 20), seed=4, ant_count=30, max_iterations=2,
                      **_trad(beta=7.0))
    assert steered.dead_ants < out.dead_ants


# ---------------------------------------------------------------------------
# Reproducibility and validity


@pytest.mark.parametrize('preset', ['aaco', 'traditional'])
def test_same_seed_same_outcome(preset):
    blocked, cells, _ = _connected_map(9)
    config = PlannerConfig.preset(preset, ant_count=10, max_iterations=8)
    graph = build_graph(blocked)
    runs = [run_colony(graph, (0, 0), (13, 13), config, np.random.default_rng(42),
                       astar_cells=cells) for _ in range(2)]
    a, b = runs
    assert np.array_equal(a.best_nodes, b.best_nodes)
    assert np.array_equal(a.history, b.history)
    assert np.array_equal(a.pheromone, b.pheromone)
    assert a.dead_ants == b.dead_ants and a.best_iteration == b.best_iteration
    assert_valid_outcome(graph, a, (0, 0), (13, 13))


def test_different_seeds_can_differ():
    blocked, _, _ = _connected_map(10, 16, 0.2)
    config = PlannerConfig.preset('traditional', ant_count=5, max_iterations=2)
    graph = build_graph(blocked)
    paths = set()
    for seed in range(8):
        out = run_colony(graph, (0, 0), (15, 15), config, np.random.default_rng(seed))
        if out.best_nodes is not None:
            paths.add(tuple(out.best_nodes.tolist()))
    assert len(paths) > 1


@pytest.mark.parametrize('seed', range(6))
def test_outcome_valid_on_random_maps(seed):
    blocked, cells, length = _connected_map(20 + seed)
    graph, out = _run(blocked, (0, 0), (13, 13), seed=seed, astar_cells=cells, ant_count=10,
                      max_iterations=10)
    assert_valid_outcome(graph, out, (0, 0), (13, 13))
    assert out.best_length >= length - 1e-9


def test_inputs_not_mutated():
    blocked, cells, _ = _connected_map(11)
    blocked.setflags(write=False)
    cells_before = cells.copy()
    graph = build_graph(blocked)
    tables = (graph.neighbours.copy(), graph.node_cells.copy())
    run_colony(graph, (0, 0), (13, 13),
               PlannerConfig(ant_count=5, max_iterations=3, stagnation_limit=0),
               np.random.default_rng(0), astar_cells=cells)
    assert np.array_equal(cells, cells_before)
    assert np.array_equal(graph.neighbours, tables[0])
    assert np.array_equal(graph.node_cells, tables[1])


def test_subnormal_weights_never_pick_a_forbidden_slot():
    # eta**beta * tau is about 3e-323 at the goal: every value is inside CONFIG_FIELDS.
    blocked = np.zeros((1, 2), dtype=bool)
    config = PlannerConfig(heuristic_epsilon=1e6, w_start=0.0, gamma=2.69, beta=20.0,
                           ant_count=50, max_iterations=1, stagnation_limit=0)
    assert 0.0 < heuristic_eta(np.array([[0, 1]]), (0, 0), (0, 1), config)[0] ** 20.0 < 1e-300
    graph = build_graph(blocked)
    out = run_colony(graph, (0, 0), (0, 1), config, np.random.default_rng(0))
    assert out.best_nodes.tolist() == [graph.node((0, 0)), graph.node((0, 1))]
    assert out.dead_ants == 0


def test_huge_eta_never_picks_a_forbidden_slot():
    blocked = np.zeros((1, 3), dtype=bool)
    config = PlannerConfig(heuristic_epsilon=1e-6, w_start=0.0, gamma=10.0, beta=20.0,
                           ant_count=5, max_iterations=1, stagnation_limit=0)
    graph = build_graph(blocked)
    with np.errstate(over='ignore', invalid='ignore'):
        out = run_colony(graph, (0, 0), (0, 2), config, np.random.default_rng(0))
    assert graph.node_cells[out.best_nodes].tolist() == [[0, 0], [0, 1], [0, 2]]


@pytest.mark.parametrize('seed', range(4))
def test_smoothed_deposit_scores_by_the_smoothed_length(seed):
    """deposit_length='smoothed': every kept length is that path's greedy-smoothed length."""
    from aaco_planner.core.smoothing import smooth_path

    blocked, cells, _ = _connected_map(seed, size=16)
    goal = (15, 15)
    graph, raw = _run(blocked, (0, 0), goal, seed=seed, astar_cells=cells)
    graph, smoothed = _run(blocked, (0, 0), goal, seed=seed, astar_cells=cells,
                           deposit_length='smoothed')
    assert_valid_outcome(graph, smoothed, (0, 0), goal, scored_raw=False)
    for length, _, nodes in smoothed.candidates:
        path = graph.node_cells[nodes]
        assert length == pytest.approx(path_length(smooth_path(blocked, path)), abs=1e-9)
        assert length <= path_length(path) + 1e-9
    for length, _, nodes in raw.candidates:
        assert length == pytest.approx(path_length(graph.node_cells[nodes]), abs=1e-9)
    assert smoothed.best_length == smoothed.candidates[0][0]
    # Same seed, same first moves: the first iteration's best can only score lower.
    assert smoothed.history[0] <= raw.history[0] + 1e-9


def test_smoothed_deposit_changes_the_colony():
    """Over a few maps the smoothed score steers the colony elsewhere than the raw one."""
    differs = 0
    for seed in range(6):
        blocked, cells, _ = _connected_map(seed, size=16)
        _, raw = _run(blocked, (0, 0), (15, 15), seed=seed, astar_cells=cells)
        _, smoothed = _run(blocked, (0, 0), (15, 15), seed=seed, astar_cells=cells,
                           deposit_length='smoothed')
        differs += not np.allclose(raw.pheromone, smoothed.pheromone)
    assert differs >= 4


def test_smoothed_deposit_with_smoothing_none_is_the_raw_run():
    blocked, cells, _ = _connected_map(3, size=16)
    _, raw = _run(blocked, (0, 0), (15, 15), seed=3, astar_cells=cells, smoothing='none')
    _, same = _run(blocked, (0, 0), (15, 15), seed=3, astar_cells=cells, smoothing='none',
                   deposit_length='smoothed')
    assert np.array_equal(raw.history, same.history)
    assert np.array_equal(raw.pheromone, same.pheromone)
