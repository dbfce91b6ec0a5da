"""
The ``aaco_planner`` node: map in, ``nav_msgs/Path`` out, tuned with ``ros2 param``.

Interface (names are the defaults of the read-only topic parameters):

* ``map`` (``nav_msgs/OccupancyGrid``, reliable, transient local, depth 1;
  volatile when ``map_subscribe_transient_local`` is false).  Each map is
  validated, converted, inflated by ``robot_radius`` once and cached; a bad map
  is refused with a logged reason and the previous one stays in use.
* ``inflated_map`` (``nav_msgs/OccupancyGrid``, transient local): the grid the
  planner plans on (100 blocked, 0 free).
* ``initialpose`` and the optional ``pose_topic``
  (``geometry_msgs/PoseWithCovarianceStamped``): the latest start pose.
* ``goal_pose`` (``geometry_msgs/PoseStamped``): plans from the latest start
  pose and publishes the result on ``plan``; a failed plan publishes an empty
  Path there (the topic is the only answer that interface has).
* ``make_plan`` (``nav_msgs/srv/GetPlan``): plans from ``start`` to ``goal``.
  A ``start`` with an empty ``frame_id`` means "from the latest start pose"
  (as move_base's make_plan did); a ``tolerance`` > 0 replaces
  ``goal_tolerance`` for that request.  A failure returns an empty plan.
  Successful plans are also published on ``plan``.
* ``plan`` (``nav_msgs/Path``, reliable, transient local, depth 1).
* ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``) after every plan:
  status, reason, planning time, length, iterations, dead ants.
* ``pheromone_map`` (``nav_msgs/OccupancyGrid``, transient local) when
  ``publish_pheromone`` is true.

There is no TF here: poses must be in the map's frame (an empty frame_id
counts as the map frame for goals), anything else is refused.  The Path's
poses lie every ``path_resolution`` metres along the smoothed segments.  It
begins at the exact requested start and ends at the exact goal when they lie
in the planned start and goal cells; that first and last piece stays inside
one free cell, so every published segment is clear on the inflated grid.
When the core moved the start (``start_escape``) or the goal
(``goal_tolerance``) to a free cell, the Path starts or ends at that cell's
centre instead.  Two different points in the same free cell give a Path
straight between them; a start equal to the goal is refused with
``start_equals_goal`` (an empty plan and that reason, as the reliability
issue asks; Nav2's planners would answer with one pose instead).

Planning runs in its own callback group on a multi-threaded executor, so maps,
poses and parameter requests are served while a plan runs; each plan uses the
map and the parameter snapshot current when it started.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import sys
import threading
import time
import traceback
from typing import Any, NamedTuple

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from aaco_planner.core.endpoints import path_with_exact_ends
from aaco_planner.core.errors import GoalOutsideMapError
from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.errors import PlanningError
from aaco_planner.core.errors import StartOutsideMapError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.inflation import inflate
from aaco_planner.core.planner import plan
from aaco_planner.core.result import PlanResult
from aaco_planner.core.result import STATUS_TIMEOUT
from aaco_planner.ros.conversions import grid_from_occupancy_grid
from aaco_planner.ros.conversions import occupancy_grid_from_grid
from aaco_planner.ros.conversions import path_from_waypoints
from aaco_planner.ros.conversions import pheromone_grid
from aaco_planner.ros.conversions import pose_xy
from aaco_planner.ros.conversions import yaw_from_quaternion
from aaco_planner.ros.parameters import declarations
from aaco_planner.ros.parameters import PARAMETER_BY_NAME
from aaco_planner.ros.parameters import PARAMETERS
from aaco_planner.ros.parameters import PlannerSettings
from aaco_planner.ros.parameters import settings_from_values
from aaco_planner.ros.parameters import validation_problems
from aaco_planner.ros.parameters import value_problem

__all__ = ['AacoPlannerNode', 'ParameterError', 'NoMapError', 'NoStartError', 'WrongFrameError',
           'InvalidRequestError', 'PlanOutcome', 'DIAGNOSTIC_NAME', 'main']

#: ``DiagnosticStatus.name`` of the per-plan diagnostics.
DIAGNOSTIC_NAME = 'aaco_planner: plan'


# Start and goal closer than this are the same point [m].
_SAME_POINT_M = 1e-6


class ParameterError(ValueError):
    """The start-up parameters break a rule (the node refuses to start)."""


class NoMapError(PlanningError):
    """No valid map has been received yet."""

    code = 'no_map'


class NoStartError(PlanningError):
    """The request needs the latest start pose and none has been received."""

    code = 'no_start'


class WrongFrameError(PlanningError):
    """A pose is not in the map's frame (there is no TF lookup)."""

    code = 'wrong_frame'


class StartEqualsGoalError(PlanningError):
    """Start and goal are the same point: there is nothing to plan."""

    code = 'start_equals_goal'


class InvalidRequestError(PlanningError):
    """A pose is not finite or the tolerance is negative."""

    code = 'invalid_request'


class PlanOutcome(NamedTuple):
    """What one planning request produced."""

    path: Path
    code: str
    reason: str
    result: PlanResult | None
    time_s: float
    length_m: float

    @property
    def ok(self) -> bool:
        """Tell whether a path was produced (``success`` or ``timeout``)."""
        return len(self.path.poses) > 0


@dataclass(frozen=True, eq=False)
class _MapState:
    """A received map, converted and inflated for one set of map settings."""

    msg: OccupancyGrid
    frame_id: str
    original: GridMap
    inflated: GridMap
    key: tuple[float, int, bool]


def _qos(depth: int, transient_local: bool) -> QoSProfile:
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                  else DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


class AacoPlannerNode(Node):
    """
    The A*-ACO global planner node (see the module docstring for its interface).

    Parameters
    ----------
    node_name : str
        Defaults to ``aaco_planner``.
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``,
        ``context``).

    Raises
    ------
    ParameterError, rclpy.exceptions.InvalidParameterValueException,
    rclpy.exceptions.InvalidParameterTypeException
        If a start-up parameter is invalid.

    """

    def __init__(self, node_name: str = 'aaco_planner', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._map_lock = threading.Lock()
        self._pose_lock = threading.Lock()
        self._map_state: _MapState | None = None
        self._start_pose: PoseStamped | None = None
        self._rebuild_timer = None
        # Set when the context shuts down: a running plan polls it and stops.
        self._stopping = threading.Event()
        self.context.on_shutdown(self._stopping.set)
        self._declaring = True
        # The validator goes in before the declarations, so bad start-up values are refused.
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._parameters_changed)
        self.declare_parameters('', declarations())
        self._declaring = False
        values = self._parameter_values()
        problems = validation_problems(values)
        if problems:
            raise ParameterError('; '.join(problems))
        self._settings: PlannerSettings = settings_from_values(values)

        self._map_group = MutuallyExclusiveCallbackGroup()
        self._pose_group = MutuallyExclusiveCallbackGroup()
        self._plan_group = MutuallyExclusiveCallbackGroup()
        topics = self._settings.values
        map_transient_local = bool(topics['map_subscribe_transient_local'])
        self._map_sub = self.create_subscription(
            OccupancyGrid, topics['map_topic'], self._on_map, _qos(1, map_transient_local),
            callback_group=self._map_group)
        self._inflated_pub = self.create_publisher(
            OccupancyGrid, topics['inflated_map_topic'], _qos(1, True))
        self._pheromone_pub = self.create_publisher(
            OccupancyGrid, topics['pheromone_topic'], _qos(1, True))
        self._plan_pub = self.create_publisher(Path, topics['plan_topic'], _qos(1, True))
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._pose_subs = []
        pose_topics = [topics['initial_pose_topic']]
        if topics['pose_topic'] and topics['pose_topic'] != topics['initial_pose_topic']:
            pose_topics.append(topics['pose_topic'])
        for topic in pose_topics:
            self._pose_subs.append(self.create_subscription(
                PoseWithCovarianceStamped, topic, self._on_start_pose, 10,
                callback_group=self._pose_group))
        self._goal_sub = self.create_subscription(
            PoseStamped, topics['goal_topic'], self._on_goal, 10,
            callback_group=self._plan_group)
        self._service = self.create_service(
            GetPlan, topics['make_plan_service'], self._on_make_plan,
            callback_group=self._plan_group)
        durability = 'transient local' if map_transient_local else 'volatile'
        self.get_logger().info(
            f'aaco_planner ready: map on {self._map_sub.topic_name} (reliable, {durability}, '
            f'depth 1), start poses on {", ".join(s.topic_name for s in self._pose_subs)}, '
            f'goals on {self._goal_sub.topic_name}, service '
            f'{self.resolve_service_name(self._service.srv_name)}, '
            f'plans on {self._plan_pub.topic_name} (transient local, depth 1); '
            f'algorithm {self._settings.config.algorithm}, '
            f'robot_radius {self._settings.robot_radius_m} m')

    # ------------------------------------------------------------------
    # Parameters

    def _parameter_values(self) -> dict[str, Any]:
        return {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}

    def _validate_parameters(self, parameters: list) -> SetParametersResult:
        # Parameters outside the table (e.g. use_sim_time) are rclpy's business.
        offered = {p.name: p.value for p in parameters if p.name in PARAMETER_BY_NAME}
        if not offered:
            return SetParametersResult(successful=True)
        if self._declaring:
            # Declaration offers one value at a time: check it alone; the cross-field rules
            # run once every value is declared (the others are not known yet).
            problems = [problem for name, value in offered.items()
                        if (problem := value_problem(name, value)) is not None]
        else:
            values = self._parameter_values()
            values.update(offered)
            problems = validation_problems(values)
        if problems:
            reason = '; '.join(problems)
            if not self._declaring:
                self.get_logger().warning(f'refused parameter change: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _parameters_changed(self, parameters: list) -> None:
        if self._declaring or not any(p.name in PARAMETER_BY_NAME for p in parameters):
            return
        old = self._settings
        self._settings = settings_from_values(self._parameter_values())
        changes = ', '.join(f'{p.name} = {p.value!r}' for p in parameters)
        self.get_logger().info(f'parameters set: {changes}; they apply to the next plan')
        if old.map_key() != self._settings.map_key() and self._map_state is not None:
            # Re-inflate in the map group, not in the parameter service's callback.
            if self._rebuild_timer is None:
                self._rebuild_timer = self.create_timer(
                    0.0, self._rebuild_map, callback_group=self._map_group)

    def _rebuild_map(self) -> None:
        timer, self._rebuild_timer = self._rebuild_timer, None
        if timer is not None:
            self.destroy_timer(timer)
        self._map_for(self._settings)

    # ------------------------------------------------------------------
    # Map and poses

    def _build_map_state(self, msg: OccupancyGrid, settings: PlannerSettings) -> _MapState:
        original = grid_from_occupancy_grid(
            msg, occupied_threshold=settings.occupied_threshold,
            allow_unknown=settings.allow_unknown, max_cells=settings.max_map_cells)
        inflated = inflate(original, settings.robot_radius_m)
        return _MapState(msg=msg, frame_id=msg.header.frame_id, original=original,
                         inflated=inflated, key=settings.map_key())

    def _publish_inflated(self, state: _MapState, elapsed_s: float, what: str) -> None:
        grid = state.inflated
        self.get_logger().info(
            f'{what} map {grid.width} x {grid.height} cells at {grid.resolution_m:.4g} m/cell '
            f'in frame {state.frame_id!r}: {100.0 * state.original.blocked.mean():.1f} % '
            f'blocked, {100.0 * grid.blocked.mean():.1f} % after inflation by '
            f'{state.key[0]:g} m ({elapsed_s:.2f} s)')
        self._inflated_pub.publish(
            occupancy_grid_from_grid(grid, state.frame_id, self.get_clock().now().to_msg()))

    def _on_map(self, msg: OccupancyGrid) -> None:
        settings = self._settings
        started = time.perf_counter()
        try:
            state = self._build_map_state(msg, settings)
        except (InvalidMapError, ValueError) as exc:
            kept = ('keeping the previous map' if self._map_state is not None
                    else 'no map in use yet')
            self.get_logger().warning(f'refused map on {self._map_sub.topic_name}: {exc}; '
                                      f'{kept}')
            return
        except Exception as exc:  # noqa: B902 - never let a callback kill the node
            self.get_logger().error(f'error while converting a map: {exc!r}\n'
                                    f'{traceback.format_exc()}')
            return
        with self._map_lock:
            self._map_state = state
        self._publish_inflated(state, time.perf_counter() - started, 'received')

    def _map_for(self, settings: PlannerSettings) -> _MapState | None:
        with self._map_lock:
            state = self._map_state
            if state is None or state.key == settings.map_key():
                return state
            started = time.perf_counter()
            try:
                state = self._build_map_state(state.msg, settings)
            except (InvalidMapError, ValueError) as exc:
                self.get_logger().warning(f'cannot rebuild the map with the new settings: '
                                          f'{exc}; keeping the previous grid')
                return state
            self._map_state = state
        self._publish_inflated(state, time.perf_counter() - started, 're-inflated')
        return state

    def _on_start_pose(self, msg: PoseWithCovarianceStamped) -> None:
        pose = PoseStamped(header=msg.header, pose=msg.pose.pose)
        with self._pose_lock:
            self._start_pose = pose
        p = msg.pose.pose.position
        self.get_logger().info(f'start pose ({p.x:.3f}, {p.y:.3f}) m in frame '
                               f'{msg.header.frame_id!r}', throttle_duration_sec=1.0)

    # ------------------------------------------------------------------
    # Planning

    def _on_goal(self, msg: PoseStamped) -> None:
        outcome = self._plan(msg, None, 0.0, 'goal_pose')
        self._plan_pub.publish(outcome.path)

    def _on_make_plan(self, request: GetPlan.Request, response: GetPlan.Response):
        outcome = self._plan(request.goal, request.start, float(request.tolerance), 'make_plan')
        response.plan = outcome.path
        if outcome.ok:
            self._plan_pub.publish(outcome.path)
        return response

    def _pose_in_frame(self, pose: PoseStamped, frame_id: str, what: str) -> tuple[float, float]:
        frame = pose.header.frame_id
        if frame and frame != frame_id:
            raise WrongFrameError(f'{what} is in frame {frame!r}, the map is in {frame_id!r} '
                                  '(no TF transform is done)')
        try:
            return pose_xy(pose.pose, what=what)
        except ValueError as exc:
            raise InvalidRequestError(str(exc)) from None

    def _plan(self, goal: PoseStamped, start: PoseStamped | None, tolerance_m: float,
              source: str) -> PlanOutcome:
        started = time.perf_counter()
        settings = self._settings
        state = None
        try:
            state = self._map_for(settings)
            outcome = self._plan_or_raise(state, settings, goal, start, tolerance_m, started)
        except (PlanningError, ValueError) as exc:
            code = getattr(exc, 'code', 'invalid_request')
            outcome = self._failure(state, code, str(exc), started)
        except Exception as exc:  # noqa: B902 - last resort: log it, answer, keep running
            self.get_logger().error(f'internal error while planning: {exc!r}\n'
                                    f'{traceback.format_exc()}')
            outcome = self._failure(state, 'internal_error', repr(exc), started)
        self._report(outcome, settings, source)
        return outcome

    def _failure(self, state: _MapState | None, code: str, reason: str,
                 started: float) -> PlanOutcome:
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        if state is not None:
            path.header.frame_id = state.frame_id
        return PlanOutcome(path, code, reason, None, time.perf_counter() - started, 0.0)

    def _plan_or_raise(self, state: _MapState | None, settings: PlannerSettings,
                       goal: PoseStamped, start: PoseStamped | None, tolerance_m: float,
                       started: float) -> PlanOutcome:
        if state is None:
            raise NoMapError(f'no map received yet on {self._map_sub.topic_name}')
        frame = state.frame_id
        goal_xy = self._pose_in_frame(goal, frame, 'goal')
        if start is None or not start.header.frame_id:
            with self._pose_lock:
                start = self._start_pose
            if start is None:
                topics = ', '.join(s.topic_name for s in self._pose_subs)
                raise NoStartError(f'no start pose: none given and none received on {topics}')
        start_xy = self._pose_in_frame(start, frame, 'start')
        if not math.isfinite(tolerance_m) or tolerance_m < 0.0:
            raise InvalidRequestError(f'tolerance must be finite and >= 0, got {tolerance_m}')
        _check_orientation(start, 'start')
        goal_orientation = goal.pose.orientation if _check_orientation(goal, 'goal') else None
        config = settings.config
        if tolerance_m > 0.0:
            config = config.replace(goal_tolerance_m=tolerance_m)
        grid = state.inflated
        start_cell = grid.world_to_cell(*start_xy)
        goal_cell = grid.world_to_cell(*goal_xy)
        x_max = grid.origin_x_m + grid.width * grid.resolution_m
        y_max = grid.origin_y_m + grid.height * grid.resolution_m
        bounds = (f'x {grid.origin_x_m:.3f}..{x_max:.3f} m, '
                  f'y {grid.origin_y_m:.3f}..{y_max:.3f} m')
        if not grid.contains(*start_cell):
            raise StartOutsideMapError(
                f'start ({start_xy[0]:.3f}, {start_xy[1]:.3f}) m is outside the map ({bounds})')
        if not grid.contains(*goal_cell):
            raise GoalOutsideMapError(
                f'goal ({goal_xy[0]:.3f}, {goal_xy[1]:.3f}) m is outside the map ({bounds})')
        result = None
        if math.dist(start_xy, goal_xy) <= _SAME_POINT_M:
            raise StartEqualsGoalError(
                f'start and goal are the same point ({goal_xy[0]:.3f}, {goal_xy[1]:.3f}) m: '
                f'nothing to plan')
        if start_cell == goal_cell and grid.is_free(*start_cell):
            points = np.array([start_xy, goal_xy])
            code, reason = 'success', 'start and goal lie in the same free cell'
        else:
            result = plan(grid, start_cell, goal_cell, config,
                          should_stop=self._stopping.is_set)
            points = path_with_exact_ends(grid, result.waypoints_world, start_xy, goal_xy)
            code, reason = result.status, result.reason
        resolution = settings.path_resolution_m or grid.resolution_m
        path = path_from_waypoints(points, frame, self.get_clock().now().to_msg(),
                                   resolution_m=resolution, goal_orientation=goal_orientation)
        xy = np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses])
        length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
        if result is not None and settings.publish_pheromone and result.pheromone is not None:
            try:
                self._pheromone_pub.publish(pheromone_grid(result.pheromone, grid, frame,
                                                           path.header.stamp))
            except ValueError as exc:
                self.get_logger().warning(f'cannot publish the pheromone: {exc}')
        return PlanOutcome(path, code, reason, result, time.perf_counter() - started, length)

    def request_stop(self) -> None:
        """Make a running plan stop soon (it ends with a 'cancelled' failure)."""
        self._stopping.set()

    def _report(self, outcome: PlanOutcome, settings: PlannerSettings, source: str) -> None:
        if self._stopping.is_set():
            return  # shutting down: the publishers may already be gone
        result = outcome.result
        iterations = result.iterations if result is not None else 0
        dead_ants = result.dead_ants if result is not None else 0
        summary = (f'{len(outcome.path.poses)} poses, {outcome.length_m:.2f} m, '
                   f'{outcome.time_s:.3f} s, {iterations} iterations, {dead_ants} dead ants')
        if outcome.ok and outcome.code != STATUS_TIMEOUT:
            self.get_logger().info(f'{source}: plan found: {summary} ({outcome.reason})')
            level = DiagnosticStatus.OK
        elif outcome.ok:
            self.get_logger().warning(f'{source}: planning time ran out, returning the best '
                                      f'path so far: {summary} ({outcome.reason})')
            level = DiagnosticStatus.WARN
        else:
            self.get_logger().warning(f'{source}: no plan ({outcome.code}): {outcome.reason}')
            level = DiagnosticStatus.ERROR
        values = {
            'status': outcome.code,
            'reason': outcome.reason,
            'request': source,
            'algorithm': settings.config.algorithm,
            'planning_time_s': f'{outcome.time_s:.6f}',
            **{name: f'{getattr(result, name):.6f}' if result is not None else '0'
               for name in ('time_astar_s', 'time_colony_s', 'time_smoothing_s')},
            'length_m': f'{outcome.length_m:.6f}',
            'poses': str(len(outcome.path.poses)),
            'iterations': str(iterations),
            'iterations_run': str(result.iterations_run if result is not None else 0),
            'dead_ants': str(dead_ants),
            'source': result.source if result is not None else '',
        }
        status = DiagnosticStatus(level=level, name=DIAGNOSTIC_NAME, message=outcome.reason,
                                  hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def _check_orientation(pose: PoseStamped, what: str) -> bool:
    """
    Refuse a pose whose orientation is not a normalised rotation about z.

    An all-zero quaternion (an unset orientation) is accepted and reported as
    False: the Path then ends facing along its last segment.
    """
    q = pose.pose.orientation
    if q.x == 0.0 and q.y == 0.0 and q.z == 0.0 and q.w == 0.0:
        return False
    try:
        yaw_from_quaternion(q, what=f'{what} orientation')
    except ValueError as exc:
        raise InvalidRequestError(str(exc)) from None
    return True


def _startup_message(exc: Exception) -> str:
    text = str(exc)
    if isinstance(exc, InvalidParameterTypeException) and "of type 'INTEGER'" in text \
            and "expecting type 'DOUBLE'" in text:
        text += ' (write a double with a decimal point, e.g. 5.0 instead of 5)'
    return text


def main(args: list[str] | None = None) -> int:
    """
    Run the node until SIGINT or SIGTERM; return the exit code.

    0 after a clean shutdown, 1 when the start-up parameters are invalid.
    """
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: B902 - e.g. a missing --params-file
        sys.stderr.write(f'aaco_planner: cannot initialise ROS: {exc}\n')
        return 1
    node = None
    executor = None
    code = 0
    try:
        node = AacoPlannerNode()
        if not rclpy.ok():
            return 0  # SIGINT/SIGTERM arrived while the node was starting
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
        # The context was shut down under us (a signal during start-up): a clean stop.
    except (ParameterError, InvalidParameterValueException,
            InvalidParameterTypeException) as exc:
        rclpy.logging.get_logger('aaco_planner').error(
            f'refusing to start, invalid parameter: {_startup_message(exc)}')
        code = 1
    finally:
        if node is not None:
            node.request_stop()  # a running plan stops instead of delaying the exit
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
