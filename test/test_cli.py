"""Tests of the aaco_plan command line and of the PNG plot."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from aaco_planner import cli
from aaco_planner.core.config import CONFIG_FIELDS
from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.core.grid import GridMap
from aaco_planner.mapfiles import bundled_map_path, load_map_server_yaml
from aaco_planner.core.result import PlanResult

REPO = Path(__file__).resolve().parents[1]

# 11 x 11 Moving AI map: a wall at x = 5 with a one-cell gap at y = 5.
GAP_MAP_ROWS = ['.....@.....' if y != 5 else '...........' for y in range(11)]
# 7 x 7 map split in two by a full wall at x = 3.
SPLIT_MAP_ROWS = ['...@...'] * 7


def write_movingai(path: Path, rows: list[str]) -> Path:
    """Write a Moving AI .map file."""
    path.write_text(f'type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n'
                    + '\n'.join(rows) + '\n')
    return path


def run(argv, capsys):
    """Run the CLI in-process; return (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(argv, capsys):
    """Run with --json and return (exit code, parsed stdout, stderr)."""
    code, out, err = run(list(argv) + ['--json'], capsys)
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 1, out
    return code, json.loads(lines[0]), err


@pytest.fixture
def gap_map(tmp_path):
    return write_movingai(tmp_path / 'gap.map', GAP_MAP_ROWS)


@pytest.fixture
def small_yaml(tmp_path):
    """Write a 10 x 8 map_server map at 0.5 m/cell, origin (-1, -2), black top-right block."""
    pixels = np.full((8, 10), 254, dtype=np.uint8)
    pixels[0:3, 7:10] = 0  # image top rows = OccupancyGrid rows 5..7
    (tmp_path / 'small.pgm').write_bytes(b'P5\n10 8\n255\n' + pixels.tobytes())
    path = tmp_path / 'small.yaml'
    path.write_text('image: small.pgm\nresolution: 0.5\norigin: [-1.0, -2.0, 0.0]\n'
                    'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return path


# ---------------------------------------------------------------------------
# --set parsing (needs no planner)


def test_parse_set_options_types_every_field():
    for spec in CONFIG_FIELDS:
        text = {bool: 'true', int: '3', float: '2.5', str: 'x'}[spec.type]
        value = cli.parse_set_options([f'{spec.name}={text}'])[spec.name]
        assert type(value) is spec.type
    assert cli.parse_set_options(['astar_init=False', 'beta=5', 'beta=6']) == {
        'astar_init': False, 'beta': 6.0}


@pytest.mark.parametrize('item, fragment', [
    ('no_such_field=1', "unknown configuration field 'no_such_field'"),
    ('ant_count', 'NAME=VALUE'),
    ('ant_count=2.5', 'ant_count must be an integer'),
    ('beta=high', 'beta must be a number'),
    ('astar_init=1', 'astar_init must be a bool (true or false)'),
])
def test_parse_set_options_errors(item, fragment):
    with pytest.raises(InvalidConfigError, match=re.escape(fragment)):
        cli.parse_set_options([item])


# ---------------------------------------------------------------------------
# plotting (a hand-made result, no planner needed)


def fake_result(grid: GridMap, cells) -> PlanResult:
    cells = np.asarray(cells, dtype=np.intp)
    steps = np.diff(cells, axis=0)
    length = float(np.hypot(steps[:, 0], steps[:, 1]).sum())
    ends = cells[[0, -1]]
    return PlanResult(
        status='success', reason='test', raw_cells=cells, waypoints_cells=ends,
        waypoints_world=grid.cells_to_world(ends), length_cells=length,
        length_m=length * grid.resolution_m, raw_length_cells=length,
        astar_length_cells=length, iterations=0, iterations_run=0,
        best_length_per_iteration=np.zeros(0), dead_ants=0, time_astar_s=0.0,
        time_colony_s=0.0, time_smoothing_s=0.0, time_total_s=0.0,
        start_cell=tuple(cells[0]), goal_cell=tuple(cells[-1]),
        requested_start_cell=tuple(cells[0]), requested_goal_cell=(0, 0), source='astar')


@pytest.mark.timing
def test_save_plan_png_on_the_bundled_warehouse_is_fast(tmp_path):
    pytest.importorskip('matplotlib')
    from aaco_planner.plotting import save_plan_png
    grid = load_map_server_yaml(bundled_map_path()).to_grid()
    inflated = grid.with_blocked(grid.blocked | np.roll(grid.blocked, 3, axis=1))
    free = np.argwhere(~inflated.blocked)
    result = fake_result(grid, [free[0], free[len(free) // 2], free[-1]])
    out = tmp_path / 'warehouse.png'
    started = time.perf_counter()
    save_plan_png(out, grid, inflated, result, title='warehouse')
    elapsed = time.perf_counter() - started
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert elapsed < 5.0, f'{grid.width * grid.height} cells took {elapsed:.2f} s'


def test_save_plan_png_colours(tmp_path):
    mpl = pytest.importorskip('matplotlib')
    from aaco_planner.plotting import save_plan_png
    blocked = np.zeros((20, 30), dtype=bool)
    blocked[:, 15] = True
    grid = GridMap(blocked, 0.1, 0.0, 0.0)
    inflated = grid.with_blocked(blocked | np.roll(blocked, 1, axis=1)
                                 | np.roll(blocked, -1, axis=1))
    out = tmp_path / 'p.png'
    save_plan_png(out, grid, inflated, fake_result(grid, [(2, 2), (3, 3)]))
    image = mpl.image.imread(str(out))
    rgb = np.round(np.asarray(image, dtype=np.float64)[..., :3] * 255.0).astype(int)
    colours = {tuple(px) for px in rgb.reshape(-1, 3).tolist()}
    assert (255, 255, 255) in colours  # free
    assert (0, 0, 0) in colours  # obstacle
    assert (180, 180, 180) in colours  # inflation grey #b4b4b4
    with pytest.raises(ValueError, match='shape'):
        save_plan_png(out, grid, GridMap(np.zeros((3, 3), bool)), fake_result(grid, [(0, 0)]))


def _purple_pixels(path: Path) -> int:
    """Count the pixels of the cost shading (purple: red and blue above green)."""
    import matplotlib.image
    rgb = np.round(np.asarray(matplotlib.image.imread(str(path)), dtype=np.float64)[..., :3]
                   * 255.0).astype(int)
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(((blue - green > 25) & (red - green > 10)).sum())


def test_save_plan_png_shades_the_cost_layer(tmp_path):
    mpl = pytest.importorskip('matplotlib')
    from aaco_planner.plotting import save_plan_png
    blocked = np.zeros((20, 30), dtype=bool)
    blocked[:, 15] = True
    grid = GridMap(blocked, 0.1, 0.0, 0.0)
    cost = np.zeros((20, 30), dtype=np.float32)
    cost[:, 20:26] = 0.5
    cost[:, 15] = 0.9  # under the obstacle: not drawn
    plain, costed = tmp_path / 'plain.png', tmp_path / 'costed.png'
    result = fake_result(grid, [(2, 2), (3, 3)])
    save_plan_png(plain, grid, grid, result)
    save_plan_png(costed, grid, grid.with_cost(cost), result)
    assert _purple_pixels(plain) < 100  # a few where path colours blend
    assert _purple_pixels(costed) > 10_000
    # The cost 0.5 cells have the colour map's colour at 0.5 (on the -0.25..1 scale).
    image = mpl.image.imread(str(costed))
    colours = {tuple(px) for px in np.round(np.asarray(image, dtype=np.float64)[..., :3]
                                            * 255.0).astype(int).reshape(-1, 3).tolist()}
    expected = mpl.colormaps['Purples']((0.5 + 0.25) / 1.25)[:3]
    assert tuple(int(round(255 * v)) for v in expected) in colours
    assert (0, 0, 0) in colours  # the obstacle stays black


def test_importing_cli_and_plotting_does_not_import_matplotlib():
    code = ('import sys, aaco_planner.cli, aaco_planner.plotting; '
            'sys.exit(int("matplotlib" in sys.modules))')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, timeout=60)
    assert done.returncode == 0


def test_save_plan_png_without_matplotlib(tmp_path, monkeypatch):
    import builtins
    from aaco_planner import plotting
    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith('matplotlib'):
            raise ImportError(f'No module named {name!r}')
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, '__import__', no_matplotlib)
    grid = GridMap(np.zeros((3, 3), bool))
    with pytest.raises(RuntimeError, match=r"pip install 'aaco_planner\[plot\]'"):
        plotting.save_plan_png(tmp_path / 'x.png', grid, grid, fake_result(grid, [(0, 0)]))
    code = cli.main([str(write_movingai(tmp_path / 'g.map', GAP_MAP_ROWS)), '--start', '0', '0',
                     '--goal', '1', '1', '--png', str(tmp_path / 'x.png')])
    assert code == 2
    assert not (tmp_path / 'x.png').exists()


# ---------------------------------------------------------------------------
# the CLI end to end (needs the planner)

requires_planner = pytest.mark.skipif(
    importlib.util.find_spec('aaco_planner.core.planner') is None,
    reason='aaco_planner.core.planner not available yet')


@requires_planner
def test_json_fields_on_movingai_map(gap_map, capsys):
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9, '--seed', 3], capsys)
    assert code == 0, err
    for key in ('status', 'reason', 'length_cells', 'length_m', 'raw_length_cells',
                'iterations', 'time_s', 'waypoints_cells', 'path_world', 'iterations_run',
                'dead_ants', 'source', 'goal_cell'):
        assert key in out
    assert out['status'] in ('success', 'timeout')
    waypoints = out['waypoints_cells']
    assert waypoints[0] == [1, 1] and waypoints[-1] == [9, 9]  # [x, y] like --start
    # The only way through the wall is the gap at x = 5, y = 5.
    assert [5, 5] in out['raw_path_cells']
    # Moving AI grids: 1 m cells, origin 0, so a cell's centre is (x + 0.5, y + 0.5).
    assert out['path_world'] == [[x + 0.5, y + 0.5] for x, y in waypoints]
    assert out['length_m'] == pytest.approx(out['length_cells'])
    assert out['length_cells'] <= out['raw_length_cells'] + 1e-9
    assert out['length_cells'] >= math.dist((1, 1), (5, 5)) + math.dist((5, 5), (9, 9)) - 1e-9
    assert out['time_s'] > 0.0
    assert out['map_width'] == 11 and out['map_format'] == 'movingai'


@requires_planner
def test_human_summary(gap_map, capsys):
    code, out, err = run([gap_map, '--start', 1, 1, '--goal', 9, 9, '--seed', 3], capsys)
    assert code == 0, err
    assert 'cells' in out and 'ms' in out and out.count('\n') >= 3
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)


@requires_planner
def test_start_is_column_then_row(tmp_path, capsys):
    # Row 0 (top line) is free except x = 1; --start 1 0 is that blocked cell.
    rows = ['.@...'] + ['.....'] * 4
    path = write_movingai(tmp_path / 'c.map', rows)
    args = [path, '--goal', 4, 4, '--set', 'start_escape_m=0']
    code, out, err = run_json(args + ['--start', 1, 0], capsys)
    assert code == 2 and out['status'] == 'error' and out['code'] == 'start_occupied'
    assert 'error' in err
    code, out, err = run_json(args + ['--start', 0, 1], capsys)
    assert code == 0, err
    assert out['waypoints_cells'][0] == [0, 1]


@requires_planner
def test_seed_reproducible_and_set_changes_the_run(gap_map, capsys):
    args = [gap_map, '--start', 0, 0, '--goal', 10, 10, '--seed', 7]
    first = run_json(args, capsys)[1]
    second = run_json(args, capsys)[1]
    assert first['raw_path_cells'] == second['raw_path_cells']
    assert first['seed'] == 7
    limited = run_json(args + ['--set', 'max_iterations=2', '--set', 'stagnation_limit=0'],
                       capsys)[1]
    assert limited['iterations_run'] <= 2
    astar = run_json(args + ['--set', 'algorithm=astar'], capsys)[1]
    assert astar['source'] == 'astar' and astar['algorithm'] == 'astar'
    assert astar['iterations_run'] == 0


@requires_planner
@pytest.mark.parametrize('algorithm', ['aaco', 'aco', 'astar'])
def test_algorithm_choice(gap_map, capsys, algorithm):
    code, out, err = run_json([gap_map, '--start', 0, 0, '--goal', 10, 10, '--seed', 1,
                               '--algorithm', algorithm, '--set', 'max_iterations=5',
                               '--set', 'stagnation_limit=0'], capsys)
    assert code == 0, err
    assert out['algorithm'] == algorithm
    if algorithm == 'astar':
        assert out['source'] == 'astar'


@requires_planner
def test_robot_radius_closes_the_gap(gap_map, capsys):
    args = [gap_map, '--start', 1, 1, '--goal', 9, 9, '--seed', 1]
    assert run_json(args + ['--robot-radius', 0.5], capsys)[0] == 0
    code, out, err = run_json(args + ['--robot-radius', 1.0], capsys)
    assert code == 3
    assert out['status'] == 'error' and out['code'] == 'no_path'
    assert err.startswith('aaco_plan: error: ')


@requires_planner
def test_no_path_exit_3(tmp_path, capsys):
    path = write_movingai(tmp_path / 'split.map', SPLIT_MAP_ROWS)
    code, out, err = run([path, '--start', 0, 0, '--goal', 6, 6], capsys)
    assert code == 3
    assert out == '' and 'aaco_plan: error' in err


@requires_planner
def test_world_coordinates_on_map_server_map(small_yaml, capsys):
    # Cell (x, y) has its centre at (-1 + 0.5 (x + 0.5), -2 + 0.5 (y + 0.5)).
    code, out, err = run_json([small_yaml, '--world', '--start', -0.9, -1.8,
                               '--goal', 2.3, -0.6, '--seed', 2], capsys)
    assert code == 0, err
    assert out['waypoints_cells'][0] == [0, 0]
    assert out['waypoints_cells'][-1] == [6, 2]
    # The path runs from the exact points (not the cell centres), as the node's does.
    assert out['path_world'][0] == pytest.approx([-0.9, -1.8])
    assert out['path_world'][-1] == pytest.approx([2.3, -0.6])
    world = np.array(out['path_world'])
    assert out['length_m'] == pytest.approx(np.hypot(*np.diff(world, axis=0).T).sum())
    # Same plan in cell indices.
    code, cells, err = run_json([small_yaml, '--start', 0, 0, '--goal', 6, 2, '--seed', 2],
                                capsys)
    assert code == 0, err
    assert cells['waypoints_cells'] == out['waypoints_cells']


@requires_planner
def test_map_server_rows_are_y_up(small_yaml, capsys):
    # The black block is the top-right of the image: x 7..9, y 5..7 of the grid.
    args = ['--set', 'goal_tolerance_m=0', '--start', 0, 0]
    code, out, _ = run_json([small_yaml, '--goal', 8, 6] + args, capsys)
    assert code == 2 and out['code'] == 'goal_occupied'
    code, out, err = run_json([small_yaml, '--goal', 8, 1] + args, capsys)
    assert code == 0, err


@requires_planner
@pytest.mark.parametrize('argv, fragment', [
    (['--start', 0, 0], '--goal'),
    (['--start', 0, 0, '--goal', 'a', 1], 'integer cell indices'),
    (['--start', 0, 0, '--goal', 1.5, 1], 'integer cell indices'),
    (['--start', 0, 0, '--goal', 11, 3], 'outside'),
    (['--start', -1, 0, '--goal', 3, 3], 'outside'),
    (['--start', 0, 0, '--goal', 3, 3, '--set', 'bogus=1'], "unknown configuration field"),
    (['--start', 0, 0, '--goal', 3, 3, '--set', 'ant_count=0'], 'ant_count'),
    (['--start', 0, 0, '--goal', 3, 3, '--set', 'astar_init=yes'], 'true or false'),
    (['--start', 0, 0, '--goal', 3, 3, '--robot-radius', -1], 'robot-radius'),
    (['--start', 0, 0, '--goal', 3, 3, '--algorithm', 'dijkstra'], 'invalid choice'),
    (['--start', 0, 0, '--goal', 3, 3, '--world', '--set', 'seed=-5'], 'seed'),
])
def test_bad_input_exit_2(gap_map, capsys, argv, fragment):
    code, out, err = run([gap_map] + argv, capsys)
    assert code == 2
    assert fragment in err


@requires_planner
def test_bad_map_files_exit_2(tmp_path, capsys):
    code, _, err = run([tmp_path / 'missing.yaml', '--start', 0, 0, '--goal', 1, 1], capsys)
    assert code == 2 and 'not found' in err
    other = tmp_path / 'm.txt'
    other.write_text('x')
    code, _, err = run([other, '--start', 0, 0, '--goal', 1, 1], capsys)
    assert code == 2 and 'map format' in err
    broken = tmp_path / 'b.map'
    broken.write_text('type octile\nheight 1\nwidth 2\nmap\n.X\n')
    code, _, err = run([broken, '--start', 0, 0, '--goal', 1, 0], capsys)
    assert code == 2 and 'unknown terrain' in err


@requires_planner
def test_png_output(gap_map, tmp_path, capsys):
    pytest.importorskip('matplotlib')
    out_png = tmp_path / 'plan.png'
    code, out, err = run([gap_map, '--start', 1, 1, '--goal', 9, 9, '--robot-radius', 0.5,
                          '--png', out_png], capsys)
    assert code == 0, err
    assert out_png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    code, _, err = run([gap_map, '--start', 1, 1, '--goal', 9, 9,
                        '--png', tmp_path / 'no_dir' / 'p.png'], capsys)
    assert code == 2 and 'cannot write' in err


@requires_planner
def test_console_exit_codes_through_a_subprocess(tmp_path):
    # One process start shows that main()'s code reaches the shell; the in-process tests
    # (test_no_path_exit_3, test_bad_input_exit_2, ...) check which code each case gets.
    split = write_movingai(tmp_path / 'split.map', SPLIT_MAP_ROWS)
    none = subprocess.run([sys.executable, '-m', 'aaco_planner.cli', str(split),
                           '--start', '0', '0', '--goal', '6', '6', '--json'],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert none.returncode == 3, none.stderr
    assert json.loads(none.stdout)['code'] == 'no_path'


@requires_planner
def test_outside_the_map_shows_the_point_as_given_and_the_extent(small_yaml, capsys):
    # Issue 13, item 5: x = 1e12 m used to read as the clamped "col 10"; the map's extent
    # (x -1..4 m, y -2..2 m) was never shown.
    code, out, err = run_json([small_yaml, '--world', '--start', 1e12, 0.0,
                               '--goal', 2.3, -0.6], capsys)
    assert code == 2 and out['code'] == 'start_outside_map'
    assert '(1e+12, 0.000) m' in err  # issue 20: 7 digits at most for a huge coordinate
    assert 'x -1.000..4.000 m, y -2.000..2.000 m' in err
    assert 'col' not in err
    code, out, err = run_json([small_yaml, '--start', 0, 0, '--goal', 40, -3], capsys)
    assert code == 2 and out['code'] == 'goal_outside_map'
    assert 'x=40 y=-3' in err and 'cells x 0..9, y 0..7' in err


@requires_planner
@pytest.mark.parametrize('name', ['plan.xyz', 'plan.PNG.txt', 'plan', 'plan.svg'])
def test_png_refuses_other_extensions(gap_map, tmp_path, capsys, name):
    target = tmp_path / name
    code, out, err = run([gap_map, '--start', 1, 1, '--goal', 9, 9, '--png', target], capsys)
    assert code == 2 and '.png' in err
    assert not target.exists()


@requires_planner
def test_map_yaml_with_a_png_image(tmp_path, capsys):
    # map_server reads PNG; "not a greyscale PGM" was the old answer (issue 13, item 5).
    image_module = pytest.importorskip('PIL.Image')
    pixels = np.full((8, 10), 254, dtype=np.uint8)
    pixels[:, 5] = 0
    pixels[0, 5] = 254  # a gap at the top of the wall
    image_module.fromarray(pixels, 'L').save(tmp_path / 'm.png')
    (tmp_path / 'm.yaml').write_text('image: m.png\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\n'
                                     'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n')
    code, out, err = run_json([tmp_path / 'm.yaml', '--start', 1, 1, '--goal', 8, 1], capsys)
    assert code == 0, err
    assert 'PGM' not in err
    assert max(y for _, y in out['waypoints_cells']) == 7  # through the gap (image row 0 = top)


# ---------------------------------------------------------------------------
# issue 10: the node's parameters (--params-file, --set) and its map preparation

WAREHOUSE_PROFILE = REPO / 'config' / 'warehouse.yaml'
requires_yaml = pytest.mark.skipif(importlib.util.find_spec('yaml') is None,
                                   reason='--params-file needs PyYAML (the ROS wheels bring it)')
WAREHOUSE_ENDS = ['--world', '--start', -13, -22, '--goal', 12, 22]
# An open 30 x 15 room (1 m cells) with a block hanging from the top at x 12..17, y 0..7:
# the shortest path from (2, 3) to (27, 3) runs along the block's lower edge.
ROOM_ROWS = [''.join('@' if y <= 7 and 12 <= x <= 17 else '.' for x in range(30))
             for y in range(15)]
ROOM_ENDS = ['--start', 2, 3, '--goal', 27, 3, '--seed', 1]
ROOM_GRADIENT = ['--set', 'inflation_radius=5.0', '--set', 'cost_scaling_factor=0.5']


def write_params(path: Path, body: str, key: str = '/aaco_planner') -> Path:
    """Write a node parameter file with ``body`` (YAML lines) under ``key``."""
    lines = ''.join(f'    {line}\n' for line in body.splitlines())
    path.write_text(f'{key}:\n  ros__parameters:\n{lines}')
    return path


def profile_values(**changes) -> dict:
    """Return the warehouse profile's ros__parameters (read with PyYAML) with ``changes``."""
    yaml = pytest.importorskip('yaml')
    values = yaml.safe_load(WAREHOUSE_PROFILE.read_text())['/aaco_planner']['ros__parameters']
    return {**values, **changes}


@requires_yaml
@requires_planner
def test_params_file_warehouse_profile_plans_like_a_direct_planner_call(capsys):
    # The node's own profile on the bundled map, every value from the file: the CLI's
    # answer is what Planner gives on the node's map preparation (built here by hand).
    pytest.importorskip('yaml')
    from aaco_planner.core.costs import cost_layer
    from aaco_planner.core.inflation import inflate
    from aaco_planner.core.planner import Planner
    from aaco_planner.core.result import OBJECTIVE_KEYS
    from aaco_planner.core.settings import settings_from_values

    code, out, err = run_json([bundled_map_path(), *WAREHOUSE_ENDS, '--params-file',
                               WAREHOUSE_PROFILE, '--seed', 4,
                               '--set', 'max_planning_time=0.0'], capsys)
    assert code == 0, err
    settings = settings_from_values(profile_values(seed=4, max_planning_time=0.0))
    assert (out['robot_radius_m'], out['inflation_radius_m'], out['cost_scaling_factor']) == \
        (0.3, 0.55, 3.0)
    assert out['cost_layer'] is True and out['algorithm'] == 'aaco'
    raw = load_map_server_yaml(bundled_map_path()).to_grid(occupied_threshold=65)
    costed = raw.with_cost(cost_layer(raw.blocked, raw.resolution_m, 0.3, 0.55, 3.0))
    planner = Planner(inflate(costed, 0.3), raw_grid=raw)
    start = raw.world_to_cell(-13.0, -22.0)
    goal = raw.world_to_cell(12.0, 22.0)
    direct = planner.plan(start, goal, settings.config)
    assert out['waypoints_cells'] == [[c, r] for r, c in direct.waypoints_cells.tolist()]
    assert out['raw_path_cells'] == [[c, r] for r, c in direct.raw_cells.tolist()]
    for key in OBJECTIVE_KEYS:
        assert out[key] == pytest.approx(getattr(direct, key), rel=1e-12), key
    # J is length + 3 cost + 1 turning (the profile's weights); the path keeps off the racks.
    assert out['objective'] == pytest.approx(out['objective_length_m'] + 3.0
                                             * out['objective_cost'] + out['objective_turn'])
    assert out['objective'] > out['objective_length_m']
    assert 0.3 <= out['clearance_min_m'] <= out['clearance_mean_m']


@requires_planner
def test_plain_cli_plans_as_a_direct_planner_call(small_yaml, gap_map, capsys):
    # Without --params-file the CLI is core plan() on the grid inflated by --robot-radius
    # (the node's 0.3 m when not given), with the preset's configuration.
    from aaco_planner.core.config import PlannerConfig
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_movingai_map
    from aaco_planner.core.planner import plan

    cases = [
        (bundled_map_path(), load_map_server_yaml(bundled_map_path()).to_grid(),
         [*WAREHOUSE_ENDS, '--robot-radius', 0.3], 0.3, PlannerConfig(seed=2)),
        (small_yaml, load_map_server_yaml(small_yaml).to_grid(),
         ['--start', 0, 0, '--goal', 6, 2], 0.3, PlannerConfig(seed=2)),
        (gap_map, load_movingai_map(gap_map), ['--start', 1, 1, '--goal', 9, 9, '--preset',
                                               'paper', '--robot-radius', 0.5],
         0.5, PlannerConfig.preset('paper', seed=2)),
    ]
    for path, grid, argv, radius, config in cases:
        code, out, err = run_json([path, *argv, '--seed', 2], capsys)
        assert code == 0, err
        planned_on = inflate(grid, radius)
        cells = [int(v) for v in out['requested_start_cell'][::-1]], \
            [int(v) for v in out['requested_goal_cell'][::-1]]
        before = plan(planned_on, cells[0], cells[1], config)
        assert out['waypoints_cells'] == [[c, r] for r, c in before.waypoints_cells.tolist()]
        assert out['raw_path_cells'] == [[c, r] for r, c in before.raw_cells.tolist()]
        assert out['length_cells'] == before.length_cells
        assert out['iterations'] == before.iterations
        assert out['cost_layer'] is False and out['inflation_radius_m'] == 0.0
        assert out['robot_radius_m'] == radius
        assert out['objective'] == pytest.approx(before.objective, rel=1e-12)
        assert out['objective_cost'] == 0.0 and out['clearance_min_m'] > 0.0


@requires_planner
def test_cost_layer_moves_the_path_only_with_a_cost_weight(tmp_path, capsys):
    room = write_movingai(tmp_path / 'room.map', ROOM_ROWS)
    plain = run_json([room, *ROOM_ENDS], capsys)[1]
    costed = run_json([room, *ROOM_ENDS, *ROOM_GRADIENT], capsys)[1]
    aware = run_json([room, *ROOM_ENDS, *ROOM_GRADIENT, '--set', 'cost_weight=3.0'],
                     capsys)[1]
    assert plain['cost_layer'] is False and costed['cost_layer'] is True
    # cost_weight 0: the same path, now with the cost it collects along the block.
    assert costed['waypoints_cells'] == plain['waypoints_cells']
    assert costed['objective'] == plain['objective'] == plain['objective_length_m']
    assert plain['objective_cost'] == 0.0 and costed['objective_cost'] > 1.0
    # cost_weight 3: the path leaves the block's edge; J of the plain path would be higher.
    assert aware['waypoints_cells'] != plain['waypoints_cells']
    assert aware['objective_cost'] < 0.5 * costed['objective_cost']
    assert aware['clearance_min_m'] > plain['clearance_min_m'] + 1.0
    assert aware['objective'] < costed['objective_length_m'] + 3.0 * costed['objective_cost']
    assert aware['objective_length_m'] > plain['objective_length_m']


@requires_yaml
@requires_planner
@pytest.mark.parametrize('key', ['/aaco_planner', 'aaco_planner', '/**', 'my_planner'])
def test_params_file_node_keys(gap_map, tmp_path, capsys, key):
    params = write_params(tmp_path / 'p.yaml', 'robot_radius: 1.0', key)
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9,
                               '--params-file', params], capsys)
    assert code == 3 and out['code'] == 'no_path'  # 1 m closes the gap: the file was read


@requires_yaml
@requires_planner
def test_params_file_layers_preset_file_flags_set(gap_map, tmp_path, capsys):
    args = [gap_map, '--start', 1, 1, '--goal', 9, 9, '--seed', 1]
    closed = write_params(tmp_path / 'closed.yaml', 'robot_radius: 1.0\nalgorithm: astar')
    assert run_json(args + ['--params-file', closed], capsys)[0] == 3
    code, out, err = run_json(args + ['--params-file', closed, '--robot-radius', 0.5], capsys)
    assert code == 0, err
    assert out['robot_radius_m'] == 0.5 and out['algorithm'] == 'astar'
    assert run_json(args + ['--params-file', closed, '--robot-radius', 0.5,
                            '--set', 'robot_radius=1.0'], capsys)[0] == 3
    # preset < file < --algorithm < --set, for the algorithm.
    opened = write_params(tmp_path / 'open.yaml', "algorithm: 'astar'\nrobot_radius: 0.0")
    for extra, algorithm in ([['--preset', 'traditional'], 'astar'],
                             [['--preset', 'traditional', '--algorithm', 'aco'], 'aco'],
                             [['--algorithm', 'aco', '--set', 'algorithm=aaco'], 'aaco']):
        code, out, err = run_json(args + ['--params-file', opened] + extra, capsys)
        assert code == 0, err
        assert out['algorithm'] == algorithm, extra
    # Names the file leaves out take the node's defaults (robot_radius 0.3 m), as without one.
    other = write_params(tmp_path / 'other.yaml', 'beta: 5.0')
    assert run_json(args + ['--params-file', other], capsys)[1]['robot_radius_m'] == 0.3
    assert run_json(args, capsys)[1]['robot_radius_m'] == 0.3


@requires_yaml
@requires_planner
def test_params_file_accepts_and_ignores_node_only_parameters(gap_map, tmp_path, capsys):
    args = [gap_map, '--start', 1, 1, '--goal', 9, 9, '--seed', 1]
    bare = write_params(tmp_path / 'bare.yaml', 'robot_radius: 0.5')
    node_only = write_params(tmp_path / 'node.yaml', '\n'.join([
        'robot_radius: 0.5', "map_topic: 'costmap'", 'planner_threads: 4',
        'max_queued_plans: 2', 'path_resolution: 0.1', 'publish_pheromone: true',
        'replan_cache_mb: 0.0', 'map_subscribe_transient_local: false']))
    first = run_json(args + ['--params-file', bare], capsys)
    second = run_json(args + ['--params-file', node_only], capsys)
    assert first[0] == second[0] == 0, second[2]
    assert first[1]['waypoints_cells'] == second[1]['waypoints_cells']
    # The node's own files work as they are.
    code, out, err = run_json(args + ['--params-file', REPO / 'config' / 'aaco_planner.yaml',
                                      '--robot-radius', 0.0], capsys)
    assert code == 0, err
    assert out['robot_radius_m'] == 0.0


@requires_yaml
@requires_planner
@pytest.mark.parametrize('body, fragment', [
    ('no_such_parameter: 1', "unknown parameter 'no_such_parameter'"),
    ('robot_radius: 0.3\nfoo:\n  bar: 1.0', "unknown parameter 'foo.bar'"),
    ('beta: 5', 'beta must be a double, got 5 (write 5.0)'),
    ('ant_count: 0', 'ant_count'),
    ("heuristic: 'nearest'", 'heuristic'),
    ('allow_unknown: 1', 'allow_unknown must be a bool'),
    ("map_topic: ''", 'map_topic must not be empty'),
    ('tau_base: 20.0\ntau_astar: 10.0', 'tau_astar'),
])
def test_params_file_bad_names_and_values_exit_2(gap_map, tmp_path, capsys, body, fragment):
    params = write_params(tmp_path / 'bad.yaml', body)
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9,
                               '--params-file', params], capsys)
    assert code == 2
    assert out['status'] == 'error' and out['code'] == 'invalid_config'
    assert fragment in err and fragment in out['reason']
    assert len(err.strip().splitlines()) == 1, err


@requires_yaml
@requires_planner
@pytest.mark.parametrize('text, fragment', [
    (None, 'cannot read --params-file'),
    ('/aaco_planner:\n  ros__parameters: [1, 2\n', 'not valid YAML'),
    ('', 'has no parameters'),
    ('just text', 'has no parameters'),
    ('/aaco_planner:\n  beta: 5.0\n', 'has no ros__parameters'),
    ('/a:\n  ros__parameters: {}\n/b:\n  ros__parameters: {}\n', 'several nodes (/a, /b)'),
])
def test_params_file_unusable_files_exit_2(gap_map, tmp_path, capsys, text, fragment):
    params = tmp_path / 'p.yaml'
    if text is not None:
        params.write_text(text)
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9,
                               '--params-file', params], capsys)
    assert code == 2 and out['status'] == 'error'
    assert fragment in err
    assert len(err.strip().splitlines()) == 1, err


def test_parse_set_options_takes_the_node_names():
    from aaco_planner.core.parameters import PARAMETERS

    for spec in PARAMETERS:
        text = {bool: 'false', int: '3', float: '2.5', str: 'x'}[spec.type]
        value = cli.parse_set_options([f'{spec.name}={text}'])[spec.name]
        assert type(value) is spec.type, spec.name
    assert cli.parse_set_options(['goal_tolerance=0.2', 'cost_scaling_factor=3']) == {
        'goal_tolerance': 0.2, 'cost_scaling_factor': 3.0}


@requires_planner
def test_set_node_names(small_yaml, gap_map, capsys):
    # goal_tolerance is the node's name of goal_tolerance_m; the later one wins.
    args = [small_yaml, '--start', 0, 0, '--goal', 8, 6]
    assert run_json(args + ['--set', 'goal_tolerance=0'], capsys)[1]['code'] == 'goal_occupied'
    code, out, err = run_json(args + ['--set', 'goal_tolerance=0', '--set',
                                      'goal_tolerance_m=1.0'], capsys)
    assert code == 0, err
    assert out['goal_cell'] != out['requested_goal_cell']
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9, '--set',
                               'inflation_radius=0.55', '--set', 'cost_scaling_factor=3',
                               '--set', 'robot_radius=0.5'], capsys)
    assert code == 0, err
    assert (out['inflation_radius_m'], out['cost_scaling_factor'], out['robot_radius_m']) == \
        (0.55, 3.0, 0.5)
    assert out['cost_layer'] is True
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9,
                               '--set', 'inflation_radius=-1.0'], capsys)
    assert code == 2 and 'inflation_radius' in err


@requires_planner
def test_png_shows_the_cost_layer(tmp_path, capsys):
    pytest.importorskip('matplotlib')
    room = write_movingai(tmp_path / 'room.map', ROOM_ROWS)
    plain, costed = tmp_path / 'plain.png', tmp_path / 'costed.png'
    assert run([room, *ROOM_ENDS, '--png', plain], capsys)[0] == 0
    code, out, err = run([room, *ROOM_ENDS, *ROOM_GRADIENT, '--set', 'cost_weight=3.0',
                          '--png', costed], capsys)
    assert code == 0, err
    assert costed.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert _purple_pixels(plain) < 100  # a few where path colours blend
    assert _purple_pixels(costed) > 10_000


def test_params_file_without_pyyaml_says_so(gap_map, tmp_path, capsys, monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_yaml(name, *args, **kwargs):
        if name == 'yaml' or name.startswith('yaml.'):
            raise ImportError(f'No module named {name!r}')
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, '__import__', no_yaml)
    params = write_params(tmp_path / 'p.yaml', 'beta: 5.0')
    code, out, err = run_json([gap_map, '--start', 1, 1, '--goal', 9, 9,
                               '--params-file', params], capsys)
    assert code == 2 and out['code'] == 'missing_dependency'
    assert 'pip install pyyaml' in err


# ---------------------------------------------------------------------------
# issue 24: one table, the node's defaults, --algorithm and --preset


def _settings(argv):
    """Return the settings aaco_plan builds from ``argv`` (no map is read)."""
    return cli._build_settings(cli.build_parser().parse_args(
        ['m.map', '--start', '0', '0', '--goal', '1', '1'] + [str(a) for a in argv]))


def test_the_cli_takes_the_node_defaults():
    from aaco_planner.core.settings import settings_from_values

    node = settings_from_values({})
    assert _settings([]) == node
    assert (node.robot_radius_m, node.config.max_planning_time_s) == (0.3, 5.0)
    assert node.occupied_threshold == 65
    # --help says so.
    text = cli.build_parser().format_help()
    assert 'default 0.3' in ' '.join(text.split())
    assert 'default 65' in ' '.join(text.split())


def test_algorithm_sets_the_algorithm_parameter_and_nothing_else():
    from aaco_planner.core.config import PlannerConfig
    from aaco_planner.core.settings import settings_from_values

    for algorithm in ('aaco', 'aco', 'astar'):
        by_flag = _settings(['--algorithm', algorithm])
        assert by_flag == _settings(['--set', f'algorithm={algorithm}'])
        assert by_flag == settings_from_values({'algorithm': algorithm})  # the node's answer
        assert by_flag.config == PlannerConfig(algorithm=algorithm,
                                               max_planning_time_s=5.0)
    # --algorithm aco is not the paper's baseline preset: that is --preset traditional.
    aco, traditional = _settings(['--algorithm', 'aco']), _settings(['--preset', 'traditional'])
    assert traditional.config == PlannerConfig.preset('traditional', max_planning_time_s=5.0)
    assert (aco.config.ant_count, traditional.config.ant_count) == (20, 50)
    # With a preset, --algorithm changes only the algorithm.
    paper_astar = _settings(['--preset', 'paper', '--algorithm', 'astar'])
    assert paper_astar.config == PlannerConfig.preset('paper', algorithm='astar',
                                                      max_planning_time_s=5.0)


@pytest.mark.parametrize('argv, fragment', [
    (['--preset', 'aaco'], "invalid choice: 'aaco'"),
    (['--algorithm', 'traditional'], "invalid choice: 'traditional'"),
])
def test_preset_and_algorithm_names_have_one_meaning(argv, fragment, capsys):
    code = cli.main(['m.map', '--start', '0', '0', '--goal', '1', '1'] + argv)
    assert code == 2
    assert fragment in capsys.readouterr().err


def test_importing_the_cli_loads_nothing_of_aaco_planner_ros():
    code = ('import sys, aaco_planner.cli; '
            'ros = sorted(m for m in sys.modules if m.startswith("aaco_planner.ros")); '
            'print(ros); sys.exit(int(bool(ros)))')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
