"""
The path's ends (issue 13, item 3): exact start and goal, no sub-cell hook segments.

``segment_cells`` is checked against the line-of-sight module on cell centres
and against a brute-force clip on arbitrary float segments;
``path_with_exact_ends`` on plans of random maps (every segment clear, the ends
exact, the first segment not a hook) and on a case where the hook must stay.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aaco_planner.cli import main as cli_main
from aaco_planner.core.endpoints import path_with_exact_ends
from aaco_planner.core.endpoints import polyline_length_m
from aaco_planner.core.endpoints import segment_cells
from aaco_planner.core.endpoints import segment_is_free_world
from aaco_planner.core.grid import GridMap
from aaco_planner.core.line_of_sight import touched_cells
from aaco_planner.core.planner import plan


def _cells_set(cells) -> set[tuple[int, int]]:
    return {(int(r), int(c)) for r, c in np.asarray(cells).reshape(-1, 2)}


def _square_touches(u0, v0, u1, v1, row, col) -> bool:
    """Brute force: does the closed segment meet the closed square of (row, col)? (clip)."""
    t_lo, t_hi = 0.0, 1.0
    for p0, dp, lo, hi in ((u0, u1 - u0, col, col + 1), (v0, v1 - v0, row, row + 1)):
        if dp == 0.0:
            if not lo <= p0 <= hi:
                return False
            continue
        ta, tb = (lo - p0) / dp, (hi - p0) / dp
        t_lo, t_hi = max(t_lo, min(ta, tb)), min(t_hi, max(ta, tb))
    return t_lo <= t_hi


def test_segment_cells_equal_line_of_sight_on_cell_centres():
    rng = np.random.default_rng(3)
    for _ in range(400):
        a = rng.integers(0, 12, size=2)
        b = rng.integers(0, 12, size=2)
        ours = segment_cells((a[1] + 0.5, a[0] + 0.5), (b[1] + 0.5, b[0] + 0.5))
        assert _cells_set(ours) == _cells_set(touched_cells(a, b)), (a, b)


def test_segment_cells_equal_brute_force_on_float_segments():
    rng = np.random.default_rng(4)
    for _ in range(300):
        u0, v0, u1, v1 = rng.uniform(-1.0, 9.0, size=4)
        if rng.random() < 0.2:
            u1 = u0  # vertical
        if rng.random() < 0.2:
            v1 = v0  # horizontal
        expected = {(r, c) for r in range(-3, 12) for c in range(-3, 12)
                    if _square_touches(u0, v0, u1, v1, r, c)}
        assert _cells_set(segment_cells((u0, v0), (u1, v1))) == expected


def test_segment_cells_corner_and_edge_touches():
    # Along a cell edge both rows count; through a corner all four cells count.
    assert _cells_set(segment_cells((0.2, 1.0), (0.8, 1.0))) == {(0, 0), (1, 0)}
    assert _cells_set(segment_cells((0.5, 0.5), (1.5, 1.5))) == {(0, 0), (0, 1), (1, 0), (1, 1)}
    assert _cells_set(segment_cells((0.3, 0.4), (0.3, 0.4))) == {(0, 0)}


def _random_grid(seed: int, size: int = 24, density: float = 0.25) -> GridMap:
    rng = np.random.default_rng(seed)
    blocked = rng.random((size, size)) < density
    return GridMap(blocked, 0.1, -1.0, 2.0)


def _free_point(grid: GridMap, rng) -> tuple[float, float]:
    """Return a world point strictly inside a random free cell (not on its border)."""
    free = np.argwhere(~grid.blocked)
    row, col = free[rng.integers(len(free))]
    fu, fv = rng.uniform(0.05, 0.95, size=2)
    return (grid.origin_x_m + (col + fu) * grid.resolution_m,
            grid.origin_y_m + (row + fv) * grid.resolution_m)


def test_exact_ends_are_clear_exact_and_hook_free_on_random_plans():
    checked = replaced = 0
    for seed in range(40):
        grid = _random_grid(seed)
        rng = np.random.default_rng(100 + seed)
        start_xy, goal_xy = _free_point(grid, rng), _free_point(grid, rng)
        try:
            result = plan(grid, grid.world_to_cell(*start_xy), grid.world_to_cell(*goal_xy),
                          None)
        except Exception:  # noqa: B902 - unreachable pairs are not this test's subject
            continue
        if len(result.waypoints_world) < 2:
            continue
        points = path_with_exact_ends(grid, result.waypoints_world, start_xy, goal_xy)
        checked += 1
        assert tuple(points[0]) == start_xy and tuple(points[-1]) == goal_xy
        for a, b in zip(points[:-1], points[1:]):
            assert segment_is_free_world(grid, a, b), (seed, a, b)
        # Never longer than splicing the exact points onto the cell-centre path.
        spliced = np.vstack([start_xy, result.waypoints_world, goal_xy])
        assert polyline_length_m(points) <= polyline_length_m(spliced) + 1e-12
        centres = np.asarray(result.waypoints_world)
        if len(points) == len(centres):
            replaced += 1
            # Both ends replaced: the path leaves towards the second waypoint, no hook.
            if len(centres) > 2:
                assert np.allclose(points[1], centres[1])
                assert np.allclose(points[-2], centres[-2])
    assert checked >= 25
    assert replaced >= checked // 2  # the common case must be the hook-free one


def test_hook_kept_when_the_direct_segment_would_touch_an_obstacle():
    # Waypoints (1, 1) -> (2, 4) are clear; from the exact start near the top left of
    # cell (1, 1) the direct segment clips blocked cell (2, 1), so the hook stays.
    blocked = np.zeros((5, 6), dtype=bool)
    blocked[2, 1] = True
    grid = GridMap(blocked, 1.0, 0.0, 0.0)
    centres = grid.cells_to_world([(1, 1), (2, 4)])
    assert segment_is_free_world(grid, centres[0], centres[1])
    start = (1.05, 1.95)
    assert not segment_is_free_world(grid, start, centres[1])
    points = path_with_exact_ends(grid, centres, start, tuple(centres[1]))
    assert np.allclose(points, [start, centres[0], centres[1]])
    for a, b in zip(points[:-1], points[1:]):
        assert segment_is_free_world(grid, a, b)


def test_escaped_start_keeps_its_cell_centre():
    grid = GridMap(np.zeros((4, 4), dtype=bool), 1.0, 0.0, 0.0)
    centres = grid.cells_to_world([(1, 1), (3, 3)])
    points = path_with_exact_ends(grid, centres, (0.2, 0.2), (3.4, 3.6))
    # (0.2, 0.2) is in cell (0, 0), not the first waypoint's: the exact point is not used.
    assert np.allclose(points, [centres[0], (3.4, 3.6)])


def test_cli_path_has_exact_ends_and_its_length(tmp_path, capsys):
    pgm = tmp_path / 'm.pgm'
    pixels = np.full((20, 30), 254, dtype=np.uint8)
    pixels[5:15, 12:15] = 0
    pgm.write_bytes(b'P5 30 20 255\n' + pixels.tobytes())
    yaml = tmp_path / 'm.yaml'
    yaml.write_text('image: m.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n'
                    'occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n')
    code = cli_main([str(yaml), '--world', '--start', '0.33', '0.47', '--goal', '2.71', '1.58',
                     '--algorithm', 'astar', '--json'])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    points = np.array(out['path_world'])
    assert points[0].tolist() == [0.33, 0.47] and points[-1].tolist() == [2.71, 1.58]
    assert out['length_m'] == pytest.approx(polyline_length_m(points), abs=1e-12)
    first = np.hypot(*(points[1] - points[0]))
    assert first > 0.1  # longer than a cell: not a hook to the start cell's centre
    assert math.isfinite(out['length_cells'])


def test_polyline_is_free():
    from aaco_planner.core.endpoints import polyline_is_free
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 2] = True
    grid = GridMap(blocked, 0.5, 0.0, 0.0)
    assert polyline_is_free(grid, [(0.25, 0.25), (1.75, 0.25), (1.75, 1.75)])
    # Clipping the corner of blocked cell (1, 2) (x 1.0..1.5, y 0.5..1.0) is not free.
    assert not polyline_is_free(grid, [(0.25, 0.25), (1.6, 1.2)])
    assert not polyline_is_free(grid, [(0.25, 0.25), (2.5, 0.25)])  # leaves the map
    assert not polyline_is_free(grid, [])
    assert polyline_is_free(grid, [(0.3, 0.3)]) and not polyline_is_free(grid, [(1.2, 0.7)])
