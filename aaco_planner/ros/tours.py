"""
The node's tours: a ``PoseArray`` of stops in, one Path through them in the best order out.

:class:`TourPart` is a base of :class:`~aaco_planner.ros.planner_node.AacoPlannerNode`,
listed before :class:`~aaco_planner.ros.requests.PlanningPart`.  It creates
the tour interfaces (:meth:`TourPart._create_tour_interfaces`): the stops on
``tour_topic`` (``geometry_msgs/PoseArray`` in the map frame, planned from
the latest start pose like ``goal_pose``) and the stops in visiting order on
``tour_order_topic`` (``PoseArray``, transient local, depth 1); the Path goes
to ``plan``.

A tour goes through the scheduler as a ``goal_pose`` does (its source is
:data:`~aaco_planner.server.scheduler.GOAL_POSE`): the newest of the goals
and tours, which share the ``plan`` topic, supersedes the older ones.  Its
planning reuses :meth:`PlanningPart._plan` (the snapshot, the map, the error
codes) through :meth:`TourPart._plan_or_raise`, and calls the core's
:func:`aaco_planner.core.request.plan_tour_request` with the node's limits:
``max_tour_stops``, ``max_planning_memory_mb``, ``max_planning_time`` (the
whole tour), ``tour_exact_limit``; every bad stop is named in the reason.
``/diagnostics`` reports it like a plan (``request`` is ``tour``), plus
``order``, ``order_exact``, ``order_method``, ``stops`` and the time of each
stage.
"""

from __future__ import annotations

from dataclasses import dataclass
import time
from typing import NamedTuple

from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from aaco_planner.core.errors import InvalidRequestError
from aaco_planner.core.errors import PathTooLongError
from aaco_planner.core.request import plan_tour_request
from aaco_planner.core.result import STATUS_TIMEOUT
from aaco_planner.core.settings import PlannerSettings
from aaco_planner.ros.conversions import path_from_waypoints
from aaco_planner.ros.conversions import pose_xy
from aaco_planner.ros.conversions import spacing_for_pose_cap
from aaco_planner.ros.diagnostics import diagnostic_array
from aaco_planner.ros.diagnostics import plan_level
from aaco_planner.ros.diagnostics import plan_summary
from aaco_planner.ros.diagnostics import plan_values
from aaco_planner.ros.interface import diagnostic_name
from aaco_planner.ros.interface import GOAL_DEPTH
from aaco_planner.ros.interface import NoMapError
from aaco_planner.ros.interface import NoStartError
from aaco_planner.ros.interface import WrongFrameError
from aaco_planner.server.scheduler import GOAL_POSE
from aaco_planner.server.scheduler import Request

__all__ = ['TOUR', 'TourOutcome', 'TourPart', 'TourRequest']

#: The name of a tour in logs and in the ``request`` key of ``/diagnostics``.
TOUR = 'tour'


@dataclass(eq=False)
class TourRequest(Request):
    """A tour from the stops topic: its stops, on its way through the queue."""

    stops: PoseArray | None = None


class TourOutcome(NamedTuple):
    """What one tour request produced (the fields of a plan's outcome, then the tour's)."""

    path: Path
    code: str
    reason: str
    result: None
    time_s: float
    length_m: float
    #: The stops in visiting order (empty on failure).
    order_poses: PoseArray
    #: Indices of the received stops in visiting order.
    order: tuple[int, ...] = ()
    order_exact: bool = False
    order_method: str = ''
    time_fields_s: float = 0.0
    time_order_s: float = 0.0
    time_legs_s: float = 0.0
    #: The map settings of the grid the tour was planned on (``MapState.key``; None without).
    map_key: tuple | None = None

    @property
    def ok(self) -> bool:
        """Tell whether a path was produced (``success`` or ``timeout``)."""
        return len(self.path.poses) > 0


def _transient_local(depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class TourPart:
    """
    The tour interfaces and the tour requests of the node (a base of the node class).

    It reads the node's ``_settings``, ``_scheduler``, ``_pose_lock``,
    ``_start_pose``, ``_pose_subs``, ``_map_sub``, ``_plan_pub``,
    ``_diagnostics_pub``, ``_quiet`` and ``_failure``.
    """

    def _create_tour_interfaces(self) -> None:
        """Subscribe to the stops and create the visiting-order publisher."""
        topics = self._settings.values
        self._tour_sub = self.create_subscription(
            PoseArray, topics['tour_topic'], self._on_tour,
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=GOAL_DEPTH,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE),
            callback_group=MutuallyExclusiveCallbackGroup())
        self._tour_order_pub = self.create_publisher(PoseArray, topics['tour_order_topic'],
                                                     _transient_local(1))
        self.get_logger().info(
            f'tours: stops on {self._tour_sub.topic_name} (PoseArray, up to '
            f'{topics["max_tour_stops"]}), the order on {self._tour_order_pub.topic_name} '
            f'(transient local, depth 1), the Path on the plan topic')

    def _on_tour(self, msg: PoseArray) -> None:
        self._scheduler.submit(TourRequest(GOAL_POSE, stops=msg))

    def _plan_or_raise(self, state, settings: PlannerSettings, request: Request,
                       should_stop):
        if not isinstance(request, TourRequest):
            return super()._plan_or_raise(state, settings, request, should_stop)
        return self._tour_or_raise(state, settings, request, should_stop)

    def _tour_or_raise(self, state, settings: PlannerSettings, request: TourRequest,
                       should_stop) -> TourOutcome:
        started = request.started
        stops = request.stops
        if state is None:
            raise NoMapError(f'no map received yet on {self._map_sub.topic_name}')
        frame = state.frame_id
        if stops.header.frame_id and stops.header.frame_id != frame:
            raise WrongFrameError(f'the stops are in frame {stops.header.frame_id!r}, the map '
                                  f'is in {frame!r} (no TF transform is done)')
        stops_xy = []
        for k, stop in enumerate(stops.poses):
            try:
                stops_xy.append(pose_xy(stop, what=f'stop {k}'))
            except ValueError as exc:
                raise InvalidRequestError(str(exc)) from None
        with self._pose_lock:
            start = self._start_pose
        if start is None:
            topics = ', '.join(s.topic_name for s in self._pose_subs)
            raise NoStartError(f'no start pose: none received on {topics}')
        start_frame = start.header.frame_id
        if start_frame and start_frame != frame:
            raise WrongFrameError(f'start is in frame {start_frame!r}, the map is in '
                                  f'{frame!r} (no TF transform is done)')
        try:
            start_xy = pose_xy(start.pose, what='start')
        except ValueError as exc:
            raise InvalidRequestError(str(exc)) from None
        # The core's tour request path (aaco_plan --stop answers through it too).
        answer = plan_tour_request(state.prepared, start_xy, stops_xy, settings.config,
                                   max_stops=settings.max_tour_stops,
                                   max_planning_memory_mb=settings.max_planning_memory_mb,
                                   should_stop=should_stop, budget_s=self._current_budget_s)
        points, reason = answer.points_xy, answer.reason
        resolution = settings.path_resolution_m or state.inflated.resolution_m
        spacing = spacing_for_pose_cap(points, resolution, settings.max_path_poses)
        if spacing is None:
            raise PathTooLongError(f'the tour has {len(points)} waypoints, more than '
                                   f'max_path_poses = {settings.max_path_poses}',
                                   waypoints=len(points), max_poses=settings.max_path_poses)
        if spacing != resolution:
            reason = (f'{reason} (poses every {spacing:.4g} m instead of {resolution:.4g} m to '
                      f'stay within max_path_poses = {settings.max_path_poses})')
        stamp = self.get_clock().now().to_msg()
        path = path_from_waypoints(points, frame, stamp, resolution_m=spacing)
        order_poses = PoseArray()
        order_poses.header.frame_id = frame
        order_poses.header.stamp = stamp
        order_poses.poses = [stops.poses[k] for k in answer.order]
        tour = answer.tour
        return TourOutcome(path, answer.code, reason, None, time.perf_counter() - started,
                           answer.length_m, order_poses, tuple(answer.order),
                           tour.order_exact, tour.order_method, tour.time_fields_s,
                           tour.time_order_s, tour.time_legs_s, map_key=state.key)

    def _answer_tour(self, request: TourRequest, outcome, wait_s: float) -> None:
        """Report a tour's outcome, publish its Path and its stops in visiting order."""
        if not isinstance(outcome, TourOutcome):  # a refusal or failure: a plan's outcome
            order_poses = PoseArray()
            order_poses.header = outcome.path.header
            outcome = TourOutcome(*outcome[:6], order_poses=order_poses,
                                  map_key=outcome.map_key)
        settings = request.snapshot or self._settings
        self._report_tour(outcome, settings, len(request.stops.poses), wait_s)
        if outcome.code != 'superseded':  # the newer goal's or tour's plan answers instead
            self._plan_pub.publish(outcome.path)
            self._tour_order_pub.publish(outcome.order_poses)

    def _report_tour(self, outcome: TourOutcome, settings: PlannerSettings, stops: int,
                     wait_s: float) -> None:
        summary = plan_summary(len(outcome.path.poses), outcome.length_m, outcome.time_s, None)
        order = ' '.join(str(k) for k in outcome.order)
        if outcome.ok:
            summary = (f'{summary}; {stops} stops, order {order} '
                       f'({"exact" if outcome.order_exact else outcome.order_method})')
        if outcome.ok and outcome.code != STATUS_TIMEOUT:
            self.get_logger().info(f'{TOUR}: tour found: {summary} ({outcome.reason})')
        elif outcome.ok:
            self.get_logger().warning(f'{TOUR}: the time budget cut the tour: {summary} '
                                      f'({outcome.reason})')
        else:
            self.get_logger().warning(f'{TOUR}: no tour ({outcome.code}): {outcome.reason}')
        self._last_summary = f'{TOUR} {outcome.code}: {summary}'
        values = plan_values(code=outcome.code, reason=outcome.reason, source=TOUR,
                             algorithm=settings.config.algorithm, time_s=outcome.time_s,
                             wait_s=wait_s, length_m=outcome.length_m,
                             poses=len(outcome.path.poses), result=None,
                             map_key=outcome.map_key)
        values.update({
            'stops': str(stops),
            'order': order,
            'order_exact': str(bool(outcome.order_exact)).lower(),
            'order_method': outcome.order_method,
            'time_fields_s': f'{outcome.time_fields_s:.6f}',
            'time_order_s': f'{outcome.time_order_s:.6f}',
            'time_legs_s': f'{outcome.time_legs_s:.6f}',
        })
        self._diagnostics_pub.publish(diagnostic_array(
            diagnostic_name(self.get_fully_qualified_name(), 'plan'),
            plan_level(outcome.code, outcome.ok), outcome.reason,
            self.get_fully_qualified_name(), values, self.get_clock().now().to_msg()))
