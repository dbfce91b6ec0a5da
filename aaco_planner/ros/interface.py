"""
The ROS interface of the ``aaco_planner`` node: topics, QoS, bounds and the codes a caller sees.

Interface (names are the defaults of the read-only topic parameters):

* ``map`` (``nav_msgs/OccupancyGrid``, reliable, transient local, depth 1;
  volatile when ``map_subscribe_transient_local`` is false).  Each map is
  validated, converted, inflated by ``robot_radius`` once and cached; a bad map
  is refused with a logged reason and the previous one stays in use.  Refused:
  an empty ``header.frame_id``; a resolution outside 0.1 mm .. 1 km or corners
  beyond 10 000 km; more than ``max_map_cells``; a map whose planning memory
  estimate (:mod:`aaco_planner.core.budget`, from the inflated grid's free cells) exceeds
  ``max_planning_memory_mb``.  A change of a map parameter re-inflates the map
  in use; when it cannot be applied, plans are refused with
  ``map_settings_not_applied`` (never planned on the old grid).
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
  status ``aaco_planner: plan`` (``robot1/aaco_planner: plan`` in namespace
  ``/robot1``: the node's fully qualified name) (level OK, WARN for a timeout or a refused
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
listed in :data:`CODES`; the node's own refusals are the :class:`PlanningError`
subclasses below (the core raises the others).
"""

from __future__ import annotations

# The request errors are the core's (the request path raises them); named here with the
# node's own, for the node's earlier users.
from aaco_planner.core.errors import InvalidRequestError
from aaco_planner.core.errors import MemoryBudgetError
from aaco_planner.core.errors import PathTooLongError
from aaco_planner.core.errors import PlanningError
from aaco_planner.core.errors import StartEqualsGoalError

__all__ = ['CODES', 'DIAGNOSTIC_NAME', 'STATUS_DIAGNOSTIC_NAME', 'diagnostic_name',
           'ParameterError', 'NoMapError',
           'NoStartError', 'WrongFrameError', 'MapSettingsNotAppliedError', 'StartEqualsGoalError',
           'InvalidRequestError', 'MemoryBudgetError', 'PathTooLongError']

#: ``DiagnosticStatus.name`` of the per-plan diagnostics (of a node ``/aaco_planner``; see
#: :func:`diagnostic_name`).
DIAGNOSTIC_NAME = 'aaco_planner: plan'
#: ``DiagnosticStatus.name`` of the planner's state, published at 1 Hz (likewise).
STATUS_DIAGNOSTIC_NAME = 'aaco_planner: planner'


def diagnostic_name(fully_qualified_name: str, status: str) -> str:
    """
    Return the name of a ``/diagnostics`` status of the node: ``<namespace/node>: <status>``.

    Examples
    --------
    >>> diagnostic_name('/aaco_planner', 'plan') == DIAGNOSTIC_NAME
    True
    >>> diagnostic_name('/robot1/aaco_planner', 'planner')
    'robot1/aaco_planner: planner'

    """
    return f'{fully_qualified_name.lstrip("/")}: {status}'


#: How often the planner's state goes out on /diagnostics [s].
STATUS_PERIOD_S = 1.0
#: Depth of the make_plan service queue: deeper than any burst the queue refuses.
SERVICE_DEPTH = 1000
#: How far a plan may overrun max_planning_time before its caller is answered anyway [s].
OVERRUN_GRACE_S = 0.3
#: Least time between two make_plan answers [s] (see the scheduler's reply pacing): at most
#: 100 answers per second, far above what the planner serves.
REPLY_SPACING_S = 0.01
#: Least time between two make_plan answers per client of the service (or waiting call) [s]:
#: every client's reply reader takes every answer (Fast DDS), so with 20 clients the answers
#: leave 0.1 s apart, 10 of them (a default reader's depth) in 1 s: time for a client starved
#: of CPU by the others and the planning workers to take its own (50 ms lost 1 of 200).
REPLY_SPACING_PER_CALL_S = 0.005
#: The most the per-client spacing reaches [s]: 20 refusals still leave within 2 s.
MAX_REPLY_SPACING_S = 0.1
#: Depth of the goal_pose subscription (each goal is taken at once; the newest supersedes).
GOAL_DEPTH = 100
#: On SIGINT/SIGTERM: how long running plans get to stop before their callers are answered
#: anyway, and how long the answers get to leave [s] (the exit comes within 1 s).
STOP_WAIT_S = 0.5
ANSWER_WAIT_S = 0.3
#: ... and at most this long when many paced answers are still to leave [s].
MAX_ANSWER_WAIT_S = 1.0


#: Every code a caller can see, with its meaning (the README copies this list).
CODES = {
    'success': 'a path (the Path is not empty)',
    'timeout': 'max_planning_time ran out: the best path so far, or an empty plan if none yet',
    'busy': 'the queue is full (max_queued_plans): refused at once, ask again later',
    'superseded': 'goal_pose and tours only: a newer goal_pose or tour replaced this one '
                  'before it finished',
    'cancelled': 'the node is shutting down (SIGINT/SIGTERM)',
    'memory_budget': 'the plan would need more than max_planning_memory_mb (estimate given)',
    'path_too_long': 'the path has more waypoints than max_path_poses',
    'map_settings_not_applied': 'the map cannot be prepared with the current map parameters '
                                '(robot_radius, inflation_radius, cost_scaling_factor, '
                                'occupied_threshold, allow_unknown): the reason says why (e.g. '
                                'the memory budget); no plan runs on a grid of other settings',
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
    'too_many_stops': 'a tour has more stops than max_tour_stops',
    'stop_outside_map': 'a tour stop lies outside the map (every bad stop is named)',
    'stop_occupied': 'a tour stop is blocked and no free cell lies within the goal tolerance',
    'stop_unreachable': 'a tour stop is not connected to the start on the inflated map',
    'no_ant_arrived': 'algorithm aco only: no ant of the colony reached the goal; the goal may '
                      'still be reachable (more ants or iterations, or aaco)',
    'invalid_config': 'the parameters of the request break a rule (should not happen: the '
                      'node validates every set)',
    'internal_error': 'a bug: logged with its traceback (diagnostics level ERROR)',
}


class ParameterError(ValueError):
    """The start-up parameters break a rule (the node refuses to start)."""


class NoMapError(PlanningError):
    """No valid map has been received yet."""

    code = 'no_map'


class MapSettingsNotAppliedError(PlanningError):
    """The map cannot be prepared with the map parameters in force (never a fallback grid)."""

    code = 'map_settings_not_applied'


class NoStartError(PlanningError):
    """The request needs the latest start pose and none has been received."""

    code = 'no_start'


class WrongFrameError(PlanningError):
    """A pose is not in the map's frame (there is no TF lookup)."""

    code = 'wrong_frame'
