"""
Ask the running planner for a path and print a summary.

Usage::

    send_goal X Y [YAW] [--start X Y [YAW]] [--frame map] [--tolerance M]
              [--service make_plan] [--publish [--topic goal_pose] [--plan-topic plan]]

By default it calls the ``make_plan`` service (``nav_msgs/srv/GetPlan``).
Without ``--start`` the request's start has an empty frame_id, which the
planner reads as "from the latest pose on initialpose".  With ``--publish`` it
publishes the goal on ``goal_pose`` instead (and the start on
``initialpose`` when ``--start`` is given) and waits for the Path on
``plan``.  The planning time, iterations and the reason of a failure are
read from the planner's ``/diagnostics``.

Exit codes: 0 a path was found, 1 no path (or no answer in time), 2 no
planner service or subscriber appeared in time.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from aaco_planner.ros.conversions import quaternion_from_yaw

__all__ = ['main', 'summarise']

#: ``DiagnosticStatus.name`` the planner uses (see planner_node.DIAGNOSTIC_NAME).
_DIAGNOSTIC_NAME = 'aaco_planner: plan'

EXIT_OK = 0
EXIT_NO_PATH = 1
EXIT_NO_PLANNER = 2


def _pose(frame: str, x: float, y: float, yaw: float | None) -> PoseStamped:
    pose = PoseStamped()
    pose.header.frame_id = frame
    pose.pose.position.x = float(x)
    pose.pose.position.y = float(y)
    pose.pose.orientation = quaternion_from_yaw(0.0 if yaw is None else yaw)
    return pose


def _path_length_m(path: Path) -> float:
    points = [(p.pose.position.x, p.pose.position.y) for p in path.poses]
    return sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))


def summarise(path: Path, diagnostics: dict[str, str] | None) -> str:
    """Return a one-line summary of a plan and, when known, its diagnostics."""
    diagnostics = diagnostics or {}
    if path.poses:
        text = (f'plan: {diagnostics.get("status", "success")}, {len(path.poses)} poses, '
                f'{_path_length_m(path):.2f} m')
        if 'planning_time_s' in diagnostics:
            text += f', planning time {float(diagnostics["planning_time_s"]):.3f} s'
        if 'iterations' in diagnostics:
            text += (f', best found at iteration {diagnostics["iterations"]} of '
                     f'{diagnostics.get("iterations_run", "?")}, '
                     f'{diagnostics.get("dead_ants", "?")} dead ants')
        first, last = path.poses[0].pose.position, path.poses[-1].pose.position
        text += f'; from ({first.x:.3f}, {first.y:.3f}) to ({last.x:.3f}, {last.y:.3f}) m'
        return text
    code = diagnostics.get('status', 'unknown')
    reason = diagnostics.get('reason', 'the planner returned an empty path')
    return f'no plan ({code}): {reason}'


class _Client(Node):

    def __init__(self) -> None:
        super().__init__('send_goal')
        self.diagnostics: dict[str, str] | None = None
        self.diagnostics_count = 0
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            # A namespaced planner (/robot1) names it 'robot1/aaco_planner: plan'.
            if status.name == _DIAGNOSTIC_NAME or status.name.endswith('/' + _DIAGNOSTIC_NAME):
                self.diagnostics = {kv.key: kv.value for kv in status.values}
                self.diagnostics_count += 1

    def spin_until(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            rclpy.spin_once(self, timeout_sec=min(remaining, 0.1))
        return True


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='send_goal', description='Request a plan from aaco_planner and print a summary.')
    parser.add_argument('x', type=float, help='goal x [m]')
    parser.add_argument('y', type=float, help='goal y [m]')
    parser.add_argument('yaw', type=float, nargs='?', default=None, help='goal yaw [rad]')
    parser.add_argument('--start', type=float, nargs='+', metavar='V',
                        help='start X Y [YAW]; default: the latest pose the planner received')
    parser.add_argument('--frame', default='map', help='frame of the poses (default: map)')
    parser.add_argument('--tolerance', type=float, default=0.0,
                        help='GetPlan tolerance [m]; 0 uses the goal_tolerance parameter')
    parser.add_argument('--service', default='make_plan', help='GetPlan service name')
    parser.add_argument('--publish', action='store_true',
                        help='publish on the goal topic and wait for plan, not the service')
    parser.add_argument('--topic', default='goal_pose', help='goal topic for --publish')
    parser.add_argument('--plan-topic', default='plan', help='Path topic for --publish')
    parser.add_argument('--initial-pose-topic', default='initialpose',
                        help='start pose topic for --publish --start')
    parser.add_argument('--wait', type=float, default=10.0, metavar='S',
                        help='seconds to wait for the planner to appear (default 10)')
    parser.add_argument('--timeout', type=float, default=60.0, metavar='S',
                        help='seconds to wait for the plan (default 60)')
    return parser


def _call_service(node: _Client, options, start: PoseStamped, goal: PoseStamped) -> Path | None:
    client = node.create_client(GetPlan, options.service)
    if not client.wait_for_service(timeout_sec=options.wait):
        return None
    request = GetPlan.Request(start=start, goal=goal, tolerance=float(options.tolerance))
    future = client.call_async(request)
    if not node.spin_until(future.done, options.timeout):
        raise TimeoutError(f'no answer from {options.service} within {options.timeout:g} s')
    return future.result().plan


def _publish_goal(node: _Client, options, start: PoseStamped | None,
                  goal: PoseStamped) -> Path | None:
    plans: list[Path] = []
    node.create_subscription(Path, options.plan_topic, plans.append,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.VOLATILE))
    goal_pub = node.create_publisher(PoseStamped, options.topic, 10)
    pose_pub = node.create_publisher(PoseWithCovarianceStamped, options.initial_pose_topic, 10)
    needed = [goal_pub] + ([pose_pub] if start is not None else [])
    if not node.spin_until(lambda: all(p.get_subscription_count() > 0 for p in needed)
                           and node.count_publishers(options.plan_topic) > 0, options.wait):
        return None
    if start is not None:
        msg = PoseWithCovarianceStamped()
        msg.header = start.header
        msg.pose.pose = start.pose
        pose_pub.publish(msg)
        node.spin_until(lambda: False, 0.3)  # let the start pose land before the goal
    goal_pub.publish(goal)
    if not node.spin_until(lambda: bool(plans), options.timeout):
        raise TimeoutError(f'no Path on {options.plan_topic} within {options.timeout:g} s')
    return plans[0]


def main(args: list[str] | None = None) -> int:
    """Send one request, print the summary and return the exit code."""
    raw = list(sys.argv) if args is None else ['send_goal', *args]
    parser = _parser()
    options = parser.parse_args(remove_ros_args(raw)[1:])
    if options.start is not None and len(options.start) not in (2, 3):
        parser.error('--start takes X Y [YAW]')
    goal = _pose(options.frame, options.x, options.y, options.yaw)
    start = None
    if options.start is not None:
        start = _pose(options.frame, *options.start[:2],
                      options.start[2] if len(options.start) == 3 else None)
    rclpy.init(args=raw)
    node = None
    try:
        node = _Client()
        stamp = node.get_clock().now().to_msg()
        goal.header.stamp = stamp
        if start is not None:
            start.header.stamp = stamp
        try:
            if options.publish:
                path = _publish_goal(node, options, start, goal)
                missing = f'no subscriber on {options.topic} / publisher on {options.plan_topic}'
            else:
                request_start = start if start is not None else PoseStamped()
                path = _call_service(node, options, request_start, goal)
                missing = f'no {options.service} service'
        except TimeoutError as exc:
            print(f'send_goal: {exc}')
            return EXIT_NO_PATH
        if path is None:
            print(f'send_goal: {missing} within {options.wait:g} s; is planner_node running '
                  'with the same ROS_DOMAIN_ID?')
            return EXIT_NO_PLANNER
        node.spin_until(lambda: node.diagnostics_count > 0, 1.0)
        print(summarise(path, node.diagnostics))
        return EXIT_OK if path.poses else EXIT_NO_PATH
    except (KeyboardInterrupt, ExternalShutdownException):
        return EXIT_NO_PATH
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
