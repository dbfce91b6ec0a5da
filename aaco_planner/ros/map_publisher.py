"""
Publish a map_server map (YAML + PGM or PNG) on ``map``, so the planner runs without Nav2.

Usage::

    map_publisher [MAP.yaml] [--frame map] [--topic map] [--period S]

The map goes out once on a reliable, transient-local, depth-1 topic (like
Nav2's map_server), so late subscribers get it too; with ``--period S`` > 0 it
is published again every S seconds with a fresh stamp.  The default map is
the bundled Nav2 warehouse map.  Runs until SIGINT or SIGTERM (exit 0);
exit 1 when the map cannot be loaded.
"""

from __future__ import annotations

import argparse
import array
import sys

from nav_msgs.msg import OccupancyGrid
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from aaco_planner.core.errors import PlanningError
from aaco_planner.mapfiles import bundled_map_path
from aaco_planner.mapfiles import load_map_server_yaml
from aaco_planner.mapfiles import MapServerMap
from aaco_planner.ros.conversions import quaternion_from_yaw

__all__ = ['occupancy_grid_from_map', 'MapPublisher', 'main']


def occupancy_grid_from_map(loaded: MapServerMap, frame_id: str) -> OccupancyGrid:
    """Return a loaded map_server map as the ``OccupancyGrid`` map_server would publish."""
    msg = OccupancyGrid()
    msg.header.frame_id = frame_id
    msg.info.resolution = float(loaded.resolution_m)
    msg.info.width = loaded.width
    msg.info.height = loaded.height
    msg.info.origin.position.x = float(loaded.origin_x_m)
    msg.info.origin.position.y = float(loaded.origin_y_m)
    msg.info.origin.orientation = quaternion_from_yaw(loaded.origin_yaw_rad)
    msg.data = array.array('b', np.ascontiguousarray(loaded.data, dtype=np.int8).tobytes())
    return msg


class MapPublisher(Node):
    """Latch one OccupancyGrid on a transient-local topic, optionally re-publishing it."""

    def __init__(self, msg: OccupancyGrid, *, topic: str = 'map', period_s: float = 0.0,
                 **kwargs) -> None:
        super().__init__('map_publisher', **kwargs)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._msg = msg
        self._publisher = self.create_publisher(OccupancyGrid, topic, qos)
        self._timer = None
        if period_s > 0.0:
            self._timer = self.create_timer(period_s, self.publish_map)
        self.publish_map()
        info = msg.info
        again = f', again every {period_s:g} s' if period_s > 0.0 else ''
        self.get_logger().info(
            f'published map {info.width} x {info.height} cells at {info.resolution:.4g} m/cell, '
            f'frame {msg.header.frame_id!r}, on {self._publisher.topic_name} '
            f'(reliable, transient local, depth 1){again}')

    def publish_map(self) -> None:
        """Publish the map with the current time as stamp."""
        now = self.get_clock().now().to_msg()
        self._msg.header.stamp = now
        self._msg.info.map_load_time = now
        self._publisher.publish(self._msg)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='map_publisher',
        description='Publish a map_server YAML map (PGM or PNG image) on a transient-local topic.')
    parser.add_argument('map', nargs='?', default=None,
                        help='map_server YAML file (default: the bundled Nav2 warehouse map)')
    parser.add_argument('--frame', default='map', help='frame_id of the map (default: map)')
    parser.add_argument('--topic', default='map', help='topic name (default: map)')
    parser.add_argument('--period', type=float, default=0.0, metavar='S',
                        help='re-publish every S seconds; 0 publishes once (default)')
    return parser


def main(args: list[str] | None = None) -> int:
    """Load the map, publish it and spin until SIGINT/SIGTERM; return the exit code."""
    raw = list(sys.argv) if args is None else ['map_publisher', *args]
    options = _parser().parse_args(remove_ros_args(raw)[1:])
    if options.period < 0 or options.period != options.period:
        sys.stderr.write(f'map_publisher: --period must be >= 0, got {options.period}\n')
        return 2
    try:
        path = options.map if options.map is not None else bundled_map_path('warehouse')
        loaded = load_map_server_yaml(path)
    except (OSError, PlanningError, ValueError) as exc:
        sys.stderr.write(f'map_publisher: cannot load map: {exc}\n')
        return 1
    msg = occupancy_grid_from_map(loaded, options.frame)
    rclpy.init(args=raw)
    node = None
    try:
        node = MapPublisher(msg, topic=options.topic, period_s=options.period)
        node.get_logger().info(f'map file: {path}')
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
