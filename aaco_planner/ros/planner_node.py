"""
The ``aaco_planner`` node: map in, ``nav_msgs/Path`` out, tuned with ``ros2 param``.

Interface (names are the defaults of the read-only topic parameters):

* ``map`` (``nav_msgs/OccupancyGrid``, reliable, transient local, depth 1;
  volatile when ``map_subscribe_transient_local`` is false).  Each map is
  validated, converted, inflated by ``robot_radius`` once and cached; a bad map
  is refused with a logged reason and the previous one stays in use.  Refused:
  an empty ``header.frame_id``; a resolution outside 0.1 mm .. 1 km or corners
  beyond 10 000 km; more than ``max_map_cells``; a map whose planning memory
  estimate (:mod:`aaco_planner.core.budget`) exceeds ``max_planning_memory_mb``.
* ``inflated_map`` (``nav_msgs/OccupancyGrid``, transient local): the grid the
  planner plans on (100 blocked, 0 free).
* ``initialpose`` and the optional ``pose_topic``
  (``geometry_msgs/PoseWithCovarianceStamped``): the latest start pose.
* ``goal_pose`` (``geometry_msgs/PoseStamped``, depth 100): plans from the
  latest start pose and publishes the result on ``plan``; a failed plan
  publishes an empty Path there (the topic is the only answer that interface
  has).  A new goal supersedes the previous goal's plan that has not finished
  (queued: dropped; running: stopped), logged with code ``superseded``; only
  the newest goal's plan is published.
* ``make_plan`` (``nav_msgs/srv/GetPlan``, reliable, depth 1000): plans from
  ``start`` to ``goal``.  A ``start`` with an empty ``frame_id`` means "from the
  latest start pose" (as move_base's make_plan did); a ``tolerance`` > 0
  replaces ``goal_tolerance`` for that request (at most 1000 m).  A failure
  returns an empty plan.  Successful plans are also published on ``plan``.
  Service requests are never superseded.
* ``plan`` (``nav_msgs/Path``, reliable, transient local, depth 1).
* ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``): after every answer a
  status ``aaco_planner: plan`` (level OK, WARN for a timeout or a refused
  request, ERROR only for an internal error) with status, reason, planning
  time, length, iterations, dead ants; and at 1 Hz a status
  ``aaco_planner: planner`` with queue_length, busy_workers, workers,
  plans_served, plans_refused and the last plan's summary.
* ``pheromone_map`` (``nav_msgs/OccupancyGrid``, transient local) when
  ``publish_pheromone`` is true.

Fleet: ``planner_threads`` workers (default: the number of cores) each plan
one request at a time, on the map and the parameters current when the worker
starts it; answers go back to their own callers.  Up to ``max_queued_plans``
requests wait for a worker; one more is answered at once with an empty plan
and code ``busy`` (logged).  Every request gets an answer or a logged refusal.

Bounds: ``max_planning_time`` (default 5 s) bounds the whole plan and a change
applies to running plans; ``max_planning_memory_mb`` (default 1024 MiB)
refuses, up front and with the estimate, a map or request that would need
more; ``max_path_poses`` (default 100000) caps the Path: when
``path_resolution`` would give more poses, the spacing is widened to fit
(noted in the reason and logged), never refused unless the waypoints alone
exceed the cap (``path_too_long``).

Shutdown: on SIGINT or SIGTERM every queued and running request is answered
with an empty plan and code ``cancelled``, then the node exits with 0 within
about a second; a second signal changes nothing.

Parameter sets: an atomic set (``SetParametersAtomically``) applies all its
values or none.  A non-atomic set (``SetParameters``: ``ros2 param set``,
``ros2 param load``) takes each value on its own: a value with a wrong type,
out of its range or read-only is refused and the other values are applied;
the cross-field rules are checked against the values the whole set leaves
(the current values with each individually valid value of the set), so a
legal set succeeds in any order, and when that result breaks a rule, every
value of the set is refused with the same reason.  Every refusal (the node's
rules and rclpy's descriptor checks) is logged once; a changed value is
logged once, an unchanged one not at all.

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
``start_equals_goal``.

Codes a caller can see (``/diagnostics`` status, log lines ``no plan (code)``),
listed in :data:`CODES`.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from dataclasses import field
import math
import os
import signal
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
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from aaco_planner.core import jit
from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.errors import InvalidRequestError
from aaco_planner.core.errors import MemoryBudgetError
from aaco_planner.core.errors import PathTooLongError
from aaco_planner.core.errors import PlanningCancelledError
from aaco_planner.core.errors import PlanningError
from aaco_planner.core.errors import StartEqualsGoalError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.parameters import PARAMETER_BY_NAME
from aaco_planner.core.parameters import PARAMETERS
from aaco_planner.core.parameters import value_problem
from aaco_planner.core.request import plan_request
from aaco_planner.core.request import prepare_map
from aaco_planner.core.request import PreparedMap
from aaco_planner.core.result import objective_values
from aaco_planner.core.result import PlanResult
from aaco_planner.core.result import STATUS_TIMEOUT
from aaco_planner.core.settings import PlannerSettings
from aaco_planner.core.settings import settings_from_values
from aaco_planner.core.settings import validation_problems
from aaco_planner.core.settings import validation_problems_for_set
from aaco_planner.ros.conversions import grid_from_occupancy_grid
from aaco_planner.ros.conversions import occupancy_grid_from_grid
from aaco_planner.ros.conversions import path_from_waypoints
from aaco_planner.ros.conversions import pheromone_grid
from aaco_planner.ros.conversions import pose_xy
from aaco_planner.ros.conversions import same_occupancy_grid
from aaco_planner.ros.conversions import spacing_for_pose_cap
from aaco_planner.ros.conversions import yaw_from_quaternion
from aaco_planner.ros.parameters import declarations

# InvalidRequestError, MemoryBudgetError, PathTooLongError and StartEqualsGoalError are
# the core's (aaco_planner.core.errors), re-exported here for the node's earlier users.
__all__ = ['AacoPlannerNode', 'ParameterError', 'NoMapError', 'NoStartError', 'WrongFrameError',
           'InvalidRequestError', 'MemoryBudgetError', 'PathTooLongError',
           'StartEqualsGoalError', 'PlanOutcome', 'DIAGNOSTIC_NAME', 'STATUS_DIAGNOSTIC_NAME',
           'CODES', 'main']

#: ``DiagnosticStatus.name`` of the per-plan diagnostics.
DIAGNOSTIC_NAME = 'aaco_planner: plan'
#: ``DiagnosticStatus.name`` of the planner's state, published at 1 Hz.
STATUS_DIAGNOSTIC_NAME = 'aaco_planner: planner'
#: How often the planner's state goes out on /diagnostics [s].
STATUS_PERIOD_S = 1.0
#: Depth of the make_plan service queue: deeper than any burst the queue refuses.
SERVICE_DEPTH = 1000
#: How far a plan may overrun max_planning_time before its caller is answered anyway [s].
OVERRUN_GRACE_S = 0.3
#: Least time between two make_plan answers [s] (see AacoPlannerNode._pace_reply): at most
#: 100 answers per second, far above what the planner serves.
REPLY_SPACING_S = 0.01
#: Depth of the goal_pose subscription (each goal is taken at once; the newest supersedes).
GOAL_DEPTH = 100
#: On SIGINT/SIGTERM: how long running plans get to stop before their callers are answered
#: anyway, and how long the answers get to leave [s] (the exit comes within 1 s).
STOP_WAIT_S = 0.5
ANSWER_WAIT_S = 0.3


#: Every code a caller can see, with its meaning (the README copies this list).
CODES = {
    'success': 'a path (the Path is not empty)',
    'timeout': 'max_planning_time ran out: the best path so far, or an empty plan if none yet',
    'busy': 'the queue is full (max_queued_plans): refused at once, ask again later',
    'superseded': 'goal_pose only: a newer goal_pose replaced this one before it finished',
    'cancelled': 'the node is shutting down (SIGINT/SIGTERM)',
    'memory_budget': 'the plan would need more than max_planning_memory_mb (estimate given)',
    'path_too_long': 'the path has more waypoints than max_path_poses',
    'no_map': 'no valid map received yet',
    'no_start': 'no start given and none received on the start-pose topics',
    'wrong_frame': 'a pose is not in the map frame (no TF)',
    'invalid_request': 'a pose or orientation is not finite or not normalised, or the request '
                       'field tolerance is negative or above 1000 m',
    'start_equals_goal': 'start and goal are the same point',
    'start_outside_map': 'the start lies outside the map',
    'goal_outside_map': 'the goal lies outside the map',
    'start_occupied': 'the start is blocked and no free cell lies within start_escape',
    'goal_occupied': 'the goal is blocked and no free cell lies within the goal tolerance',
    'no_path': 'start and goal are not connected on the inflated map',
    'invalid_config': 'the parameters of the request break a rule (should not happen: the '
                      'node validates every set)',
    'internal_error': 'a bug: logged with its traceback (diagnostics level ERROR)',
}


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
class _Request:
    """One planning request on its way through the queue."""

    source: str
    goal: PoseStamped
    start: PoseStamped | None
    tolerance_m: float
    received: float = field(default_factory=time.perf_counter)
    done: threading.Event = field(default_factory=threading.Event)
    #: Set once, by whoever answers first (worker, superseding goal, shutdown).
    outcome: PlanOutcome | None = None
    #: 'superseded' or 'cancelled' asks the running plan to stop.
    cancel_code: str | None = None
    #: The parameter snapshot the plan runs with (taken when a worker starts it).
    settings: PlannerSettings | None = None
    #: ``time.perf_counter()`` when a worker started the plan (None while queued).
    started: float | None = None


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
        #: The map state whose first unchanged copy was logged (one line per map, not per copy).
        self._unchanged_map_logged: _MapState | None = None
        self._start_pose: PoseStamped | None = None
        self._rebuild_timer = None
        # The request queue, its workers and their counters.
        self._queue: collections.deque[_Request] = collections.deque()
        self._queue_cv = threading.Condition()
        self._running: set[_Request] = set()
        self._finish_lock = threading.Lock()
        self._served = self._refused = self._open_calls = 0
        self._last_summary = 'none yet'
        self._reply_lock = threading.Lock()
        self._last_reply = 0.0
        # Set on shutdown: no request is taken any more and running plans stop.
        self._closing = threading.Event()
        # Set just before the node is destroyed: nothing is logged or published after it.
        self._quiet = threading.Event()
        self.context.on_shutdown(self.cancel_all)
        # The parameters of the set request being served (non-atomic sets offer them one by
        # one; the cross-field rules look at what the whole set leaves).
        self._set_request = threading.local()
        self._settings_pending = False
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
        # Compile (first run on this machine) or load the planning kernels now, so no plan
        # request ever pays for it; requests are only taken once this is done.
        self._kernels_s = jit.warm_up()
        self.get_logger().info(
            f'planning kernels ready in {self._kernels_s:.2f} s (cache: '
            f'{jit.CACHE_DIR or "none, compiled at every start"})')

        self._wrap_set_parameters_service()
        self._map_group = MutuallyExclusiveCallbackGroup()
        self._pose_group = MutuallyExclusiveCallbackGroup()
        self._goal_group = MutuallyExclusiveCallbackGroup()
        # Each make_plan call waits for its own answer: they must run side by side.
        self._service_group = ReentrantCallbackGroup()
        self._status_group = MutuallyExclusiveCallbackGroup()
        topics = self._settings.values
        self._workers_n = int(topics['planner_threads']) or (os.cpu_count() or 1)
        self._max_queued = int(topics['max_queued_plans'])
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
            PoseStamped, topics['goal_topic'], self._on_goal, _qos(GOAL_DEPTH, False),
            callback_group=self._goal_group)
        self._service = self.create_service(
            GetPlan, topics['make_plan_service'], self._on_make_plan,
            qos_profile=_qos(SERVICE_DEPTH, False), callback_group=self._service_group)
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._publish_status,
                                               callback_group=self._status_group)
        self._workers = [threading.Thread(target=self._work, name=f'aaco-plan-{i}', daemon=True)
                         for i in range(self._workers_n)]
        for worker in self._workers:
            worker.start()
        durability = 'transient local' if map_transient_local else 'volatile'
        self.get_logger().info(
            f'aaco_planner ready: map on {self._map_sub.topic_name} (reliable, {durability}, '
            f'depth 1), start poses on {", ".join(s.topic_name for s in self._pose_subs)}, '
            f'goals on {self._goal_sub.topic_name}, service '
            f'{self.resolve_service_name(self._service.srv_name)}, '
            f'plans on {self._plan_pub.topic_name} (transient local, depth 1); '
            f'algorithm {self._settings.config.algorithm}, '
            f'robot_radius {self._settings.robot_radius_m} m; {self._workers_n} planning '
            f'workers, up to {self._max_queued} requests queued; kernels loaded in '
            f'{self._kernels_s:.2f} s')

    def executor_threads(self) -> int:
        """Return the executor threads the node needs: one per waiting call, plus spares."""
        # Every accepted make_plan call holds a thread while it waits; 4 more keep maps,
        # poses, parameters, the status timer and a refusal moving.
        return self._workers_n + self._max_queued + 4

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
            problems = validation_problems_for_set(self._parameter_values(), offered,
                                                   getattr(self._set_request, 'values', None))
        if problems:
            # Logged once, with rclpy's own refusals, by set_parameters_atomically.
            return SetParametersResult(successful=False, reason='; '.join(problems))
        return SetParametersResult(successful=True)

    def set_parameters_atomically(self, parameter_list: list) -> SetParametersResult:
        """Set parameters as rclpy does, and log every refusal once (rclpy's own included)."""
        try:
            result = super().set_parameters_atomically(parameter_list)
        except ParameterNotDeclaredException as exc:
            self._log_refusal(parameter_list, f'undeclared parameter: {exc}')
            raise
        if not result.successful:
            self._log_refusal(parameter_list, result.reason)
        return result

    def _log_refusal(self, parameter_list: list, reason: str) -> None:
        if self._declaring or self._quiet.is_set():
            return
        offered = ', '.join(f'{p.name} = {p.value!r}' for p in parameter_list)
        self.get_logger().warning(f'refused parameter change {offered}: {reason}')

    def _wrap_set_parameters_service(self) -> None:
        """Let the on-set callback see the whole request of a non-atomic set."""
        for service in self.services:
            if service.srv_name.endswith('/set_parameters'):
                original = service.callback

                def callback(request, response, original=original):
                    self._set_request.values = {
                        p.name: Parameter.from_parameter_msg(p).value
                        for p in request.parameters}
                    try:
                        return original(request, response)
                    finally:
                        self._set_request.values = None
                        self._settings_after_set()
                service.callback = callback

    def _parameters_changed(self, parameters: list) -> None:
        if self._declaring or not any(p.name in PARAMETER_BY_NAME for p in parameters):
            return
        old = self._settings
        changed = [p for p in parameters
                   if p.name in PARAMETER_BY_NAME and old.values[p.name] != p.value]
        if changed:
            changes = ', '.join(f'{p.name} = {p.value!r}' for p in changed)
            applies = ('max_planning_time applies to running plans too, the others to the '
                       'next plan' if any(p.name == 'max_planning_time' for p in changed)
                       else 'they apply to the next plan')
            self.get_logger().info(f'parameters set: {changes}; {applies}')
        try:
            self._settings = settings_from_values(self._parameter_values())
        except InvalidConfigError:
            # The middle of a non-atomic set (its members arrive one by one): the set was
            # validated as a whole, so the snapshot is taken once its last member is in.
            self._settings_pending = True
            return
        self._settings_pending = False
        self._rebuild_if_needed(old)

    def _settings_after_set(self) -> None:
        if not self._settings_pending:
            return
        old = self._settings
        try:
            self._settings = settings_from_values(self._parameter_values())
        except InvalidConfigError as exc:  # pragma: no cover - the set validation prevents it
            self.get_logger().error(f'the parameters break a rule after a set: {exc}; plans '
                                    'keep the previous settings')
            return
        self._settings_pending = False
        self._rebuild_if_needed(old)

    def _rebuild_if_needed(self, old: PlannerSettings) -> None:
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
        if not msg.header.frame_id:
            raise InvalidMapError('header.frame_id is empty: publish the map in a named frame '
                                  "(e.g. 'map'); requests are checked against it")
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
        return _MapState(msg=msg, frame_id=msg.header.frame_id, prepared=prepared,
                         key=settings.map_key(),
                         inflated_msg=occupancy_grid_from_grid(prepared.grid,
                                                               msg.header.frame_id))

    def _publish_inflated(self, state: _MapState, elapsed_s: float, what: str) -> None:
        grid = state.inflated
        self.get_logger().info(
            f'{what} map {grid.width} x {grid.height} cells at {grid.resolution_m:.4g} m/cell '
            f'in frame {state.frame_id!r}: {100.0 * state.original.blocked.mean():.1f} % '
            f'blocked, {100.0 * grid.blocked.mean():.1f} % after inflation by '
            f'{state.key[0]:g} m ({elapsed_s:.2f} s)')
        self._republish_inflated(state)

    def _republish_inflated(self, state: _MapState) -> None:
        state.inflated_msg.header.stamp = self.get_clock().now().to_msg()
        self._inflated_pub.publish(state.inflated_msg)

    def _on_map(self, msg: OccupancyGrid) -> None:
        settings = self._settings
        started = time.perf_counter()
        with self._map_lock:
            current = self._map_state
        if current is not None and current.key == settings.map_key() \
                and same_occupancy_grid(current.msg, msg):
            # A republished, unchanged map (a map server or costmap at a fixed rate): the
            # prepared grid and its replan cache stay valid.
            if self._unchanged_map_logged is not current:
                self._unchanged_map_logged = current
                self.get_logger().info('received an unchanged map: keeping the prepared grid '
                                       '(further unchanged copies are not logged)')
            self._republish_inflated(current)
            return
        try:
            state = self._build_map_state(msg, settings)
        except (InvalidMapError, MemoryBudgetError, ValueError, MemoryError) as exc:
            if isinstance(exc, MemoryError):
                exc = 'out of memory while converting it'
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
            except (InvalidMapError, MemoryBudgetError, ValueError) as exc:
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
    # Requests: the queue and the workers

    def _submit(self, request: _Request) -> None:
        """Queue ``request`` for a worker, or answer it at once with its refusal."""
        superseded: list[_Request] = []
        refusal = None
        with self._queue_cv:
            if self._closing.is_set():
                refusal = ('cancelled', 'the node is shutting down')
            else:
                queued_goals = [q for q in self._queue if q.source == 'goal_pose'] \
                    if request.source == 'goal_pose' else []
                pending = len(self._queue) - len(queued_goals) + len(self._running)
                if pending >= self._max_queued + self._workers_n:
                    refusal = ('busy', f'{len(self._queue)} requests wait and '
                                       f'{len(self._running)} run (max_queued_plans = '
                                       f'{self._max_queued}, {self._workers_n} workers); '
                                       f'try again later')
                else:
                    for queued in queued_goals:  # the robot only wants the latest goal
                        self._queue.remove(queued)
                        superseded.append(queued)
                    if request.source == 'goal_pose':
                        for running in self._running:
                            if running.source == 'goal_pose' and running.cancel_code is None:
                                running.cancel_code = 'superseded'
                    self._queue.append(request)
                    self._queue_cv.notify()
        for old in superseded:
            self._finish(old, self._failure(None, 'superseded',
                                            'superseded by a newer goal_pose before it started',
                                            old.received))
        if refusal is not None:
            self._finish(request, self._failure(None, *refusal, request.received))

    def _work(self) -> None:
        while True:
            with self._queue_cv:
                while not self._queue and not self._closing.is_set():
                    self._queue_cv.wait()
                if self._closing.is_set():
                    return  # the queued requests are answered by cancel_all
                request = self._queue.popleft()
                self._running.add(request)
            try:
                outcome = self._plan(request)
            finally:
                with self._queue_cv:
                    self._running.discard(request)
            self._finish(request, outcome)
            del outcome
            _release_memory()

    def _finish(self, request: _Request, outcome: PlanOutcome) -> None:
        """Answer ``request`` once: report, publish, wake its caller (a late answer is dropped)."""
        with self._finish_lock:
            if request.outcome is not None:
                return
            request.outcome = outcome
            if outcome.code in ('busy', 'superseded') or (
                    outcome.code == 'cancelled' and self._closing.is_set()):
                self._refused += 1
            else:
                self._served += 1
        if not self._quiet.is_set():
            try:
                self._report(outcome, request.settings or self._settings, request.source,
                             (request.started or time.perf_counter()) - request.received)
                if request.source == 'goal_pose':
                    if outcome.code != 'superseded':  # the newer goal's plan answers instead
                        self._plan_pub.publish(outcome.path)
                elif outcome.ok:
                    self._plan_pub.publish(outcome.path)
            except Exception as exc:  # noqa: B902 - the caller must get its answer anyway
                if not self._quiet.is_set():
                    self.get_logger().error(f'cannot report a plan: {exc!r}')
        request.done.set()

    def cancel_all(self, reason: str = 'the node is shutting down') -> None:
        """Stop taking requests; answer the queued ones and stop the running ones (cancelled)."""
        self._closing.set()
        with self._queue_cv:
            queued = list(self._queue)
            self._queue.clear()
            for running in self._running:
                if running.cancel_code is None:
                    running.cancel_code = 'cancelled'
            self._queue_cv.notify_all()
        for request in queued:
            self._finish(request, self._failure(None, 'cancelled', reason, request.received))

    def finish_running(self, timeout_s: float, reason: str = 'the node is shutting down') -> None:
        """Wait up to ``timeout_s`` for the running plans to stop; answer the rest as cancelled."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._queue_cv:
                if not self._running:
                    return
            time.sleep(0.005)
        with self._queue_cv:
            late = list(self._running)
        for request in late:
            self._finish(request, self._failure(None, 'cancelled', f'{reason} (the plan did '
                                                'not stop in time; its result is dropped)',
                                                request.received))

    def busy_workers(self) -> int:
        """Return how many plans run now."""
        with self._queue_cv:
            return len(self._running)

    def open_requests(self) -> int:
        """Return how many service callbacks still wait for their answer."""
        with self._finish_lock:
            return self._open_calls

    def quiet(self) -> None:
        """From now on nothing is logged or published (the node is being destroyed)."""
        self._quiet.set()

    def request_stop(self) -> None:
        """Make every running plan stop soon and answer every queued one (cancelled)."""
        self.cancel_all()

    def _on_goal(self, msg: PoseStamped) -> None:
        self._submit(_Request('goal_pose', msg, None, 0.0))

    def _on_make_plan(self, request: GetPlan.Request, response: GetPlan.Response):
        with self._finish_lock:
            self._open_calls += 1
        try:
            job = _Request('make_plan', request.goal, request.start, float(request.tolerance))
            self._submit(job)
            # The worker (or cancel_all on shutdown) answers; the watchdog bounds the wait.
            while not job.done.wait(0.05):
                self._watchdog(job)
            response.plan = job.outcome.path
            self._pace_reply()
            return response
        finally:
            with self._finish_lock:
                self._open_calls -= 1

    def _watchdog(self, request: _Request) -> None:
        """Answer a plan that overruns its budget by more than OVERRUN_GRACE_S (timeout)."""
        started = request.started
        budget = self._current_budget_s()
        if started is None or budget <= 0.0:
            return
        overrun = time.perf_counter() - started - budget
        if overrun <= OVERRUN_GRACE_S:
            return
        # A stage that does not poll the stop flag: the caller is answered now, the worker
        # stops at its next poll and its late result is dropped.
        request.cancel_code = request.cancel_code or 'timeout'
        self._finish(request, self._failure(
            None, 'timeout', f'max_planning_time = {budget:g} s ran out and the plan did not '
            f'stop within {OVERRUN_GRACE_S:g} s (a stage that does not poll the stop flag); '
            'answered without it', started))

    def _pace_reply(self) -> None:
        # Every client's response reader receives every response (and drops the others'):
        # a burst of answers can overflow a default-depth (10) reader before its client takes
        # its own.  Spacing the answers lets the clients drain their readers.
        with self._reply_lock:
            wait = self._last_reply + REPLY_SPACING_S - time.monotonic()
            if wait > 0.0:
                time.sleep(wait)
            self._last_reply = time.monotonic()

    def _publish_status(self) -> None:
        """Publish the planner's state on /diagnostics (1 Hz, like diagnostic_updater)."""
        if self._quiet.is_set():
            return
        with self._queue_cv:
            queued, busy = len(self._queue), len(self._running)
        with self._finish_lock:
            served, refused, last = self._served, self._refused, self._last_summary
        level = DiagnosticStatus.OK
        message = f'{busy} of {self._workers_n} workers busy, {queued} queued'
        if self._map_state is None:
            level, message = DiagnosticStatus.WARN, f'no map yet; {message}'
        values = {'queue_length': str(queued), 'max_queued_plans': str(self._max_queued),
                  'busy_workers': str(busy), 'workers': str(self._workers_n),
                  'plans_served': str(served), 'plans_refused': str(refused),
                  'last_plan': last}
        status = DiagnosticStatus(level=level, name=STATUS_DIAGNOSTIC_NAME, message=message,
                                  hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)

    # ------------------------------------------------------------------
    # Planning

    def _pose_in_frame(self, pose: PoseStamped, frame_id: str, what: str) -> tuple[float, float]:
        frame = pose.header.frame_id
        if frame and frame != frame_id:
            raise WrongFrameError(f'{what} is in frame {frame!r}, the map is in {frame_id!r} '
                                  '(no TF transform is done)')
        try:
            return pose_xy(pose.pose, what=what)
        except ValueError as exc:
            raise InvalidRequestError(str(exc)) from None

    def _plan(self, request: _Request) -> PlanOutcome:
        # planning_time_s counts from here (the budget does too); the wait is reported apart.
        started = request.started = time.perf_counter()
        # The snapshot this plan runs with: parameters and map as they are now.
        settings = request.settings = self._settings
        state = None

        def should_stop() -> bool:
            return request.cancel_code is not None or self._closing.is_set()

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

    def _failure(self, state: _MapState | None, code: str, reason: str,
                 started: float) -> PlanOutcome:
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        state = state if state is not None else self._map_state
        if state is not None:
            path.header.frame_id = state.frame_id
        return PlanOutcome(path, code, reason, None, time.perf_counter() - started, 0.0)

    def _plan_or_raise(self, state: _MapState | None, settings: PlannerSettings,
                       request: _Request, should_stop) -> PlanOutcome:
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
                           answer.length_m)

    def _current_budget_s(self) -> float:
        # Read on every look: a max_planning_time set while a plan runs applies to it.
        return self._settings.config.max_planning_time_s

    def _report(self, outcome: PlanOutcome, settings: PlannerSettings, source: str,
                wait_s: float = 0.0) -> None:
        result = outcome.result
        iterations = result.iterations if result is not None else 0
        iterations_run = result.iterations_run if result is not None else 0
        dead_ants = result.dead_ants if result is not None else 0
        if result is not None:
            best = {'astar': 'the guide (A*)', 'colony': 'the colony',
                    'last_plan': 'the last plan to this goal'}.get(result.source, result.source)
            search = (f'{iterations_run} colony iterations run, best from {best} '
                      f'(iteration {iterations}), {result.ants_arrived} of '
                      f'{result.ants_total} ants arrived'
                      + (', reused the cached state of the goal' if result.reused else ''))
        else:
            search = 'no search'
        summary = (f'{len(outcome.path.poses)} poses, {outcome.length_m:.2f} m, '
                   f'{outcome.time_s:.3f} s, {search}')
        if outcome.ok and outcome.code != STATUS_TIMEOUT:
            self.get_logger().info(f'{source}: plan found: {summary} ({outcome.reason})')
            level = DiagnosticStatus.OK
        elif outcome.ok:
            self.get_logger().warning(f'{source}: planning time ran out, returning the best '
                                      f'path so far: {summary} ({outcome.reason})')
            level = DiagnosticStatus.WARN
        else:
            # A refused request is this request's warning, not an error state of the planner.
            self.get_logger().warning(f'{source}: no plan ({outcome.code}): {outcome.reason}')
            level = (DiagnosticStatus.ERROR if outcome.code == 'internal_error'
                     else DiagnosticStatus.WARN)
        with self._finish_lock:
            self._last_summary = f'{source} {outcome.code}: {summary}'
        values = {
            'status': outcome.code,
            'reason': outcome.reason,
            'request': source,
            'algorithm': settings.config.algorithm,
            'planning_time_s': f'{outcome.time_s:.6f}',
            'queue_wait_s': f'{wait_s:.6f}',
            **{name: f'{getattr(result, name):.6f}' if result is not None else '0'
               for name in ('time_field_s', 'time_astar_s', 'time_colony_s',
                            'time_smoothing_s')},
            'length_m': f'{outcome.length_m:.6f}',
            'poses': str(len(outcome.path.poses)),
            'iterations': str(iterations),
            'iterations_run': str(iterations_run),
            'dead_ants': str(dead_ants),
            'ants_total': str(result.ants_total if result is not None else 0),
            'ants_arrived': str(result.ants_arrived if result is not None else 0),
            'source': result.source if result is not None else '',
            'reused': str(bool(result is not None and result.reused)).lower(),
            **{name: _number_text(value) for name, value in objective_values(result).items()},
        }
        status = DiagnosticStatus(level=level, name=DIAGNOSTIC_NAME, message=outcome.reason,
                                  hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def _number_text(value: float) -> str:
    """Return a diagnostics value: six decimals, or 'nan' when not known."""
    return f'{value:.6f}' if math.isfinite(value) else 'nan'


def _release_memory() -> None:
    """Give the freed heap of a plan back to the system (glibc keeps it otherwise)."""
    if _LIBC is not None:
        _LIBC.malloc_trim(0)


#: glibc's M_MMAP_THRESHOLD: allocations above it are mapped, and unmapped when freed.
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 256 * 1024


def _load_libc():
    try:
        import ctypes

        libc = ctypes.CDLL('libc.so.6')
        libc.malloc_trim.argtypes = [ctypes.c_size_t]
        libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
        # A fixed threshold: glibc otherwise raises it to the size of each large block freed
        # (up to 32 MB), so a plan's map-sized arrays come from the heap and stay there.
        libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)
        return libc
    except (OSError, AttributeError):  # not glibc: nothing to trim
        return None


_LIBC = _load_libc()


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


def _drain(node: AacoPlannerNode, executor: MultiThreadedExecutor) -> None:
    """Answer every request on the way out while the executor still sends the answers."""
    with node._queue_cv:
        queued, running = len(node._queue), len(node._running)
    node.get_logger().info(f'shutting down: {queued} queued and {running} running requests '
                           'are answered with an empty plan (cancelled)')
    node.cancel_all()
    # Keep spinning: answers leave from executor threads, and a call arriving now is
    # refused (cancelled) instead of waiting for a node that is gone.
    deadline = time.monotonic() + STOP_WAIT_S
    while time.monotonic() < deadline and node.busy_workers():
        executor.spin_once(timeout_sec=0.01)
    node.finish_running(0.0)
    deadline = time.monotonic() + ANSWER_WAIT_S
    while time.monotonic() < deadline and node.open_requests():
        executor.spin_once(timeout_sec=0.01)
    # Give the last replies a moment on the wire (reliable, but sent asynchronously).
    deadline = time.monotonic() + 0.05
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def main(args: list[str] | None = None) -> int:
    """
    Run the node until SIGINT or SIGTERM; return the exit code.

    0 after a clean shutdown (a second signal during it changes nothing), 1
    when the start-up parameters are invalid.  The node handles the signals
    itself (rclpy's handlers would shut the context down at once, before the
    waiting callers get their answers): every queued and running request is
    answered with an empty plan (code ``cancelled``), then the node exits,
    within about a second.
    """
    stop = threading.Event()

    def on_signal(signum, frame) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: B902 - e.g. a missing --params-file
        sys.stderr.write(f'aaco_planner: cannot initialise ROS: {exc}\n')
        return 1
    node = None
    executor = None
    code = 0
    try:
        node = AacoPlannerNode()
        if stop.is_set():
            return 0  # SIGINT/SIGTERM arrived while the node was starting
        executor = MultiThreadedExecutor(num_threads=node.executor_threads())
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            # A bounded wait: the Python signal handler runs between two waits.
            executor.spin_once(timeout_sec=0.1)
        if rclpy.ok():
            _drain(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
        # The context was shut down under us: a clean stop.
    except (ParameterError, InvalidParameterValueException,
            InvalidParameterTypeException) as exc:
        rclpy.logging.get_logger('aaco_planner').error(
            f'refusing to start, invalid parameter: {_startup_message(exc)}')
        code = 1
    finally:
        if node is not None:
            node.cancel_all()  # nothing may keep a caller waiting now
            node.quiet()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


if __name__ == '__main__':
    sys.exit(main())
