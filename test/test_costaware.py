"""Cost-aware planning through the core: the cost layer, J in every stage, the result fields."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from aaco_planner.core.colony import make_region, run_colony
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.costs import cost_layer
from aaco_planner.core.errors import InvalidConfigError, InvalidMapError
from aaco_planner.core.field import cost_to_go
from aaco_planner.core.grid import GridMap
from aaco_planner.core.inflation import inflate
from aaco_planner.core.line_of_sight import segments_cost
from aaco_planner.core.objective import (cell_path_objective, mean_inflation_cost,
                                         path_clearance, path_objective)
from aaco_planner.core.planner import coarsen_cost, plan, Planner
from aaco_planner.core.request import plan_request, prepare_map

RES = 0.05
RADIUS = 0.1
INFLATION = 0.5
CSF = 3.0


def prepared(raw: GridMap) -> GridMap:
    """Run the intended pipeline: cost layer from the raw map (and its own costs), inflation."""
    cost = cost_layer(raw.blocked, raw.resolution_m, RADIUS, INFLATION, CSF, raw.cost)
    return inflate(raw.with_cost(cost), RADIUS)


def wall_map() -> GridMap:
    """Return a 60 x 60 room with a wall rising from the bottom; the way round passes its tip."""
    blocked = np.zeros((60, 60), dtype=bool)
    blocked[:, 0] = blocked[:, -1] = blocked[0, :] = blocked[-1, :] = True
    blocked[:40, 28:32] = True
    return GridMap(blocked, resolution_m=RES)


def random_room(seed: int, size: int = 48) -> GridMap:
    """Return a walled room with seeded rectangular obstacles (corners kept free)."""
    rng = np.random.default_rng(seed)
    blocked = np.zeros((size, size), dtype=bool)
    blocked[:, 0] = blocked[:, -1] = blocked[0, :] = blocked[-1, :] = True
    for _ in range(6):
        r, c = rng.integers(4, size - 10, size=2)
        h, w = rng.integers(2, 9, size=2)
        blocked[r:r + h, c:c + w] = True
    blocked[1:8, 1:8] = False
    blocked[-8:-1, -8:-1] = False
    return GridMap(blocked, resolution_m=RES)


COST_CFG = dict(cost_weight=3.0, turn_weight=0.05)


# --- the cost layer through the core ---------------------------------------------------------

def test_binary_map_gets_the_inflation_gradient_and_the_plan_keeps_off_the_wall():
    raw = wall_map()
    assert raw.cost is None
    grid = prepared(raw)
    # Above the wall tip (row 39) the layer falls off with the distance to it, up to the
    # middle of the 1 m gap to the top wall, and it is 0 more than 0.5 m from any wall.
    column = grid.cost[:, 30].astype(np.float64)
    values = column[~grid.blocked[:, 30]][:8]
    assert np.all(np.diff(values) < 0.0) and values[0] > 0.5
    assert grid.cost[49, 30] == pytest.approx(math.exp(-CSF * (0.5 - RADIUS)), rel=1e-6)
    assert grid.cost[30, 15] == 0.0 and grid.cost[30, 30] == pytest.approx(1.0)
    start, goal = (5, 10), (5, 50)
    short = plan(grid, start, goal, PlannerConfig(seed=1), raw_grid=raw)
    aware = plan(grid, start, goal, PlannerConfig(seed=1, **COST_CFG), raw_grid=raw)
    cost_short = mean_inflation_cost(short.waypoints_world, raw, RADIUS, INFLATION, CSF)
    cost_aware = mean_inflation_cost(aware.waypoints_world, raw, RADIUS, INFLATION, CSF)
    assert cost_aware < 0.5 * cost_short
    # Length-only hugs the inflated tip; cost-aware passes farther, never inside the radius.
    assert short.clearance_min_m < RADIUS + 1.5 * RES
    assert aware.clearance_min_m > short.clearance_min_m + 2 * RES
    assert aware.clearance_min_m >= RADIUS
    assert aware.length_m <= 1.3 * short.length_m   # a small room: walls everywhere
    assert aware.objective_cost < short.objective_cost


def test_costmap_values_are_the_cost_layer_and_the_plan_goes_round_a_costly_band():
    # A Nav2-costmap-like OccupancyGrid: 0 free, a band of 90 across the middle with a gap,
    # 100 lethal walls round the edge.
    height, width = 40, 60
    values = np.zeros((height, width), dtype=np.int8)
    values[:, 0] = values[:, -1] = values[0, :] = values[-1, :] = 100
    values[1:30, 28:33] = 90
    raw = GridMap.from_occupancy(values.ravel(), width, height, RES)
    # With the default threshold 65 the band is an obstacle; raise it so the band is a cost.
    assert raw.blocked[10, 30]
    raw = GridMap.from_occupancy(values.ravel(), width, height, RES, occupied_threshold=99)
    assert not raw.blocked[10, 30] and raw.cost[10, 30] == pytest.approx(90 / 99, abs=1e-6)
    grid = inflate(raw, RADIUS)               # the map's own costs only
    start, goal = (10, 10), (10, 50)
    short = plan(grid, start, goal, PlannerConfig(seed=2))
    aware = plan(grid, start, goal, PlannerConfig(seed=2, cost_weight=10.0))
    # Length-only walks straight through the band; cost-aware goes round it, through the gap.
    assert short.waypoints_cells.tolist() == [[10, 10], [10, 50]]
    assert short.objective_cost == pytest.approx(5 * RES * 90 / 99, rel=1e-5)
    assert aware.objective_cost < 0.1 * short.objective_cost
    assert aware.waypoints_cells[:, 0].max() >= 30
    assert aware.objective < path_objective(short.waypoints_world, grid, 10.0, 0.0).objective


def test_a_collision_free_shortcut_across_cost_is_refused():
    # Free map; a costly patch between the two legs of an L path.
    blocked = np.zeros((30, 30), dtype=bool)
    cost = np.zeros((30, 30), dtype=np.float32)
    cost[5:25, 5:25] = 0.9
    grid = GridMap(blocked, resolution_m=RES, cost=cost)
    # Cost-aware A* goes round the patch along the edges; length-only cuts straight across.
    short = plan(grid, (2, 2), (27, 27), PlannerConfig(seed=3, algorithm='astar'))
    aware = plan(grid, (2, 2), (27, 27),
                 PlannerConfig(seed=3, algorithm='astar', cost_weight=2.0))
    assert short.waypoints_cells.tolist() == [[2, 2], [27, 27]]
    assert len(aware.waypoints_cells) >= 3
    # The straight segment is clear of obstacles but crosses the patch: refused.
    crossing = segments_cost(cost, [(2, 2)], [(27, 27)])[0]
    assert crossing > 10.0
    pts = aware.waypoints_cells
    assert segments_cost(cost, pts[:-1], pts[1:]).sum() < 0.05 * crossing
    assert aware.objective < short.length_m + 2.0 * crossing * RES


# --- length-only is untouched ----------------------------------------------------------------

def _golden_digests(with_cost: bool, **weights) -> list[str]:
    out = []
    for k in range(8):
        rng = np.random.default_rng(100 + k)
        n = 24 + 4 * k
        blocked = rng.random((n, n)) < 0.25
        blocked[0, 0] = blocked[-1, -1] = False
        grid = GridMap(blocked, resolution_m=0.05)
        if with_cost:
            grid = grid.with_cost(rng.random((n, n)) * 0.99)
        for cfg in (PlannerConfig(seed=k), PlannerConfig(seed=k, deposit_length='smoothed'),
                    PlannerConfig(seed=k, shortcut='optimal', algorithm='aaco'),
                    PlannerConfig(seed=k, downsample_factor=3)):
            try:
                r = Planner(grid).plan((0, 0), (n - 1, n - 1), cfg.replace(**weights))
            except Exception as exc:  # noqa: B902 - the digest names it
                out.append(type(exc).__name__)
                continue
            out.append(hashlib.sha256(
                r.raw_cells.tobytes() + r.waypoints_cells.tobytes()
                + r.best_length_per_iteration.tobytes() + r.source.encode()).hexdigest()[:12])
    return out


def test_weights_zero_ignore_the_cost_layer_exactly():
    # 32 plans (four configurations on eight maps): a cost layer with both weights 0
    # gives exactly the plans of the same maps without one.
    assert _golden_digests(True, cost_weight=0.0, turn_weight=0.0) == _golden_digests(False)


def test_the_weights_change_the_plans():
    # The digests can differ: with weights the same maps give other plans.
    assert _golden_digests(True, cost_weight=2.0) != _golden_digests(False)


# --- one objective ---------------------------------------------------------------------------

@pytest.mark.parametrize('seed', range(8))
def test_result_objective_is_never_above_astar_with_the_same_smoothing(seed):
    raw = random_room(seed)
    grid = prepared(raw)
    start, goal = (3, 3), (grid.height - 4, grid.width - 4)
    for extra in ({}, {'shortcut': 'optimal'}, {'deposit_length': 'smoothed'}):
        cfg = PlannerConfig(seed=seed, **COST_CFG, **extra)
        mine = plan(grid, start, goal, cfg)
        ref = plan(grid, start, goal, cfg.replace(algorithm='astar'))
        assert mine.objective <= ref.objective + 1e-9
        again = path_objective(mine.waypoints_world, grid, cfg.cost_weight, cfg.turn_weight)
        assert mine.objective == pytest.approx(again.objective, rel=1e-12)
        assert (mine.objective_length_m, mine.objective_cost, mine.objective_turn) == \
            pytest.approx(again[1:], rel=1e-12)


def test_turn_weight_ranks_the_candidates_by_turning():
    raw = random_room(4)
    grid = prepared(raw)
    start, goal = (3, 3), (grid.height - 4, grid.width - 4)
    base = PlannerConfig(seed=4, cost_weight=1.0, deposit_length='smoothed')
    loose = plan(grid, start, goal, base)
    turny = plan(grid, start, goal, base.replace(turn_weight=5.0))
    assert turny.objective_turn <= loose.objective_turn + 1e-9


def test_ants_score_the_weighted_cost_of_their_raw_path():
    rng = np.random.default_rng(7)
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[5:15, 9:11] = True
    cost = (rng.random((20, 20)) * 0.9).astype(np.float32)
    cfg = PlannerConfig(seed=7, cost_weight=2.5, ant_count=10, max_iterations=4,
                        stagnation_limit=0)
    field = cost_to_go(blocked, (18, 18), cell_cost=cost, cost_weight=2.5)
    out = run_colony(blocked, (1, 1), (18, 18), cfg, np.random.default_rng(7),
                     region=make_region(blocked), field=field, cell_cost=cost)
    assert out.ants_arrived > 0
    for score, _, cells in out.candidates:
        steps = np.hypot(*np.diff(cells, axis=0).T)
        c64 = cost.astype(np.float64)
        mean_cost = 0.5 * (c64[cells[:-1, 0], cells[:-1, 1]] + c64[cells[1:, 0], cells[1:, 1]])
        assert score == pytest.approx(float((steps * (1.0 + 2.5 * mean_cost)).sum()), rel=1e-9)
        # The field is exact: no ant beats it.
        assert score >= field[1, 1] - 1e-9


def test_cell_objective_agrees_with_the_world_objective():
    rng = np.random.default_rng(3)
    cost = (rng.random((12, 15)) * 0.99).astype(np.float32)
    grid = GridMap(np.zeros((12, 15), bool), resolution_m=0.2, cost=cost)
    cells = np.array([(0, 0), (3, 7), (11, 8), (5, 14)])
    world = path_objective(grid.cells_to_world(cells), grid, 1.5, 0.4)
    in_cells = cell_path_objective(cells, cost, 1.5, 0.4 / 0.2)
    assert in_cells * 0.2 == pytest.approx(world.objective, rel=1e-6)


def test_coarse_cost_is_the_block_maximum():
    cost = np.arange(20, dtype=np.float32).reshape(4, 5) / 20
    coarse = coarsen_cost(cost, 3)
    assert coarse.shape == (2, 2)
    np.testing.assert_allclose(coarse, [[12 / 20, 14 / 20], [17 / 20, 19 / 20]], rtol=1e-6)


def test_downsampled_cost_aware_plan_is_clear_and_never_above_astar():
    raw = random_room(5, size=60)
    grid = prepared(raw)
    start, goal = (4, 4), (grid.height - 5, grid.width - 5)
    cfg = PlannerConfig(seed=5, downsample_factor=3, **COST_CFG)
    mine = plan(grid, start, goal, cfg)
    ref = plan(grid, start, goal, cfg.replace(algorithm='astar'))
    assert mine.objective <= ref.objective + 1e-9
    assert not grid.blocked[tuple(mine.waypoints_cells.T)].any()


# --- result fields and the raw map -----------------------------------------------------------

def test_result_fields_without_and_with_the_raw_map():
    raw = wall_map()
    grid = prepared(raw)
    plain = plan(grid, (5, 10), (5, 50), PlannerConfig(seed=1))
    assert plain.objective == pytest.approx(plain.length_m, rel=1e-12)
    assert plain.objective_length_m == pytest.approx(plain.length_m, rel=1e-12)
    assert plain.objective_cost > 0.0 and plain.objective_turn > 0.0
    assert math.isnan(plain.clearance_min_m) and math.isnan(plain.clearance_mean_m)
    planner = Planner(grid, raw_grid=raw)
    known = planner.plan((5, 10), (5, 50), PlannerConfig(seed=1))
    assert (known.clearance_min_m, known.clearance_mean_m) == \
        path_clearance(known.waypoints_world, raw)
    assert known.clearance_min_m <= known.clearance_mean_m
    # The request path prepares the same grid and gives its planner the raw map.
    ready = prepare_map(raw, robot_radius_m=RADIUS, inflation_radius_m=INFLATION,
                        cost_scaling_factor=CSF)
    assert np.array_equal(ready.grid.blocked, grid.blocked)
    world = plan_request(ready, grid.cell_to_world(5, 10), grid.cell_to_world(5, 50),
                         PlannerConfig(seed=1)).result
    assert world.clearance_min_m == known.clearance_min_m
    same = plan(grid, (5, 10), (5, 10), PlannerConfig(seed=1), raw_grid=raw)
    assert same.objective == 0.0 and same.clearance_min_m > 0.0


def test_raw_grid_of_another_geometry_is_refused():
    grid = prepared(wall_map())
    with pytest.raises(InvalidMapError, match='raw_grid'):
        Planner(grid, raw_grid=GridMap(np.zeros((10, 10), bool), resolution_m=RES))
    with pytest.raises(InvalidMapError, match='raw_grid'):
        plan(grid, (5, 10), (5, 50), raw_grid=GridMap(wall_map().blocked, resolution_m=0.1))


def test_weights_are_validated():
    for name in ('cost_weight', 'turn_weight'):
        with pytest.raises(InvalidConfigError, match=name):
            PlannerConfig(**{name: -0.1})
        with pytest.raises(InvalidConfigError, match=name):
            PlannerConfig(**{name: math.inf})
    assert PlannerConfig().cost_weight == 0.0 and PlannerConfig().turn_weight == 0.0


def test_replan_cache_keeps_fields_per_cost_weight():
    raw = wall_map()
    grid = prepared(raw)
    planner = Planner(grid, replan_cache_mb=50.0)
    short = planner.plan((5, 10), (5, 50), PlannerConfig(seed=1))
    aware = planner.plan((5, 10), (5, 50), PlannerConfig(seed=1, cost_weight=3.0))
    assert not aware.reused and len(planner.cache) == 2
    cold = Planner(grid).plan((5, 10), (5, 50), PlannerConfig(seed=1, cost_weight=3.0))
    assert aware.waypoints_cells.tolist() == cold.waypoints_cells.tolist()
    again = planner.plan((6, 10), (5, 50), PlannerConfig(seed=1, cost_weight=3.0))
    assert again.reused
    assert short.objective_cost > aware.objective_cost


def test_more_candidates_per_iteration_keep_the_iteration_best():
    rng = np.random.default_rng(11)
    blocked = rng.random((30, 30)) < 0.15
    blocked[1, 1] = blocked[28, 28] = False
    cost = (rng.random((30, 30)) * 0.9).astype(np.float32)
    cfg = PlannerConfig(seed=11, cost_weight=1.0, max_iterations=5, stagnation_limit=0)
    field = cost_to_go(blocked, (28, 28), cell_cost=cost, cost_weight=1.0)
    assert np.isfinite(field[1, 1])
    region = make_region(blocked, np.isfinite(field))
    runs = [run_colony(blocked, (1, 1), (28, 28), cfg, np.random.default_rng(11),
                       region=region, field=field, cell_cost=cost, max_candidates=50,
                       per_iteration=k) for k in (1, 4)]
    one, four = runs
    assert one.best_length == four.best_length
    assert one.history.tolist() == four.history.tolist()
    assert len(four.candidates) > len(one.candidates)
    scores = [score for score, _, _ in four.candidates]
    assert scores == sorted(scores)
    assert {c.tobytes() for _, _, c in one.candidates} <= {c.tobytes()
                                                           for _, _, c in four.candidates}
