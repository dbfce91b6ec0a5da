"""
The ``aaco_planner`` node: map in, ``nav_msgs/Path`` out, tuned with ``ros2 param``.

The program's entry is :mod:`aaco_planner.ros.planner_node` (light: it takes
the signals before this module's imports and the kernels' warm-up run); it
calls :func:`prepare` here and :func:`aaco_planner.ros.run.run_node`.

The node converts, calls and publishes.  Its interface (topics, QoS, bounds,
shutdown, parameter sets, the codes a caller sees) is described in
:mod:`aaco_planner.ros.interface`.  It takes maps and start poses, turns
goals and ``make_plan`` calls into requests for the scheduler
(:mod:`aaco_planner.server.scheduler`: queue, workers, supersession,
watchdog), plans each one in :mod:`aaco_planner.ros.requests` and reports it
on ``plan`` and ``/diagnostics`` (:mod:`aaco_planner.ros.diagnostics`).
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core import jit
from aaco_planner.core.result import STATUS_TIMEOUT
from aaco_planner.ros.conversions import same_occupancy_grid
from aaco_planner.ros.diagnostics import diagnostic_array
from aaco_planner.ros.diagnostics import plan_level
from aaco_planner.ros.diagnostics import plan_summary
from aaco_planner.ros.diagnostics import plan_values
from aaco_planner.ros.diagnostics import planner_status
from aaco_planner.ros.diagnostics import planner_values
from aaco_planner.ros.interface import CODES
from aaco_planner.ros.interface import DIAGNOSTIC_NAME
from aaco_planner.ros.interface import diagnostic_name
from aaco_planner.ros.interface import GOAL_DEPTH
from aaco_planner.ros.interface import InvalidRequestError
from aaco_planner.ros.interface import MapSettingsNotAppliedError
from aaco_planner.ros.interface import MemoryBudgetError
from aaco_planner.ros.interface import MAX_REPLY_SPACING_S
from aaco_planner.ros.interface import NoMapError
from aaco_planner.ros.interface import NoStartError
from aaco_planner.ros.interface import OVERRUN_GRACE_S
from aaco_planner.ros.interface import ParameterError
from aaco_planner.ros.interface import PathTooLongError
from aaco_planner.ros.interface import REPLY_SPACING_PER_CALL_S
from aaco_planner.ros.interface import REPLY_SPACING_S
from aaco_planner.ros.interface import SERVICE_DEPTH
from aaco_planner.ros.interface import STATUS_DIAGNOSTIC_NAME
from aaco_planner.ros.interface import STATUS_PERIOD_S
from aaco_planner.ros.interface import WrongFrameError
from aaco_planner.ros.parameter_sets import ParameterPart
from aaco_planner.core.settings import MAP_SETTINGS
from aaco_planner.core.settings import PlannerSettings
from aaco_planner.ros.requests import MapState
from aaco_planner.ros.requests import PlanningPart
from aaco_planner.ros.requests import PlanOutcome
from aaco_planner.ros.requests import PlanRequest
from aaco_planner.ros.tours import TourPart
from aaco_planner.ros.tours import TourRequest
from aaco_planner.server import allocator
from aaco_planner.server.scheduler import GOAL_POSE
from aaco_planner.server.scheduler import MAKE_PLAN
from aaco_planner.server.scheduler import Scheduler

__all__ = ['AacoPlannerNode', 'ParameterError', 'NoMapError', 'NoStartError', 'WrongFrameError',
           'InvalidRequestError', 'MemoryBudgetError', 'PathTooLongError', 'PlanOutcome',
           'DIAGNOSTIC_NAME', 'STATUS_DIAGNOSTIC_NAME', 'CODES', 'prepare']


def _qos(depth: int, transient_local: bool) -> QoSProfile:
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                  else DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


class AacoPlannerNode(ParameterPart, TourPart, PlanningPart, Node):
    """
    The A*-ACO global planner node (see :mod:`aaco_planner.ros.interface`).

    Parameters
    ----------
    node_name : str
        Defaults to ``aaco_planner``.
    announce : bool, optional
        Log "ready" at the end of the construction (:func:`run` logs it
        itself, unless a signal came first).
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``,
        ``context``).

    Raises
    ------
    ParameterError, rclpy.exceptions.InvalidParameterValueException,
    rclpy.exceptions.InvalidParameterTypeException
        If a start-up parameter is invalid.

    """

    def __init__(self, node_name: str = 'aaco_planner', *, announce: bool = True,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._map_lock = threading.Lock()
        self._pose_lock = threading.Lock()
        self._map_state: MapState | None = None
        #: The map state whose first unchanged copy was logged (one line per map, not per copy).
        self._unchanged_map_logged: MapState | None = None
        #: Why the map in use cannot be prepared with some map settings: (message, key, reason).
        self._map_refusal: tuple[OccupancyGrid, tuple, str] | None = None
        self._start_pose: PoseStamped | None = None
        self._rebuild_timer = None
        self._last_summary = 'none yet'
        #: How many nodes of this fully qualified name the graph showed at the last look.
        self._same_name_nodes = 1
        # Set just before the node is destroyed: nothing is logged or published after it.
        self._quiet = threading.Event()
        self._settings: PlannerSettings = self._declare_parameters()
        # Compile (first run on this machine) or load the planning kernels now, so no plan
        # request ever pays for it; requests are only taken once this is done (run() has
        # done it already, where a signal can end it).
        self._kernels_s = jit.warm_up() if _KERNELS_S is None else _KERNELS_S
        values = self._settings.values
        self._scheduler = Scheduler(
            self._plan, self._answer, self._refusal,
            workers=int(values['planner_threads']) or (os.cpu_count() or 1),
            max_queued=int(values['max_queued_plans']), budget_s=self._current_budget_s,
            grace_s=OVERRUN_GRACE_S, reply_spacing_s=REPLY_SPACING_S,
            reply_spacing_per_call_s=REPLY_SPACING_PER_CALL_S,
            reply_readers=self._make_plan_clients, max_reply_spacing_s=MAX_REPLY_SPACING_S,
            after_plan=allocator.release_memory)
        self.context.on_shutdown(self.cancel_all)
        self._create_interfaces()
        self._scheduler.start()
        if announce:
            self.log_ready()

    def _create_interfaces(self) -> None:
        self._map_group = MutuallyExclusiveCallbackGroup()
        self._pose_group = MutuallyExclusiveCallbackGroup()
        # Each make_plan call waits for its own answer: they must run side by side.
        self._service_group = ReentrantCallbackGroup()
        topics = self._settings.values
        self._map_sub = self.create_subscription(
            OccupancyGrid, topics['map_topic'], self._on_map,
            _qos(1, bool(topics['map_subscribe_transient_local'])),
            callback_group=self._map_group)
        self._inflated_pub = self.create_publisher(
            OccupancyGrid, topics['inflated_map_topic'], _qos(1, True))
        self._pheromone_pub = self.create_publisher(
            OccupancyGrid, topics['pheromone_topic'], _qos(1, True))
        self._plan_pub = self.create_publisher(Path, topics['plan_topic'], _qos(1, True))
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        pose_topics = [topics['initial_pose_topic']]
        if topics['pose_topic'] and topics['pose_topic'] != topics['initial_pose_topic']:
            pose_topics.append(topics['pose_topic'])
        self._pose_subs = [self.create_subscription(
            PoseWithCovarianceStamped, topic, self._on_start_pose, 10,
            callback_group=self._pose_group) for topic in pose_topics]
        self._goal_sub = self.create_subscription(
            PoseStamped, topics['goal_topic'], self._on_goal, _qos(GOAL_DEPTH, False),
            callback_group=MutuallyExclusiveCallbackGroup())
        self._service = self.create_service(
            GetPlan, topics['make_plan_service'], self._on_make_plan,
            qos_profile=_qos(SERVICE_DEPTH, False), callback_group=self._service_group)
        self._create_tour_interfaces()
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._publish_status,
                                               callback_group=MutuallyExclusiveCallbackGroup())

    def log_ready(self) -> None:
        """Log that the node is ready: its interfaces and the kernels' load time."""
        self.get_logger().info(
            f'planning kernels ready in {self._kernels_s:.2f} s (cache: '
            f'{jit.CACHE_DIR or "none, compiled at every start"})')
        durability = ('transient local' if self._settings.values['map_subscribe_transient_local']
                      else 'volatile')
        self.get_logger().info(
            f'aaco_planner ready: map on {self._map_sub.topic_name} (reliable, {durability}, '
            f'depth 1), start poses on {", ".join(s.topic_name for s in self._pose_subs)}, '
            f'goals on {self._goal_sub.topic_name}, service '
            f'{self.resolve_service_name(self._service.srv_name)}, '
            f'plans on {self._plan_pub.topic_name} (transient local, depth 1); '
            f'algorithm {self._settings.config.algorithm}, '
            f'robot_radius {self._settings.robot_radius_m} m; {self._scheduler.workers} planning '
            f'workers, up to {self._scheduler.max_queued} requests queued; kernels loaded in '
            f'{self._kernels_s:.2f} s')

    def _make_plan_clients(self) -> int:
        """Return how many clients of make_plan the graph shows (each reads every answer)."""
        service = getattr(self, '_service', None)
        return self.count_clients(service.srv_name) if service is not None else 0

    def executor_threads(self) -> int:
        """Return the executor threads the node needs: one per waiting call, plus spares."""
        # Every accepted make_plan call holds a thread while it waits; 4 more keep maps,
        # poses, parameters, the status timer and a refusal moving.
        return self._scheduler.workers + self._scheduler.max_queued + 4

    @property
    def scheduler(self) -> Scheduler:
        """Return the request queue and its workers."""
        return self._scheduler

    def cancel_all(self, reason: str = 'the node is shutting down') -> None:
        """Stop taking requests; answer the queued ones and stop the running ones (cancelled)."""
        self._scheduler.cancel_all(reason)

    def quiet(self) -> None:
        """From now on nothing is logged or published (the node is being destroyed)."""
        self._quiet.set()

    # ------------------------------------------------------------------
    # Parameters (the rest is ParameterPart's)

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
        try:
            self._map_for(self._settings)
        except MapSettingsNotAppliedError:
            pass  # logged by _map_for; the plans with these settings are refused

    # ------------------------------------------------------------------
    # Map and poses

    def _publish_inflated(self, state: MapState, elapsed_s: float, what: str) -> None:
        grid = state.inflated
        self.get_logger().info(
            f'{what} map {grid.width} x {grid.height} cells at {grid.resolution_m:.4g} m/cell '
            f'in frame {state.frame_id!r}: {100.0 * state.original.blocked.mean():.1f} % '
            f'blocked, {100.0 * grid.blocked.mean():.1f} % after inflation by '
            f'{state.key[0]:g} m ({elapsed_s:.2f} s)')
        self._republish_inflated(state)

    def _republish_inflated(self, state: MapState) -> None:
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

    def _map_for(self, settings: PlannerSettings) -> MapState | None:
        """
        Return the map in use prepared with ``settings``' map rows (None without a map).

        Raises
        ------
        MapSettingsNotAppliedError
            When the map cannot be prepared with them (e.g. over the memory
            budget): no plan runs on a grid of other settings.

        """
        key = settings.map_key()
        # What the refusal depended on: the map rows and what the memory estimate reads.
        attempt = (key, settings.max_planning_memory_mb, settings.config.downsample_factor)
        with self._map_lock:
            state = self._map_state
            if state is None or state.key == key:
                return state
            refusal = self._map_refusal
            if refusal is not None and refusal[0] is state.msg and refusal[1] == attempt:
                raise MapSettingsNotAppliedError(refusal[2])
            started = time.perf_counter()
            try:
                state = self._build_map_state(state.msg, settings)
            except (InvalidMapError, MemoryBudgetError, ValueError, MemoryError) as exc:
                if isinstance(exc, MemoryError):
                    exc = 'out of memory while preparing it'
                reason = (f'the map cannot be prepared with {_map_settings_text(settings)}: '
                          f'{exc}; plans are refused until the map parameters, the budget or '
                          'the map change')
                self._map_refusal = (state.msg, attempt, reason)
                self.get_logger().warning(reason)
                raise MapSettingsNotAppliedError(reason) from None
            self._map_state = state
            self._map_refusal = None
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
    # Requests in, answers out

    def _on_goal(self, msg: PoseStamped) -> None:
        self._scheduler.submit(PlanRequest(GOAL_POSE, goal=msg))

    def _on_make_plan(self, request: GetPlan.Request, response: GetPlan.Response):
        job = PlanRequest(MAKE_PLAN, goal=request.goal, start=request.start,
                          tolerance_m=float(request.tolerance))
        # A worker (or cancel_all on shutdown) answers; the scheduler's watchdog bounds the wait.
        response.plan = self._scheduler.call(job).path
        return response

    def _answer(self, request: PlanRequest, outcome: PlanOutcome) -> None:
        """Report ``outcome`` and publish its Path (the scheduler calls it once per request)."""
        if self._quiet.is_set():
            return
        try:
            wait_s = (request.started or time.perf_counter()) - request.received
            if isinstance(request, TourRequest):
                self._answer_tour(request, outcome, wait_s)
                return
            self._report(outcome, request.snapshot or self._settings, request.source, wait_s)
            if request.source == GOAL_POSE:
                if outcome.code != 'superseded':  # the newer goal's plan answers instead
                    self._plan_pub.publish(outcome.path)
            elif outcome.ok:
                self._plan_pub.publish(outcome.path)
        except Exception as exc:  # noqa: B902 - the caller must get its answer anyway
            if not self._quiet.is_set():
                self.get_logger().error(f'cannot report a plan: {exc!r}')

    def _refusal(self, request: PlanRequest, code: str, reason: str,
                 since: float) -> PlanOutcome:
        return self._failure(None, code, reason, since)

    def _report(self, outcome: PlanOutcome, settings: PlannerSettings, source: str,
                wait_s: float) -> None:
        summary = plan_summary(len(outcome.path.poses), outcome.length_m, outcome.time_s,
                               outcome.result)
        if outcome.ok and outcome.code != STATUS_TIMEOUT:
            self.get_logger().info(f'{source}: plan found: {summary} ({outcome.reason})')
        elif outcome.ok:
            self.get_logger().warning(f'{source}: planning time ran out, returning the best '
                                      f'path so far: {summary} ({outcome.reason})')
        else:
            self.get_logger().warning(f'{source}: no plan ({outcome.code}): {outcome.reason}')
        self._last_summary = f'{source} {outcome.code}: {summary}'
        values = plan_values(code=outcome.code, reason=outcome.reason, source=source,
                             algorithm=settings.config.algorithm, time_s=outcome.time_s,
                             wait_s=wait_s, length_m=outcome.length_m,
                             poses=len(outcome.path.poses), result=outcome.result,
                             map_key=outcome.map_key)
        self._diagnostics_pub.publish(diagnostic_array(
            diagnostic_name(self.get_fully_qualified_name(), 'plan'),
            plan_level(outcome.code, outcome.ok), outcome.reason,
            self.get_fully_qualified_name(), values, self.get_clock().now().to_msg()))

    def _check_same_name(self) -> None:
        """Warn when other nodes with this fully qualified name appear (each serves requests)."""
        try:
            me = (self.get_name(), self.get_namespace())
            count = sum(1 for entry in self.get_node_names_and_namespaces() if entry == me)
        except Exception:  # noqa: B902 - a graph query must not stop the status
            return
        if count > 1 and count != self._same_name_nodes:
            self.get_logger().warning(
                f'{count} nodes named {self.get_fully_qualified_name()} are running: each '
                'takes every goal_pose, make_plan call and parameter set of that name; '
                'rename or stop the others')
        self._same_name_nodes = count

    def _publish_status(self) -> None:
        """Publish the planner's state on /diagnostics (1 Hz, like diagnostic_updater)."""
        if self._quiet.is_set():
            return
        self._check_same_name()
        state = self._scheduler.state()
        level, message = planner_status(state, self._map_state is not None)
        self._diagnostics_pub.publish(diagnostic_array(
            diagnostic_name(self.get_fully_qualified_name(), 'planner'), level, message,
            self.get_fully_qualified_name(),
            planner_values(state, self._last_summary), self.get_clock().now().to_msg()))


def _map_settings_text(settings: PlannerSettings) -> str:
    """Return the map rows of ``settings`` as a log line names them."""
    return ', '.join(f'{name} = {settings.values[name]!r}' for name in MAP_SETTINGS)


#: How long the warm-up of :func:`prepare` took [s] (None before it ran).
_KERNELS_S: float | None = None


def prepare() -> None:
    """Do the program's slow start-up work: tune the allocator, compile or load the kernels."""
    global _KERNELS_S
    allocator.tune()
    _KERNELS_S = jit.warm_up()
