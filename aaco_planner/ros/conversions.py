"""
Conversions between ROS messages and core objects (no algorithm here).

* :func:`grid_from_occupancy_grid`: ``nav_msgs/OccupancyGrid`` to
  :class:`~aaco_planner.core.grid.GridMap`, reading ``data`` through
  ``np.frombuffer`` (read-only, no copy) and refusing malformed maps with
  :class:`~aaco_planner.core.errors.InvalidMapError`.
* :func:`occupancy_grid_from_grid`: a blocked/free grid back to an
  ``OccupancyGrid`` (100 blocked, 0 free), e.g. the inflated map.
* :func:`path_from_waypoints`: smoothed waypoints to a ``nav_msgs/Path``
  sampled every ``resolution_m`` along each segment, each pose facing along
  its segment and the last one with the goal's orientation.
* :func:`pheromone_grid`: a pheromone array as an ``OccupancyGrid`` scaled
  0..100.
"""

from __future__ import annotations

import array
import math

from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
import numpy as np
from numpy.typing import ArrayLike, NDArray
from std_msgs.msg import Header

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.grid import DEFAULT_MAX_MAP_CELLS
from aaco_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from aaco_planner.core.grid import GridMap

__all__ = ['QUATERNION_NORM_TOLERANCE', 'yaw_from_quaternion', 'quaternion_from_yaw',
           'occupancy_data_view', 'grid_from_occupancy_grid', 'occupancy_grid_from_grid',
           'path_from_waypoints', 'pheromone_grid', 'pose_xy', 'waypoints_of_path',
           'path_pose_count', 'spacing_for_pose_cap']

#: Largest accepted deviation of a quaternion's norm from 1.
QUATERNION_NORM_TOLERANCE = 1e-3


def _quaternion_values(q: Quaternion) -> tuple[float, float, float, float]:
    return float(q.x), float(q.y), float(q.z), float(q.w)


def yaw_from_quaternion(q: Quaternion, *, what: str = 'orientation') -> float:
    """
    Return the yaw [rad] of a quaternion that rotates about z only.

    Raises
    ------
    ValueError
        If a component is not finite, the norm is not 1 (within
        :data:`QUATERNION_NORM_TOLERANCE`), or the rotation tilts the z axis
        (roll or pitch).

    """
    x, y, z, w = _quaternion_values(q)
    if not all(math.isfinite(v) for v in (x, y, z, w)):
        raise ValueError(f'{what} quaternion must be finite, got ({x}, {y}, {z}, {w})')
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ValueError(f'{what} quaternion ({x}, {y}, {z}, {w}) is not normalised '
                         f'(norm {norm:.6g})')
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    # The rotated z axis has z component 1 - 2(x^2 + y^2).
    if 2.0 * (x * x + y * y) > 1e-6:
        raise ValueError(f'{what} quaternion ({x:.6g}, {y:.6g}, {z:.6g}, {w:.6g}) has roll or '
                         'pitch; only rotations about z are supported')
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw_rad: float) -> Quaternion:
    """Return the quaternion of a rotation by ``yaw_rad`` about z."""
    half = 0.5 * float(yaw_rad)
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def pose_xy(pose: Pose, *, what: str = 'pose') -> tuple[float, float]:
    """
    Return the ``(x, y)`` [m] of a pose.

    Raises
    ------
    ValueError
        If x or y is not finite.

    """
    x, y = float(pose.position.x), float(pose.position.y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f'{what} position must be finite, got ({x}, {y})')
    return x, y


def occupancy_data_view(msg: OccupancyGrid) -> NDArray[np.integer]:
    """
    Return ``msg.data`` as a flat integer array without copying when possible.

    rclpy stores ``int8[]`` as ``array.array('b')``; that is wrapped with
    ``np.frombuffer`` and marked read-only.  Other sequences are converted.
    """
    data = msg.data
    if isinstance(data, array.array) and data.itemsize == 1 and data.typecode in 'bB':
        view = np.frombuffer(data, dtype=np.int8 if data.typecode == 'b' else np.uint8)
    else:
        view = np.asarray(data)
        if view.size == 0:
            view = view.astype(np.int8)
    view = view.reshape(-1)
    view.setflags(write=False)
    return view


def same_occupancy_grid(a: OccupancyGrid, b: OccupancyGrid) -> bool:
    """
    Return whether two maps have the same frame, geometry and cell values.

    The stamps are not compared: a map server or a costmap republishing an
    unchanged map sends equal maps with new stamps.
    """
    if a.header.frame_id != b.header.frame_id or a.info.width != b.info.width \
            or a.info.height != b.info.height or a.info.resolution != b.info.resolution:
        return False
    if a.info.origin != b.info.origin:
        return False
    values_a, values_b = occupancy_data_view(a), occupancy_data_view(b)
    return values_a.shape == values_b.shape and bool(np.array_equal(values_a, values_b))


def _float32_decimal(value: float) -> float:
    """
    Return the shortest decimal that a float32 field's value stands for.

    ``MapMetaData.resolution`` is float32: 0.05 arrives as 0.0500000007...,
    and a 0.3 m radius would then be 5.99999992 cells, losing the ring of cells
    exactly 6 cells away.  The shortest decimal that rounds to the same
    float32 (0.05) is what the map's author wrote.
    """
    value = float(value)
    if not math.isfinite(value):
        return value
    return float(str(np.float32(value)))


def grid_from_occupancy_grid(msg: OccupancyGrid, *,
                             occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                             allow_unknown: bool = False,
                             max_cells: int = DEFAULT_MAX_MAP_CELLS) -> GridMap:
    """
    Convert an ``OccupancyGrid`` into a blocked/free :class:`GridMap`.

    Parameters
    ----------
    msg : nav_msgs.msg.OccupancyGrid
        The map; not modified.
    occupied_threshold : int
        Values ``>= occupied_threshold`` are blocked.
    allow_unknown : bool
        Treat unknown (``-1``) cells as free.
    max_cells : int
        Largest accepted ``width * height``, checked before the data is read.

    Notes
    -----
    The float32 resolution is read as the shortest decimal that rounds to it
    (0.05, not 0.0500000007), so radii and distances in metres convert to the
    cell counts their author meant.

    Raises
    ------
    InvalidMapError
        Naming the problem: zero width or height, too many cells, resolution
        not finite or <= 0, origin not finite, an origin orientation that is
        not a normalised rotation about z or not zero, a data length that is
        not ``width * height``, or values outside ``-1..100``.

    """
    info = msg.info
    width, height = int(info.width), int(info.height)
    if width <= 0 or height <= 0:
        raise InvalidMapError(f'map size must be > 0, got {width} x {height} cells')
    if width * height > max_cells:
        raise InvalidMapError(f'map of {width} x {height} = {width * height} cells exceeds '
                              f'max_map_cells = {max_cells}')
    resolution = _float32_decimal(info.resolution)
    if not math.isfinite(resolution) or resolution <= 0.0:
        raise InvalidMapError(f'map resolution must be finite and > 0, got {resolution}')
    origin = info.origin
    ox, oy = float(origin.position.x), float(origin.position.y)
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise InvalidMapError(f'map origin must be finite, got ({ox}, {oy})')
    try:
        yaw = yaw_from_quaternion(origin.orientation, what='map origin')
    except ValueError as exc:
        raise InvalidMapError(str(exc)) from None
    data = occupancy_data_view(msg)
    if data.size != width * height:
        raise InvalidMapError(f'map data has {data.size} values, width x height = '
                              f'{width} x {height} = {width * height}')
    return GridMap.from_occupancy(data, width, height, resolution, ox, oy, yaw,
                                  occupied_threshold=occupied_threshold,
                                  allow_unknown=allow_unknown, max_cells=max_cells)


def _grid_message(values: NDArray[np.int8], resolution_m: float, origin_x_m: float,
                  origin_y_m: float, frame_id: str, stamp) -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
        msg.info.map_load_time = stamp
    height, width = values.shape
    msg.info.resolution = float(resolution_m)
    msg.info.width = int(width)
    msg.info.height = int(height)
    msg.info.origin.position.x = float(origin_x_m)
    msg.info.origin.position.y = float(origin_y_m)
    msg.info.origin.orientation.w = 1.0
    msg.data = array.array('b', np.ascontiguousarray(values, dtype=np.int8).tobytes())
    return msg


def occupancy_grid_from_grid(grid: GridMap, frame_id: str, stamp=None) -> OccupancyGrid:
    """
    Return ``grid`` as an ``OccupancyGrid``: 100 where blocked, 0 where free.

    With a cost layer, a free cell carries its cost as 0..98 (``round(98 cost)``),
    so RViz's costmap colour scheme shows it.
    """
    values = np.where(grid.blocked, np.int8(100), np.int8(0))
    if grid.cost is not None:
        scaled = np.rint(np.asarray(grid.cost, dtype=np.float64) * 98.0).astype(np.int8)
        values = np.where(grid.blocked, values, scaled)
    return _grid_message(values, grid.resolution_m, grid.origin_x_m, grid.origin_y_m,
                         frame_id, stamp)


def pheromone_grid(pheromone: ArrayLike, grid: GridMap, frame_id: str,
                   stamp=None) -> OccupancyGrid:
    """
    Return a pheromone array as an ``OccupancyGrid`` scaled 0..100.

    Parameters
    ----------
    pheromone : array_like of float, shape (h, w)
        Pheromone per cell; non-finite values count as 0.  When it is coarser
        than ``grid`` by an integer factor (a downsampled plan), the message's
        resolution is scaled by that factor.
    grid : GridMap
        The grid the plan was made on (its origin and resolution are used).
    frame_id : str
        Frame of the header.
    stamp : builtin_interfaces.msg.Time, optional
        Stamp of the header and ``map_load_time``.

    Raises
    ------
    ValueError
        If the shape is not ``grid``'s shape divided by an integer factor.

    """
    values = np.asarray(pheromone, dtype=np.float64)
    if values.ndim != 2 or values.size == 0:
        raise ValueError(f'pheromone must be a non-empty 2-D array, got shape {values.shape}')
    factors = [f for f in range(1, 65)
               if (-(-grid.height // f), -(-grid.width // f)) == values.shape]
    if not factors:
        raise ValueError(f'pheromone shape {values.shape} does not match grid {grid.shape}')
    factor = factors[0]
    values = np.where(np.isfinite(values), values, 0.0)
    values = np.maximum(values, 0.0)
    peak = float(values.max())
    scaled = np.zeros(values.shape, dtype=np.int8)
    if peak > 0.0:
        scaled = np.rint(values * (100.0 / peak)).astype(np.int8)
    return _grid_message(scaled, grid.resolution_m * factor, grid.origin_x_m, grid.origin_y_m,
                         frame_id, stamp)


def path_from_waypoints(waypoints_xy: ArrayLike, frame_id: str, stamp=None, *,
                        resolution_m: float, goal_orientation: Quaternion | None = None) -> Path:
    """
    Return a ``nav_msgs/Path`` through ``waypoints_xy`` with poses every ``resolution_m``.

    Parameters
    ----------
    waypoints_xy : array_like of float, shape (K, 2)
        World points [m], start first.  Consecutive duplicates are dropped.
    frame_id : str
        Frame of the header and of every pose.
    stamp : builtin_interfaces.msg.Time, optional
        Stamp of the header and every pose.
    resolution_m : float
        Largest spacing of consecutive poses along a segment [m], > 0.  Every
        waypoint is a pose; each segment is split into equal steps.
    goal_orientation : geometry_msgs.msg.Quaternion, optional
        Orientation of the last pose; by default it faces along the last
        segment.

    Returns
    -------
    nav_msgs.msg.Path
        Each pose but the last faces along the segment it starts.  The poses
        share one ``Header`` object, and those of a segment one orientation
        ``Quaternion``: assign new ones rather than editing them in place.

    Raises
    ------
    ValueError
        If ``resolution_m`` is not > 0 or the waypoints are not finite.

    """
    if not (math.isfinite(resolution_m) and resolution_m > 0.0):
        raise ValueError(f'resolution_m must be finite and > 0, got {resolution_m}')
    points = np.asarray(waypoints_xy, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise ValueError('waypoints must be finite')
    if len(points) > 1:
        keep = np.ones(len(points), dtype=bool)
        keep[1:] = np.any(np.diff(points, axis=0) != 0.0, axis=1)
        points = points[keep]
    path = Path()
    path.header.frame_id = frame_id
    if stamp is not None:
        path.header.stamp = stamp
    if len(points) == 0:
        return path
    # Message objects cost ~10 us each to make and hold the GIL (a 50 m path at 0.03 m
    # has 1700 poses, and the node's workers share the GIL): the poses of one segment
    # share one orientation, every pose one header; fields are set through local names.
    header = Header(frame_id=frame_id)
    if stamp is not None:
        header.stamp = stamp
    poses = []
    last_q = quaternion_from_yaw(0.0)
    for a, b in zip(points[:-1], points[1:]):
        delta = b - a
        length = float(np.hypot(delta[0], delta[1]))
        steps = max(1, math.ceil(length / resolution_m - 1e-9))
        t = np.arange(steps, dtype=np.float64) / steps
        last_q = quaternion_from_yaw(math.atan2(delta[1], delta[0]))
        for x, y in zip((a[0] + t * delta[0]).tolist(), (a[1] + t * delta[1]).tolist()):
            pose = PoseStamped()
            pose.header = header
            inner = pose.pose
            position = inner.position
            position.x = x
            position.y = y
            inner.orientation = last_q
            poses.append(pose)
    end = PoseStamped()
    end.header = header
    end.pose.position.x = float(points[-1, 0])
    end.pose.position.y = float(points[-1, 1])
    end.pose.orientation = last_q
    poses.append(end)
    if goal_orientation is not None:
        q = goal_orientation
        poses[-1].pose.orientation = Quaternion(x=float(q.x), y=float(q.y), z=float(q.z),
                                                w=float(q.w))
    path.poses = poses
    return path


def path_pose_count(waypoints_xy: ArrayLike, resolution_m: float) -> int:
    """
    Return how many poses :func:`path_from_waypoints` would give, without building them.

    Raises
    ------
    ValueError
        If ``resolution_m`` is not > 0.

    """
    if not (math.isfinite(resolution_m) and resolution_m > 0.0):
        raise ValueError(f'resolution_m must be finite and > 0, got {resolution_m}')
    points = np.asarray(waypoints_xy, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        return 0
    lengths = np.hypot(*np.diff(points, axis=0).T) if len(points) > 1 else np.zeros(0)
    lengths = lengths[lengths > 0.0]  # consecutive duplicates are dropped
    steps = np.maximum(1, np.ceil(lengths / resolution_m - 1e-9))
    return int(steps.sum()) + 1


def spacing_for_pose_cap(waypoints_xy: ArrayLike, resolution_m: float,
                         max_poses: int) -> float | None:
    """
    Return the pose spacing [m] that keeps the Path within ``max_poses`` poses.

    ``resolution_m`` itself when it fits; a wider spacing when it does not
    (the waypoints stay poses, so the segments keep their shape); None when
    even the waypoints alone are more than ``max_poses``.
    """
    points = np.asarray(waypoints_xy, dtype=np.float64).reshape(-1, 2)
    if path_pose_count(points, resolution_m) <= max_poses:
        return resolution_m
    lengths = np.hypot(*np.diff(points, axis=0).T) if len(points) > 1 else np.zeros(0)
    lengths = lengths[lengths > 0.0]
    room = max_poses - 1 - len(lengths)  # each segment adds ceil(l / r) <= l / r + 1 poses
    if room <= 0:
        return None
    spacing = max(float(lengths.sum()) / room, resolution_m)
    for _ in range(64):  # float rounding at the edge: widen a hair until it fits
        if path_pose_count(points, spacing) <= max_poses:
            break
        spacing *= 1.0 + 1e-6
    return spacing


def waypoints_of_path(path: Path) -> NDArray[np.float64]:
    """Return the ``(N, 2)`` world ``(x, y)`` [m] of a Path's poses."""
    return np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses],
                    dtype=np.float64).reshape(-1, 2)
