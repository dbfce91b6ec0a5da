"""
Helpers of the node tests: the shared subprocess/DDS helpers plus topic and parameter access.

The planner runs in a subprocess (:class:`reliability_ros.Session`: the installed
``planner_node`` console script, or ``python -m aaco_planner.ros.planner_node``
when it is missing) on its own ROS_DOMAIN_ID with LOCALHOST discovery; the
test process talks to it through its own rclpy context spun by a thread.
"""

from __future__ import annotations

import time

from reliability_ros import fresh_domain_id  # noqa: F401 - re-exported
from reliability_ros import occupancy_msg  # noqa: F401
from reliability_ros import path_is_clear_on  # noqa: F401 - approximate; see path_segments_clear
from reliability_ros import path_xy  # noqa: F401
from reliability_ros import planner_command  # noqa: F401
from reliability_ros import PlannerProcess  # noqa: F401
from reliability_ros import pose  # noqa: F401
from reliability_ros import ros_env  # noqa: F401
from reliability_ros import Session  # noqa: F401


def wait_future(future, timeout_s: float = 10.0):
    """Wait for an rclpy future spun by another thread; return its result."""
    deadline = time.monotonic() + timeout_s
    while not future.done():
        if time.monotonic() > deadline:
            raise TimeoutError(f'no answer within {timeout_s} s')
        time.sleep(0.005)
    return future.result()


class TopicSide:
    """Goal, start-pose and plan topics of the planner, on a test node."""

    def __init__(self, node) -> None:
        from geometry_msgs.msg import PoseStamped
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from nav_msgs.msg import Path
        from rclpy.qos import DurabilityPolicy
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy

        self.plans: list = []
        self.goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
        self.start_pub = node.create_publisher(PoseWithCovarianceStamped, 'initialpose', 10)
        self.plan_sub = node.create_subscription(
            Path, 'plan', self.plans.append,
            QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE))
        self._node = node

    def wait_matched(self, timeout_s: float = 10.0) -> bool:
        """Wait until the planner subscribes to goal/start and publishes plan."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if (self.goal_pub.get_subscription_count() > 0
                    and self.start_pub.get_subscription_count() > 0
                    and self.plan_sub.get_publisher_count() > 0):
                return True
            time.sleep(0.02)
        return False

    def publish_start(self, stamped) -> None:
        """Publish ``stamped`` (a PoseStamped) as a PoseWithCovarianceStamped start."""
        from geometry_msgs.msg import PoseWithCovarianceStamped

        msg = PoseWithCovarianceStamped()
        msg.header = stamped.header
        msg.pose.pose = stamped.pose
        self.start_pub.publish(msg)


def _segment_meets_box(p, q, lo, hi) -> bool:
    """Tell whether segment p-q meets the closed box [lo, hi] (Liang-Barsky clip)."""
    t0, t1 = 0.0, 1.0
    for axis in (0, 1):
        d = q[axis] - p[axis]
        if d == 0.0:
            if p[axis] < lo[axis] or p[axis] > hi[axis]:
                return False
            continue
        ta = (lo[axis] - p[axis]) / d
        tb = (hi[axis] - p[axis]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def path_segments_clear(path, inflated, slack: float = 1e-9) -> list[tuple[int, int, int]]:
    """
    Return the blocked cells met by the Path's pose-to-pose segments (empty when clear).

    An independent, continuous check: each segment between consecutive poses
    is clipped against every nearby cell of the inflated ``OccupancyGrid``,
    cells being closed squares shrunk by ``slack`` cells (so floating-point
    noise at a shared edge does not count).  Cells outside the map count as
    blocked.  Returns ``(pose_index, row, col)`` triples.
    """
    import math

    import numpy as np

    from reliability_ros import blocked_of

    blocked = blocked_of(inflated)
    height, width = blocked.shape
    res = inflated.info.resolution
    ox, oy = inflated.info.origin.position.x, inflated.info.origin.position.y
    uv = np.array([((p.pose.position.x - ox) / res, (p.pose.position.y - oy) / res)
                   for p in path.poses]).reshape(-1, 2)
    bad = []
    segments = list(zip(uv[:-1], uv[1:])) if len(uv) > 1 else [(uv[0], uv[0])]
    for index, (p, q) in enumerate(segments):
        cols = range(math.floor(min(p[0], q[0]) - slack), math.floor(max(p[0], q[0]) + slack) + 1)
        rows = range(math.floor(min(p[1], q[1]) - slack), math.floor(max(p[1], q[1]) + slack) + 1)
        for row in rows:
            for col in cols:
                inside = 0 <= row < height and 0 <= col < width
                if inside and not blocked[row, col]:
                    continue
                if _segment_meets_box(p, q, (col + slack, row + slack),
                                      (col + 1 - slack, row + 1 - slack)):
                    bad.append((index, row, col))
    return bad
