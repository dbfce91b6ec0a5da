"""Tests of ``aaco_plan --stop``: a tour through many stops, its JSON, exit codes and PNG."""

from __future__ import annotations


import numpy as np
import pytest

from aaco_planner.core.endpoints import polyline_is_free
from aaco_planner.core.request import prepare_map
from aaco_planner.mapfiles import bundled_map_path, load_map_server_yaml
# The small maps and the in-process runner of the CLI tests.
from test_cli import GAP_MAP_ROWS, run, run_json, SPLIT_MAP_ROWS, write_movingai

#: Seeded and without a time budget: the answer does not depend on the machine's load.
FIXED = ['--robot-radius', 0, '--seed', 3, '--set', 'max_planning_time=0']


@pytest.fixture
def gap_map(tmp_path):
    return write_movingai(tmp_path / 'gap.map', GAP_MAP_ROWS)


def _stops_args(stops):
    return [value for stop in stops for value in ('--stop', *stop)]


def _centre(cell_xy):
    """Return the world centre of a Moving AI cell ``(x, y)`` (1 m cells, origin 0)."""
    return [cell_xy[0] + 0.5, cell_xy[1] + 0.5]


def test_tour_json_on_a_small_map(gap_map, capsys):
    stops = [(9, 9), (1, 9), (9, 1)]
    code, out, err = run_json([gap_map, '--start', 1, 1] + _stops_args(stops) + FIXED, capsys)
    assert code == 0, err
    assert out['status'] == 'success'
    assert sorted(out['order']) == [0, 1, 2]
    assert out['order_exact'] is True and out['order_method'] == 'held_karp'
    for key in ('time_s', 'startup_s', 'time_fields_s', 'time_order_s', 'time_legs_s'):
        assert out[key] >= 0.0
    assert out['time_s'] >= out['time_fields_s'] + out['time_order_s']
    path = np.array(out['path_world'])
    assert path[0].tolist() == _centre((1, 1))
    # Every stop on the path, in the reported order.
    visited = [_centre(stops[k]) for k in out['order']]
    assert [path[i].tolist() for i in out['stop_path_index']] == visited
    assert out['stops_world'] == [_centre(stop) for stop in stops]
    assert out['end_world'] is None
    # The legs, in visiting order, are the path cut at the stops.
    legs = out['legs']
    assert [(leg['from'], leg['to']) for leg in legs] == list(zip(
        ['start'] + out['order'][:-1], out['order']))
    assert legs[0]['path_world'][0] == path[0].tolist()
    assert legs[-1]['path_world'][-1] == path[-1].tolist()
    assert sum(leg['length_m'] for leg in legs) == pytest.approx(out['length_m'])
    assert out['length_m'] == pytest.approx(float(np.hypot(*np.diff(path, axis=0).T).sum()))
    # The only way between the halves is the gap at y = 5: (1, 9) and (9, 9) are
    # far apart, so the best order visits (9, 1) and (9, 9) in a row.
    assert out['order'][0] == 1 or out['order'][-1] == 1


def test_tour_with_a_fixed_end_and_the_summary(gap_map, capsys):
    stops = [(9, 9), (9, 1)]
    args = [gap_map, '--start', 1, 1] + _stops_args(stops) + ['--end', 1, 9] + FIXED
    code, out, err = run_json(args, capsys)
    assert code == 0, err
    assert out['path_world'][-1] == _centre((1, 9))
    assert out['end_world'] == _centre((1, 9))
    assert out['legs'][-1]['to'] == 'end'
    assert len(out['stop_path_index']) == 3
    # Ending at (1, 9), the tour takes (9, 1) first and (9, 9) last.
    assert out['order'] == [1, 0]
    code, text, err = run(args, capsys)
    assert code == 0, err
    assert text.startswith('success: tour through 2 stop(s)')
    assert 'order start -> 1 -> 0 -> end (exact' in text


def test_every_bad_stop_is_named_exit_2(gap_map, capsys):
    # Stop 0 outside the map, stop 2 on the wall (no goal tolerance), stop 1 fine.
    args = [gap_map, '--start', 1, 1, '--stop', 20, 3, '--stop', 2, 2, '--stop', 5, 2,
            '--set', 'goal_tolerance=0.0'] + FIXED
    code, out, err = run_json(args, capsys)
    assert code == 2
    assert out['status'] == 'error' and out['code'] == 'stop_outside_map'
    assert 'stop 0 (20.500, 3.500) m is outside the map' in out['reason']
    assert 'stop 2 (5.500, 2.500) m is blocked' in out['reason']
    assert 'stop 1' not in out['reason']
    assert 'aaco_plan: error: 2 bad stop(s)' in err


def test_an_unreachable_stop_exits_3(tmp_path, capsys):
    path = write_movingai(tmp_path / 'split.map', SPLIT_MAP_ROWS)
    code, out, err = run_json([path, '--start', 0, 0, '--stop', 1, 5, '--stop', 6, 6] + FIXED,
                              capsys)
    assert code == 3
    assert out['code'] == 'stop_unreachable'
    assert 'stop 1 (6.500, 6.500) m cannot be reached' in out['reason']


@pytest.mark.parametrize('argv, fragment', [
    (['--stop', 9, 9, '--goal', 9, 9], 'not allowed with argument'),
    (['--goal', 9, 9, '--end', 1, 9], '--end is the fixed last stop of a tour'),
    (['--stop', 9, 9, '--stop', 1, 9, '--end', 9, 1, '--set', 'max_tour_stops=2'],
     'max_tour_stops = 2'),
    (['--stop', 'a', 9], 'integer cell indices'),
])
def test_bad_tour_arguments_exit_2(gap_map, capsys, argv, fragment):
    code, out, err = run([gap_map, '--start', 1, 1] + argv + FIXED, capsys)
    assert code == 2
    assert fragment in err


def test_tour_png(gap_map, tmp_path, capsys):
    pytest.importorskip('matplotlib')
    picture = tmp_path / 'tour.png'
    code, out, err = run([gap_map, '--start', 1, 1, '--stop', 9, 9, '--stop', 9, 1,
                          '--png', picture] + FIXED, capsys)
    assert code == 0, err
    assert picture.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert f'picture: {picture}' in out


def test_png_numbers_the_stops_in_visiting_order(tmp_path, monkeypatch):
    pytest.importorskip('matplotlib')
    from matplotlib.axes import Axes

    from aaco_planner import plotting
    from aaco_planner.core.grid import GridMap
    labels = []
    original = Axes.annotate

    def record(self, text, xy, *args, **kwargs):
        labels.append((text, tuple(xy)))
        return original(self, text, xy, *args, **kwargs)

    monkeypatch.setattr(Axes, 'annotate', record)
    grid = GridMap(np.zeros((4, 6), bool), 1.0)
    stops = [(5.5, 3.5), (1.5, 2.5), (4.5, 0.5)]
    points = [(0.5, 0.5), (4.5, 0.5), (5.5, 3.5), (1.5, 2.5)]
    plotting.save_tour_png(tmp_path / 't.png', grid, grid, points, (0.5, 0.5), stops,
                           (2, 0, 1), (1, 2, 3))
    numbers = [(text, xy) for text, xy in labels if not text.startswith('#')]
    assert numbers == [('1', (4.5, 0.5)), ('2', (5.5, 3.5)), ('3', (1.5, 2.5))]
    assert [text for text, _ in labels if text.startswith('#')] == ['#2', '#0', '#1']


def test_five_stops_on_the_bundled_warehouse(capsys):
    """Every stop on the path in order, the path clear, not longer than A* leg by leg."""
    map_path = bundled_map_path()
    loaded = load_map_server_yaml(map_path).to_grid()
    prepared = prepare_map(loaded, robot_radius_m=0.3)
    grid = prepared.grid
    rng = np.random.default_rng(22)
    free = np.argwhere(~grid.blocked)
    cells = free[rng.choice(len(free), 6, replace=False)]
    start, *stops = [grid.cell_to_world(int(r), int(c)) for r, c in cells]
    fixed = ['--world', '--seed', 5, '--set', 'max_planning_time=0']
    code, out, err = run_json([map_path, '--start', *start] + _stops_args(stops) + fixed,
                              capsys)
    assert code == 0, err
    assert out['status'] == 'success'
    assert sorted(out['order']) == list(range(5)) and out['order_exact'] is True
    path = np.array(out['path_world'])
    visited = [stops[k] for k in out['order']]
    assert np.allclose([path[i] for i in out['stop_path_index']], visited, atol=1e-9)
    assert polyline_is_free(grid, path)
    by_leg = 0.0
    for a, b in zip([start] + visited[:-1], visited):
        code, leg, err = run_json([map_path, '--start', *a, '--goal', *b, '--algorithm',
                                   'astar'] + fixed, capsys)
        assert code == 0, err
        by_leg += leg['length_m']
    assert out['length_m'] <= by_leg + 1e-6
