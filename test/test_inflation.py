"""Tests of aaco_planner.core.inflation: exact Euclidean-disk dilation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.inflation import inflate, inflate_mask
from third_party_maps import missing_maps_reason, third_party_maps_dir

AWS_MAP = third_party_maps_dir() / 'ros' / 'aws_small_warehouse' / 'map.yaml'
NO_AWS_MAP = missing_maps_reason('ros', 'aws_small_warehouse', 'map.yaml')


def brute_force_disk(blocked: np.ndarray, radius_cells: float) -> np.ndarray:
    """Block every cell whose centre is within ``radius_cells`` of a blocked centre (integers)."""
    height, width = blocked.shape
    out = blocked.copy()
    obstacles = np.argwhere(blocked)
    if len(obstacles) == 0:
        return out
    rows, cols = np.mgrid[0:height, 0:width]
    for r, c in obstacles:
        d2 = (rows - r) ** 2 + (cols - c) ** 2
        # Integer squared distances against r**2 with a tolerance for radii that are
        # integers or square roots of integers up to rounding.
        out |= d2 <= radius_cells * radius_cells + 1e-9
    return out


@pytest.mark.parametrize('seed', range(12))
def test_matches_brute_force_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(1, 25, size=2)
    blocked = rng.random((height, width)) < rng.uniform(0.0, 0.2)
    radii = [0.0, 0.4, 1.0, math.sqrt(2), 1.5, 2.0, math.sqrt(5), 2.9, 3.0, 4.5,
             float(rng.uniform(0, 8)), 30.0]
    for radius in radii:
        got = inflate_mask(blocked, radius)
        assert got.shape == blocked.shape
        assert np.array_equal(got, brute_force_disk(blocked, radius)), (seed, radius)


def _single(size: int = 21) -> np.ndarray:
    blocked = np.zeros((size, size), dtype=bool)
    blocked[size // 2, size // 2] = True
    return blocked


@pytest.mark.parametrize('k', [1, 2, 3, 5, 7])
def test_radius_of_exactly_k_cells_includes_distance_k(k):
    c = 10
    got = inflate_mask(_single(), float(k))
    assert got[c, c + k] and got[c - k, c] and got[c, c - k] and got[c + k, c]
    assert not got[c, c + k + 1]
    assert not got[c + k, c + 1]          # distance sqrt(k^2 + 1) > k
    assert got.sum() == sum(1 for dr in range(-k, k + 1) for dc in range(-k, k + 1)
                            if dr * dr + dc * dc <= k * k)


def test_pythagorean_distance_included_in_metres():
    # 0.25 m at 0.05 m/cell is 5 cells (4.999... in floating point): (3, 4) is at distance 5.
    grid = GridMap(_single(), resolution_m=0.05)
    out = inflate(grid, 0.25).blocked
    assert out[10 + 3, 10 + 4] and out[10 - 4, 10 - 3] and out[10 + 5, 10]
    assert not out[10 + 4, 10 + 4] and not out[10, 10 + 6]
    # 0.15 m / 0.05 m = 2.9999999999999996: distance-3 cells are still inside.
    out = inflate(grid, 0.15).blocked
    assert out[10, 13] and out[7, 10] and not out[11, 13]


def test_zero_radius_is_identity_copy():
    rng = np.random.default_rng(3)
    blocked = rng.random((9, 11)) < 0.3
    got = inflate_mask(blocked, 0.0)
    assert np.array_equal(got, blocked)
    assert got is not blocked
    grid = GridMap(blocked, 0.1)
    assert np.array_equal(inflate(grid, 0.0).blocked, blocked)
    # Below one cell only the obstacle itself is inside the disk.
    assert np.array_equal(inflate(grid, 0.099).blocked, blocked)
    assert not np.array_equal(inflate(grid, 0.1).blocked, blocked)


def test_empty_and_full_maps():
    assert not inflate_mask(np.zeros((5, 7), bool), 3.0).any()
    assert inflate_mask(np.ones((5, 7), bool), 3.0).all()


def test_huge_radius_blocks_everything():
    blocked = np.zeros((6, 40), dtype=bool)
    blocked[0, 0] = True
    assert inflate_mask(blocked, 1000.0).all()
    assert np.array_equal(inflate_mask(blocked, 39.0), brute_force_disk(blocked, 39.0))


@pytest.mark.parametrize('radius', [-0.1, -1e-12, float('nan'), float('inf'), -float('inf')])
def test_bad_radius_refused(radius):
    grid = GridMap(_single(5), 0.05)
    with pytest.raises(InvalidConfigError, match='radius'):
        inflate(grid, radius)
    with pytest.raises(InvalidConfigError, match='radius'):
        inflate_mask(grid.blocked, radius)


def test_non_numeric_radius_refused():
    with pytest.raises(InvalidConfigError, match='robot_radius_m'):
        inflate(GridMap(_single(5)), 'wide')


def test_input_not_mutated_and_geometry_kept():
    rng = np.random.default_rng(8)
    blocked = rng.random((12, 15)) < 0.15
    before = blocked.copy()
    inflate_mask(blocked, 2.5)
    assert np.array_equal(blocked, before)
    grid = GridMap(blocked, 0.05, -3.0, 4.0)
    out = inflate(grid, 0.1)
    assert np.array_equal(grid.blocked, before)
    assert (out.resolution_m, out.origin_x_m, out.origin_y_m) == (0.05, -3.0, 4.0)
    assert out.shape == grid.shape
    assert np.all(out.blocked >= grid.blocked)


def test_read_only_input():
    blocked = _single(9)
    blocked.setflags(write=False)
    got = inflate_mask(blocked, 2.0)
    assert got.flags.writeable and got.sum() == 13


@pytest.mark.skipif(NO_AWS_MAP is not None, reason=str(NO_AWS_MAP))
def test_aws_warehouse_inflates():
    from aaco_planner.mapfiles import load_map_server_yaml
    grid = load_map_server_yaml(AWS_MAP).to_grid()
    out = inflate(grid, 0.3)
    assert out.shape == grid.shape == (1504, 1536)
    assert np.all(out.blocked >= grid.blocked)
    assert out.blocked.sum() > grid.blocked.sum()
    assert not out.blocked.all()
    # Spot-check exactness on a window around some obstacle: 0.3 m / 0.02 m = 15 cells.
    rows, cols = np.nonzero(grid.blocked & ~inflate_mask(~grid.blocked, 1.0))
    pick = len(rows) // 2
    r, c = int(rows[pick]), int(cols[pick])
    r0, r1 = max(0, r - 40), min(grid.height, r + 41)
    c0, c1 = max(0, c - 40), min(grid.width, c + 41)
    window = grid.blocked[r0:r1, c0:c1]
    expected = brute_force_disk(window, 15.0)
    inner = (slice(15, -15), slice(15, -15))
    assert np.array_equal(out.blocked[r0:r1, c0:c1][inner], expected[inner])
