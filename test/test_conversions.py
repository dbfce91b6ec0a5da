"""Message <-> core conversions (message classes only, no rclpy.init, no DDS)."""

from __future__ import annotations

import array
import math

import numpy as np
import pytest

pytest.importorskip('nav_msgs')

from geometry_msgs.msg import Quaternion  # noqa: E402
from nav_msgs.msg import OccupancyGrid  # noqa: E402

from aaco_planner.core.errors import InvalidMapError  # noqa: E402
from aaco_planner.core.grid import GridMap  # noqa: E402
from aaco_planner.ros.conversions import grid_from_occupancy_grid  # noqa: E402
from aaco_planner.ros.conversions import occupancy_data_view  # noqa: E402
from aaco_planner.ros.conversions import occupancy_grid_from_grid  # noqa: E402
from aaco_planner.ros.conversions import path_from_waypoints  # noqa: E402
from aaco_planner.ros.conversions import pheromone_grid  # noqa: E402
from aaco_planner.ros.conversions import quaternion_from_yaw  # noqa: E402
from aaco_planner.ros.conversions import same_occupancy_grid  # noqa: E402
from aaco_planner.ros.conversions import waypoints_of_path  # noqa: E402
from aaco_planner.ros.conversions import yaw_from_quaternion  # noqa: E402


def _map(values, resolution=0.5, origin=(1.0, -2.0), quaternion=(0.0, 0.0, 0.0, 1.0),
         width=None, height=None, data=None) -> OccupancyGrid:
    values = np.asarray(values, dtype=np.int8)
    msg = OccupancyGrid()
    msg.header.frame_id = 'map'
    msg.info.resolution = float(resolution)
    msg.info.height = values.shape[0] if height is None else height
    msg.info.width = values.shape[1] if width is None else width
    msg.info.origin.position.x, msg.info.origin.position.y = (float(v) for v in origin)
    o = msg.info.origin.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    msg.data = array.array('b', values.tobytes() if data is None else bytes(data))
    return msg


VALUES = np.array([[0, 0, 100, -1],
                   [0, 64, 65, 0],
                   [30, 0, 0, 99]], dtype=np.int8)   # row 0 = bottom (smallest y)


def test_data_is_viewed_read_only_without_a_copy():
    msg = _map(VALUES)
    assert isinstance(msg.data, array.array)
    view = occupancy_data_view(msg)
    assert not view.flags.writeable
    assert np.shares_memory(view, np.frombuffer(msg.data, dtype=np.int8))
    msg.data[0] = 7
    assert view[0] == 7


def test_grid_cells_follow_occupancy_grid_order_threshold_and_unknown():
    msg = _map(VALUES)
    grid = grid_from_occupancy_grid(msg)
    expected = (VALUES >= 65) | (VALUES < 0)
    np.testing.assert_array_equal(grid.blocked, expected)
    assert (grid.resolution_m, grid.origin_x_m, grid.origin_y_m) == (0.5, 1.0, -2.0)
    # cell (row 0, col 2) holds 100 and lies at the bottom: x = 1 + 2.5 * 0.5, y = -2 + 0.25
    assert grid.world_to_cell(1.0 + 2.5 * 0.5, -2.0 + 0.25) == (0, 2)
    lenient = grid_from_occupancy_grid(msg, occupied_threshold=30, allow_unknown=True)
    np.testing.assert_array_equal(lenient.blocked, VALUES >= 30)


def test_the_message_is_not_modified():
    msg = _map(VALUES)
    before = bytes(msg.data)
    grid_from_occupancy_grid(msg)
    assert bytes(msg.data) == before


@pytest.mark.parametrize('kwargs, words', [
    (dict(width=0), ['size', '0 x 3']),
    (dict(height=0), ['size', '4 x 0']),
    (dict(data=b'\x00' * 11), ['11 values', '12']),
    (dict(resolution=0.0), ['resolution', '0']),
    (dict(resolution=-0.5), ['resolution']),
    (dict(resolution=math.nan), ['resolution']),
    (dict(origin=(math.nan, 0.0)), ['origin', 'finite']),
    (dict(quaternion=(0.0, 0.0, math.sin(0.25), math.cos(0.25))), ['rotated', 'yaw']),
    (dict(quaternion=(0.0, 0.0, 0.0, 2.0)), ['not normalised']),
    (dict(quaternion=(0.0, 0.0, 0.0, 0.0)), ['not normalised']),
    (dict(quaternion=(math.sin(0.3), 0.0, 0.0, math.cos(0.3))), ['roll or pitch']),
    (dict(quaternion=(0.0, 0.0, math.nan, 1.0)), ['finite']),
])
def test_malformed_maps_are_refused_with_the_reason(kwargs, words):
    with pytest.raises(InvalidMapError) as info:
        grid_from_occupancy_grid(_map(VALUES, **kwargs))
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize('bad', [101, 127, -2, -128])
def test_values_outside_the_occupancy_range_are_refused(bad):
    values = VALUES.copy()
    values[1, 1] = bad
    with pytest.raises(InvalidMapError, match='-1 .*0..100'):
        grid_from_occupancy_grid(_map(values))


def test_too_large_map_is_refused_before_reading_the_data():
    msg = _map(np.zeros((1, 1), np.int8), width=100_000, height=100_000)
    with pytest.raises(InvalidMapError, match='max_map_cells'):
        grid_from_occupancy_grid(msg, max_cells=1_000_000)


def test_a_full_turn_of_yaw_is_not_a_rotation():
    q = quaternion_from_yaw(2.0 * math.pi)
    grid = grid_from_occupancy_grid(_map(VALUES, quaternion=(q.x, q.y, q.z, q.w)))
    assert grid.shape == (3, 4)


@pytest.mark.parametrize('resolution', [0.05, 0.1, 0.03, 0.025, 1.0])
def test_float32_resolution_reads_as_the_decimal_the_author_wrote(resolution):
    sent = float(np.float32(resolution))    # what arrives over DDS
    assert sent != resolution or resolution in (0.025, 1.0)
    grid = grid_from_occupancy_grid(_map(VALUES, resolution=sent))
    assert grid.resolution_m == resolution


def test_same_map_ignores_the_stamp_and_sees_any_other_difference():
    same = _map(VALUES)
    same.header.stamp.sec = 42
    assert same_occupancy_grid(_map(VALUES), same)
    one_cell = VALUES.copy()
    one_cell[2, 1] = 1
    others = [_map(one_cell), _map(VALUES, resolution=0.25), _map(VALUES, origin=(1.0, -1.5)),
              _map(VALUES, quaternion=(0.0, 0.0, 1.0, 0.0)), _map(VALUES.reshape(4, 3))]
    renamed = _map(VALUES)
    renamed.header.frame_id = 'odom'
    for other in others + [renamed]:
        assert not same_occupancy_grid(_map(VALUES), other)
        assert not same_occupancy_grid(other, _map(VALUES))


def test_grid_to_message_round_trip():
    rng = np.random.default_rng(3)
    grid = GridMap(rng.random((7, 9)) < 0.3, 0.05, -1.5, 2.25)
    msg = occupancy_grid_from_grid(grid, 'odom')
    assert msg.header.frame_id == 'odom'
    assert (msg.info.width, msg.info.height) == (9, 7)
    assert set(np.frombuffer(msg.data, np.int8).tolist()) <= {0, 100}
    back = grid_from_occupancy_grid(msg)
    np.testing.assert_array_equal(back.blocked, grid.blocked)
    assert math.isclose(back.resolution_m, 0.05, rel_tol=1e-6)
    assert (back.origin_x_m, back.origin_y_m) == (-1.5, 2.25)


@pytest.mark.parametrize('yaw', [0.0, 0.3, -2.0, math.pi - 1e-3, 3.0])
def test_yaw_round_trip(yaw):
    assert math.isclose(yaw_from_quaternion(quaternion_from_yaw(yaw)), yaw, abs_tol=1e-9)


def _yaw(pose) -> float:
    return yaw_from_quaternion(pose.pose.orientation)


def test_path_poses_are_spaced_along_segments_and_face_along_them():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.35], [0.0, 1.35]])
    goal = quaternion_from_yaw(0.7)
    path = path_from_waypoints(points, 'map', resolution_m=0.1, goal_orientation=goal)
    assert path.header.frame_id == 'map'
    xy = waypoints_of_path(path)
    np.testing.assert_allclose(xy[0], points[0])
    np.testing.assert_allclose(xy[-1], points[-1])
    steps = np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(steps <= 0.1 + 1e-9) and np.all(steps > 0)
    for vertex in points:   # every waypoint is a pose
        assert np.min(np.hypot(*(xy - vertex).T)) < 1e-9
    total = sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))
    assert math.isclose(float(steps.sum()), total, rel_tol=1e-9)
    for pose, nxt in zip(path.poses[:-1], xy[1:]):
        here = np.array([pose.pose.position.x, pose.pose.position.y])
        heading = math.atan2(*(nxt - here)[::-1])
        assert math.isclose(math.remainder(_yaw(pose) - heading, 2 * math.pi), 0.0,
                            abs_tol=1e-9)
    assert math.isclose(_yaw(path.poses[-1]), 0.7, abs_tol=1e-9)
    assert all(p.header.frame_id == 'map' for p in path.poses)


def test_path_without_goal_orientation_ends_facing_along_the_last_segment():
    path = path_from_waypoints([[0.0, 0.0], [0.0, 1.0]], 'map', resolution_m=0.25)
    assert len(path.poses) == 5
    assert math.isclose(_yaw(path.poses[-1]), math.pi / 2, abs_tol=1e-9)


def test_path_drops_repeated_points_and_handles_a_single_point():
    path = path_from_waypoints([[1.0, 1.0], [1.0, 1.0]], 'map', resolution_m=0.1,
                               goal_orientation=Quaternion(z=1.0, w=0.0))
    assert len(path.poses) == 1
    assert path.poses[0].pose.orientation.z == 1.0
    assert len(path_from_waypoints(np.zeros((0, 2)), 'map', resolution_m=0.1).poses) == 0


@pytest.mark.parametrize('resolution', [0.0, -1.0, math.nan])
def test_path_resolution_must_be_positive(resolution):
    with pytest.raises(ValueError, match='resolution_m'):
        path_from_waypoints([[0.0, 0.0], [1.0, 0.0]], 'map', resolution_m=resolution)


def test_pheromone_is_scaled_to_0_100():
    grid = GridMap(np.zeros((2, 3), bool), 0.1, 0.0, 0.0)
    pheromone = np.array([[0.0, 1.0, 2.0], [4.0, np.nan, -1.0]])
    msg = pheromone_grid(pheromone, grid, 'map')
    values = np.frombuffer(msg.data, np.int8).reshape(2, 3)
    np.testing.assert_array_equal(values, [[0, 25, 50], [100, 0, 0]])
    assert math.isclose(msg.info.resolution, 0.1, rel_tol=1e-6)


def test_coarse_pheromone_gets_a_coarse_resolution():
    grid = GridMap(np.zeros((7, 9), bool), 0.1, 0.0, 0.0)
    msg = pheromone_grid(np.ones((3, 3)), grid, 'map')
    assert math.isclose(msg.info.resolution, 0.3, rel_tol=1e-6)
    with pytest.raises(ValueError, match='does not match'):
        pheromone_grid(np.ones((2, 5)), grid, 'map')


def test_pose_count_matches_the_built_path():
    from aaco_planner.ros.conversions import path_pose_count

    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.5]])
    for resolution in (0.07, 0.1, 0.5, 3.0):
        built = path_from_waypoints(points, 'map', resolution_m=resolution)
        assert path_pose_count(points, resolution) == len(built.poses), resolution


def test_pose_cap_widens_the_spacing_and_keeps_the_waypoints():
    from aaco_planner.ros.conversions import path_pose_count
    from aaco_planner.ros.conversions import spacing_for_pose_cap

    points = np.array([[0.0, 0.0], [7.8, 0.0], [7.8, 3.0]])
    assert spacing_for_pose_cap(points, 0.1, 1000) == 0.1  # fits: unchanged
    spacing = spacing_for_pose_cap(points, 1e-6, 100_000)
    assert spacing > 1e-6
    assert path_pose_count(points, spacing) <= 100_000
    path = path_from_waypoints(points, 'map', resolution_m=spacing)
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses])
    assert any(np.allclose(row, (7.8, 0.0)) for row in xy)  # the corner is still a pose
    # Only waypoints beyond the cap cannot be fitted.
    assert spacing_for_pose_cap(np.column_stack([np.arange(10.0), np.zeros(10)]), 0.1, 5) \
        is None


@pytest.mark.parametrize('resolution, origin', [(1e-45, (0.0, 0.0)), (3e38, (0.0, 0.0)),
                                                (0.05, (1e308, 0.0)), (0.05, (0.0, -2e7))])
def test_maps_outside_physical_bounds_are_refused(resolution, origin):
    msg = OccupancyGrid()
    msg.header.frame_id = 'map'
    msg.info.width, msg.info.height = 4, 3
    msg.info.resolution = resolution
    msg.info.origin.position.x, msg.info.origin.position.y = origin
    msg.info.origin.orientation.w = 1.0
    msg.data = [0] * 12
    with pytest.raises(InvalidMapError, match='physical bounds') as info:
        grid_from_occupancy_grid(msg)
    assert len(str(info.value)) < 200  # no 300-digit numbers
