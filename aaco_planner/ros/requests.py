"""
The node's planning part: a received map made ready, one request checked and planned.

:class:`PlanningPart` is a base of :class:`~aaco_planner.ros.node.AacoPlannerNode`
(it uses the node's map subscription, start pose, publishers, clock and
logger); it holds the two steps the core's request path replaces: preparing a
map (:meth:`PlanningPart._build_map_state`) and planning one request on it
(:meth:`PlanningPart._plan_or_raise`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time
import traceback
from typing import NamedTuple

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.errors import InvalidRequestError
from aaco_planner.core.errors import PathTooLongError
from aaco_planner.core.errors import PlanningCancelledError
from aaco_planner.core.errors import PlanningError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.request import check_map_size
from aaco_planner.core.request import plan_request
from aaco_planner.core.request import prepare_map
from aaco_planner.core.request import PreparedMap
from aaco_planner.core.result import PlanResult
from aaco_planner.ros.conversions import grid_from_occupancy_grid
from aaco_planner.ros.conversions import occupancy_grid_from_grid
from aaco_planner.ros.conversions import path_from_waypoints
from aaco_planner.ros.conversions import pheromone_grid
from aaco_planner.ros.conversions import pose_xy
from aaco_planner.ros.conversions import spacing_for_pose_cap
from aaco_planner.ros.conversions import yaw_from_quaternion
from aaco_planner.ros.interface import NoMapError
from aaco_planner.ros.interface import NoStartError
from aaco_planner.ros.interface import WrongFrameError
from aaco_planner.core.parameters import PARAMETER_BY_NAME
from aaco_planner.core.settings import PlannerSettings
from aaco_planner.server.scheduler import Request

__all__ = ['PlanOutcome', 'PlanRequest', 'PlanningPart', 'MapState']


class PlanOutcome(NamedTuple):
    """What one planning request produced."""

    path: Path
    code: str
    reason: str
    result: PlanResult | None
    time_s: float
    length_m: float
    #: The map settings of the grid the path was planned on (``MapState.key``; None without).
    map_key: tuple | None = None

    @property
    def ok(self) -> bool:
        """Tell whether a path was produced (``success`` or ``timeout``)."""
        return len(self.path.poses) > 0


@dataclass(frozen=True, eq=False)
class MapState:
    """A received map, converted and inflated for one set of map settings."""

    msg: OccupancyGrid
    frame_id: str
    #: The core's prepared map: raw grid, planning grid, planner with its replan cache.
    prepared: PreparedMap
    key: tuple
    #: ``inflated`` as a message, converted once; each publication sets its stamp.
    inflated_msg: OccupancyGrid

    @property
    def original(self) -> GridMap:
        """Return the converted map before inflation."""
        return self.prepared.raw

    @property
    def inflated(self) -> GridMap:
        """Return the planning grid (inflated, with its cost layer)."""
        return self.prepared.grid


@dataclass(eq=False)
class PlanRequest(Request):
    """A goal_pose or make_plan request: its poses and tolerance, on its way through the queue."""

    goal: PoseStamped | None = None
    start: PoseStamped | None = None
    tolerance_m: float = 0.0


class PlanningPart:
    """
    The map preparation and the request planning of the node (a base of the node class).

    It reads the node's ``_settings``, ``_map_state``, ``_map_for``,
    ``_map_sub``, ``_pose_subs``, ``_pose_lock``, ``_start_pose``, ``_quiet``
    and ``_pheromone_pub``.
    """

    def _build_map_state(self, msg: OccupancyGrid, settings: PlannerSettings) -> MapState:
        if not msg.header.frame_id:
            raise InvalidMapError('header.frame_id is empty: publish the map in a named frame '
                                  "(e.g. 'map'); requests are checked against it")
        # Refused by its size before the conversion allocates anything (an all-free
        # 8000 x 8000 map would take gigabytes to convert first).
        # (A header that does not match its data or exceeds max_map_cells is the conversion's
        # refusal, with its own reason.)
        cells = int(msg.info.width) * int(msg.info.height)
        if cells == len(msg.data) and cells <= settings.max_map_cells:
            check_map_size(msg.info.height, msg.info.width,
                           max_planning_memory_mb=settings.max_planning_memory_mb,
                           config=settings.config)
        original = grid_from_occupancy_grid(
            msg, occupied_threshold=settings.occupied_threshold,
            allow_unknown=settings.allow_unknown, max_cells=settings.max_map_cells)
        # The memory estimate, the cost layer and the inflation, as aaco_plan prepares maps.
        prepared = prepare_map(original, robot_radius_m=settings.robot_radius_m,
                               inflation_radius_m=settings.inflation_radius_m,
                               cost_scaling_factor=settings.cost_scaling_factor,
                               replan_cache_mb=settings.replan_cache_mb,
                               max_planning_memory_mb=settings.max_planning_memory_mb,
                               config=settings.config)
        return MapState(msg=msg, frame_id=msg.header.frame_id, prepared=prepared,
                        key=settings.map_key(),
                        inflated_msg=occupancy_grid_from_grid(prepared.grid,
                                                              msg.header.frame_id))

    def _plan(self, request: PlanRequest, should_stop) -> PlanOutcome:
        """Plan ``request`` on the map and parameters current now; map every failure to a code."""
        # planning_time_s counts from the start (the budget does too); the wait is apart.
        started = request.started
        # The snapshot this plan runs with: parameters and map as they are now.
        settings = request.snapshot = self._settings
        state = None
        try:
            state = self._map_for(settings)
            outcome = self._plan_or_raise(state, settings, request, should_stop)
        except PlanningCancelledError as exc:
            code = request.cancel_code or 'cancelled'
            reason = {'superseded': 'superseded by a newer goal_pose',
                      'timeout': f'{exc}: max_planning_time ran out'}.get(
                          code, f'{exc} (the node is shutting down)')
            outcome = self._failure(state, code, reason, started)
        except (PlanningError, ValueError) as exc:
            code = getattr(exc, 'code', 'invalid_request')
            reason = str(exc)
            outcome = self._failure(state, code, reason, started)
        except MemoryError:
            outcome = self._failure(state, 'memory_budget', 'the plan ran out of memory '
                                    '(the estimate was too low; lower max_planning_memory_mb)',
                                    started)
        except Exception as exc:  # noqa: B902 - last resort: log it, answer, keep running
            if not self._quiet.is_set():
                self.get_logger().error(f'internal error while planning: {exc!r}\n'
                                        f'{traceback.format_exc()}')
            outcome = self._failure(state, 'internal_error', repr(exc), started)
        return outcome

    def _failure(self, state: MapState | None, code: str, reason: str,
                 started: float) -> PlanOutcome:
        """Return the empty-plan outcome of a refusal, in the map's frame if there is a map."""
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        state = state if state is not None else self._map_state
        if state is not None:
            path.header.frame_id = state.frame_id
        return PlanOutcome(path, code, reason, None, time.perf_counter() - started, 0.0)

    def _current_budget_s(self) -> float:
        # Read on every look: a max_planning_time set while a plan runs applies to it.
        return self._settings.config.max_planning_time_s

    def _pose_in_frame(self, pose: PoseStamped, frame_id: str, what: str) -> tuple[float, float]:
        frame = pose.header.frame_id
        if frame and frame != frame_id:
            raise WrongFrameError(f'{what} is in frame {frame!r}, the map is in {frame_id!r} '
                                  '(no TF transform is done)')
        try:
            return pose_xy(pose.pose, what=what)
        except ValueError as exc:
            raise InvalidRequestError(str(exc)) from None

    def _plan_or_raise(self, state: MapState | None, settings: PlannerSettings,
                       request: PlanRequest, should_stop) -> PlanOutcome:
        started = request.started
        goal, start, tolerance_m = request.goal, request.start, request.tolerance_m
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
            raise InvalidRequestError(f'request field tolerance must be finite and >= 0, got '
                                      f'{tolerance_m}')
        tolerance_max = PARAMETER_BY_NAME['goal_tolerance'].max
        if tolerance_m > tolerance_max:
            raise InvalidRequestError(f'request field tolerance = {tolerance_m:g} m must be <= '
                                      f'{tolerance_max:g} m (the range of goal_tolerance)')
        _check_orientation(start, 'start')
        goal_orientation = goal.pose.orientation if _check_orientation(goal, 'goal') else None
        config = settings.config
        if tolerance_m > 0.0:
            config = config.replace(goal_tolerance_m=tolerance_m)
        # The request path of the core: bounds, start = goal, the same-cell answer, the memory
        # estimate, the plan and its exact ends (aaco_plan answers through it too).
        answer = plan_request(state.prepared, start_xy, goal_xy, config,
                              max_planning_memory_mb=settings.max_planning_memory_mb,
                              should_stop=should_stop, budget_s=self._current_budget_s,
                              pheromone=settings.publish_pheromone)
        points, reason, result = answer.points_xy, answer.reason, answer.result
        resolution = settings.path_resolution_m or state.inflated.resolution_m
        spacing = spacing_for_pose_cap(points, resolution, settings.max_path_poses)
        if spacing is None:
            raise PathTooLongError(f'the path has {len(points)} waypoints, more than '
                                   f'max_path_poses = {settings.max_path_poses}',
                                   waypoints=len(points), max_poses=settings.max_path_poses)
        if spacing != resolution:
            reason = (f'{reason} (poses every {spacing:.4g} m instead of {resolution:.4g} m to '
                      f'stay within max_path_poses = {settings.max_path_poses})')
        path = path_from_waypoints(points, frame, self.get_clock().now().to_msg(),
                                   resolution_m=spacing, goal_orientation=goal_orientation)
        if result is not None and settings.publish_pheromone and result.pheromone is not None \
                and not self._quiet.is_set():
            try:
                self._pheromone_pub.publish(pheromone_grid(result.pheromone, state.inflated,
                                                           frame, path.header.stamp))
            except ValueError as exc:
                self.get_logger().warning(f'cannot publish the pheromone: {exc}')
        return PlanOutcome(path, answer.code, reason, result, time.perf_counter() - started,
                           answer.length_m, state.key)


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
