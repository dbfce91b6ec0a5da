"""Tests of aaco_planner.core.grid: OccupancyGrid conversion, validation, coordinates."""

from __future__ import annotations

import array
import math
import tracemalloc

import numpy as np
import pytest

from aaco_planner.core.errors import InvalidMapError, PlanningError
from aaco_planner.core.grid import DEFAULT_MAX_MAP_CELLS, GridMap, occupancy_to_blocked


def _values(width: int, height: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(-1, 101, size=width * height).astype(np.int8)


# ---------------------------------------------------------------------------
# from_occupancy: thresholds, unknown, layout


def test_threshold_boundary_default_65():
    data = np.array([0, 64, 65, 100], dtype=np.int8)
    grid = GridMap.from_occupancy(data, 4, 1, 0.05)
    assert grid.blocked.tolist() == [[False, False, True, True]]


@pytest.mark.parametrize('threshold', [1, 30, 50, 99, 100])
def test_custom_threshold(threshold):
    data = np.arange(0, 101, dtype=np.int8)
    grid = GridMap.from_occupancy(data, 101, 1, 1.0, occupied_threshold=threshold)
    assert np.array_equal(grid.blocked[0], np.arange(101) >= threshold)


def test_unknown_blocked_by_default_and_free_when_allowed():
    data = np.array([-1, 0, -1, 100], dtype=np.int8)
    assert GridMap.from_occupancy(data, 2, 2, 1.0).blocked.tolist() == \
        [[True, False], [True, True]]
    assert GridMap.from_occupancy(data, 2, 2, 1.0, allow_unknown=True).blocked.tolist() == \
        [[False, False], [False, True]]


def test_row_major_x_fastest_row_zero_first():
    width, height = 5, 3
    data = np.zeros(width * height, dtype=np.int8)
    data[2 * width + 4] = 100   # x = 4, y = 2
    data[0 * width + 1] = 100   # x = 1, y = 0
    grid = GridMap.from_occupancy(data, width, height, 1.0)
    assert grid.shape == (height, width)
    assert (grid.height, grid.width) == (3, 5)
    assert sorted(map(tuple, np.argwhere(grid.blocked).tolist())) == [(0, 1), (2, 4)]


def test_random_values_match_rule():
    width, height = 13, 7
    data = _values(width, height, 3)
    for threshold in (20, 65):
        for allow in (False, True):
            grid = GridMap.from_occupancy(data, width, height, 0.1,
                                          occupied_threshold=threshold, allow_unknown=allow)
            flat = data.astype(int)
            expected = (flat >= threshold) | ((flat == -1) & (not allow))
            assert np.array_equal(grid.blocked.ravel(), expected)


def test_two_dimensional_data_accepted():
    data = _values(4, 3).reshape(3, 4)
    grid = GridMap.from_occupancy(data, 4, 3, 1.0)
    assert np.array_equal(grid.blocked, occupancy_to_blocked(data))


def test_occupancy_to_blocked_direct():
    values = np.array([[-1, 0], [65, 64]])
    assert occupancy_to_blocked(values).tolist() == [[True, False], [True, False]]
    assert occupancy_to_blocked(values, allow_unknown=True, occupied_threshold=64).tolist() == \
        [[False, False], [True, True]]


def test_geometry_kept():
    grid = GridMap.from_occupancy(np.zeros(6, np.int8), 3, 2, 0.25, -1.5, 2.0)
    assert (grid.resolution_m, grid.origin_x_m, grid.origin_y_m) == (0.25, -1.5, 2.0)


def test_yaw_zero_and_full_turn_accepted():
    data = np.zeros(4, np.int8)
    for yaw in (0.0, -0.0, 2 * math.pi, 1e-9):
        assert GridMap.from_occupancy(data, 2, 2, 1.0, origin_yaw_rad=yaw).shape == (2, 2)


# ---------------------------------------------------------------------------
# from_occupancy: every InvalidMapError case


def _expect_invalid(match: str, **kwargs):
    args = dict(data=np.zeros(6, np.int8), width=3, height=2, resolution_m=0.05)
    args.update(kwargs)
    with pytest.raises(InvalidMapError, match=match) as info:
        GridMap.from_occupancy(**args)
    assert isinstance(info.value, PlanningError)
    assert isinstance(info.value, ValueError)
    assert info.value.code == 'invalid_map'
    return info.value


@pytest.mark.parametrize('size', [5, 7, 0, 12])
def test_data_length_mismatch(size):
    err = _expect_invalid(r'data has', data=np.zeros(size, np.int8))
    assert str(size) in str(err) and '3 x 2' in str(err)


@pytest.mark.parametrize('name', ['width', 'height'])
@pytest.mark.parametrize('value', [0, -1, -100])
def test_nonpositive_size(name, value):
    err = _expect_invalid(name, **{name: value})
    assert str(value) in str(err)


@pytest.mark.parametrize('name', ['width', 'height'])
@pytest.mark.parametrize('value', [2.0, 2.5, '3', None, True, float('nan')])
def test_non_integer_size(name, value):
    _expect_invalid(f'{name} must be an integer', **{name: value})


def test_numpy_integer_size_accepted():
    grid = GridMap.from_occupancy(np.zeros(6, np.int8), np.int64(3), np.int32(2), 1.0)
    assert grid.shape == (2, 3)


@pytest.mark.parametrize('resolution', [0.0, -0.05, float('nan'), float('inf'), -float('inf')])
def test_bad_resolution(resolution):
    _expect_invalid('resolution', resolution_m=resolution)


def test_non_numeric_resolution():
    _expect_invalid('resolution', resolution_m='fine')


@pytest.mark.parametrize('name', ['origin_x_m', 'origin_y_m'])
@pytest.mark.parametrize('value', [float('nan'), float('inf'), -float('inf')])
def test_bad_origin(name, value):
    _expect_invalid(name, **{name: value})


@pytest.mark.parametrize('yaw', [0.1, -0.1, math.pi, math.pi / 2, 1e-3])
def test_rotated_origin_refused(yaw):
    err = _expect_invalid('rotated', origin_yaw_rad=yaw)
    assert 'yaw' in str(err)


@pytest.mark.parametrize('yaw', [float('nan'), float('inf'), 'north'])
def test_bad_yaw(yaw):
    _expect_invalid('yaw', origin_yaw_rad=yaw)


@pytest.mark.parametrize('bad', [-2, 101, 127, -128])
def test_values_outside_range(bad):
    data = np.zeros(6, np.int16)
    data[4] = bad
    err = _expect_invalid(r'-1 \(unknown\) or 0\.\.100', data=data)
    assert str(bad) in str(err)


def test_float_data_refused():
    _expect_invalid('integers', data=np.zeros(6, np.float64))


@pytest.mark.parametrize('threshold', [0, 101, -5])
def test_threshold_out_of_range(threshold):
    _expect_invalid('occupied_threshold', occupied_threshold=threshold)


def test_max_cells_limit_names_the_numbers():
    err = _expect_invalid('max_map_cells', width=10, height=10, data=np.zeros(100, np.int8),
                          max_cells=99)
    assert '100' in str(err) and '99' in str(err)
    assert GridMap.from_occupancy(np.zeros(100, np.int8), 10, 10, 1.0, max_cells=100).shape \
        == (10, 10)


def test_huge_header_refused_before_allocation():
    assert 100_000 * 100_000 > DEFAULT_MAX_MAP_CELLS
    tracemalloc.start()
    try:
        with pytest.raises(InvalidMapError, match='max_map_cells'):
            GridMap.from_occupancy(np.zeros(10, np.int8), 100_000, 100_000, 0.05)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # traced bytes: the same on any machine


def test_max_cells_checked_before_data_is_looked_at():
    class Untouchable:
        def __array__(self, *args, **kwargs):
            raise AssertionError('data was read before the size check')

        def __len__(self):
            raise AssertionError('data was read before the size check')

    with pytest.raises(InvalidMapError, match='max_map_cells'):
        GridMap.from_occupancy(Untouchable(), 100_000, 100_000, 0.05)


# ---------------------------------------------------------------------------
# GridMap constructor


@pytest.mark.parametrize('shape', [(0, 3), (3, 0), (5,), (2, 2, 2)])
def test_constructor_refuses_bad_shapes(shape):
    with pytest.raises(InvalidMapError, match='shape'):
        GridMap(np.zeros(shape, dtype=bool))


@pytest.mark.parametrize('kwargs', [dict(resolution_m=0.0), dict(resolution_m=-1.0),
                                    dict(resolution_m=float('nan')),
                                    dict(origin_x_m=float('inf')),
                                    dict(origin_y_m=float('nan')), dict(origin_x_m='a')])
def test_constructor_refuses_bad_geometry(kwargs):
    with pytest.raises(InvalidMapError):
        GridMap(np.zeros((2, 2), dtype=bool), **kwargs)


def test_constructor_copies_and_freezes():
    source = np.zeros((3, 4), dtype=bool)
    grid = GridMap(source)
    source[1, 1] = True
    assert not grid.blocked.any()
    assert not grid.blocked.flags.writeable
    with pytest.raises(ValueError):
        grid.blocked[0, 0] = True


def test_with_blocked():
    grid = GridMap(np.zeros((2, 3), dtype=bool), 0.5, 1.0, 2.0)
    other = grid.with_blocked(np.ones((2, 3), dtype=bool))
    assert other.blocked.all() and not grid.blocked.any()
    assert (other.resolution_m, other.origin_x_m, other.origin_y_m) == (0.5, 1.0, 2.0)
    with pytest.raises(InvalidMapError, match='shape'):
        grid.with_blocked(np.ones((3, 2), dtype=bool))


def test_contains_and_is_free():
    blocked = np.zeros((2, 3), dtype=bool)
    blocked[1, 2] = True
    grid = GridMap(blocked)
    assert grid.contains(0, 0) and grid.contains(1, 2)
    for cell in [(-1, 0), (0, -1), (2, 0), (0, 3)]:
        assert not grid.contains(*cell) and not grid.is_free(*cell)
    assert grid.is_free(0, 0) and not grid.is_free(1, 2)


# ---------------------------------------------------------------------------
# world <-> cell


@pytest.mark.parametrize('res, ox, oy', [(1.0, 0.0, 0.0), (0.05, -10.0, 3.25),
                                         (0.3, 7.1, -2.9)])
def test_cell_centres_round_trip(res, ox, oy):
    grid = GridMap(np.zeros((7, 9), dtype=bool), res, ox, oy)
    for row in range(grid.height):
        for col in range(grid.width):
            x, y = grid.cell_to_world(row, col)
            assert x == pytest.approx(ox + res * (col + 0.5))
            assert y == pytest.approx(oy + res * (row + 0.5))
            assert grid.world_to_cell(x, y) == (row, col)
    cells = np.argwhere(np.ones(grid.shape, dtype=bool))
    xy = grid.cells_to_world(cells)
    expected = np.array([grid.cell_to_world(r, c) for r, c in cells])
    assert xy.shape == (len(cells), 2)
    assert np.allclose(xy, expected)


def test_world_to_cell_edges_and_outside():
    grid = GridMap(np.zeros((4, 5), dtype=bool), 0.5, 1.0, -2.0)
    assert grid.world_to_cell(1.0, -2.0) == (0, 0)           # lower-left corner
    assert grid.world_to_cell(1.0 - 1e-9, -2.0) == (0, -1)    # just left of the map
    assert grid.world_to_cell(1.0, -2.0 - 1e-9) == (-1, 0)    # just below
    assert grid.world_to_cell(1.0 + 0.5 * 5 - 1e-9, -2.0 + 0.5 * 4 - 1e-9) == (3, 4)
    row, col = grid.world_to_cell(1.0 + 0.5 * 5, 0.0)
    assert col == 5 and not grid.contains(row, col)
    for bad in [(float('nan'), 0.0), (0.0, float('inf'))]:
        with pytest.raises(ValueError):
            grid.world_to_cell(*bad)


def test_cells_to_world_single_pair():
    grid = GridMap(np.zeros((4, 5), dtype=bool), 2.0, 10.0, 20.0)
    assert grid.cells_to_world((1, 3)).tolist() == [[17.0, 23.0]]


# ---------------------------------------------------------------------------
# buffers and mutation


def test_read_only_buffer_from_array_array():
    values = _values(6, 4, 5)
    buf = array.array('b', values.tolist())
    data = np.frombuffer(buf, dtype=np.int8)
    data.setflags(write=False)
    grid = GridMap.from_occupancy(data, 6, 4, 0.1)
    assert np.array_equal(grid.blocked.ravel(), occupancy_to_blocked(values))
    assert list(buf) == values.tolist()


def test_bytes_buffer_and_python_list():
    values = _values(6, 4, 6)
    from_bytes = GridMap.from_occupancy(np.frombuffer(values.tobytes(), dtype=np.int8), 6, 4, 1.0)
    from_list = GridMap.from_occupancy(values.tolist(), 6, 4, 1.0)
    assert np.array_equal(from_bytes.blocked, from_list.blocked)


def test_array_array_directly():
    values = _values(3, 3, 7)
    grid = GridMap.from_occupancy(array.array('b', values.tolist()), 3, 3, 1.0)
    assert np.array_equal(grid.blocked.ravel(), occupancy_to_blocked(values))


def test_input_not_mutated_and_not_aliased():
    data = _values(8, 5, 8)
    before = data.copy()
    grid = GridMap.from_occupancy(data, 8, 5, 1.0, allow_unknown=True)
    assert np.array_equal(data, before)
    data[:] = 100
    assert not grid.blocked.all()


def test_world_to_cell_huge_coordinates():
    grid = GridMap(np.zeros((4, 5), dtype=bool), 0.05)
    try:
        row, col = grid.world_to_cell(1e308, 0.1)
    except ValueError:
        return        # a ValueError is the documented refusal
    assert not grid.contains(row, col)
