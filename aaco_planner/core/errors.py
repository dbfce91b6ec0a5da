"""
Typed planning errors.

Every failure the core can report is a :class:`PlanningError` subclass with a
stable ``code`` (the ROS layer puts it in logs and ``/diagnostics``) and a
message that names the offending values.
"""

from __future__ import annotations

__all__ = [
    'PlanningError',
    'InvalidMapError',
    'InvalidConfigError',
    'StartOutsideMapError',
    'GoalOutsideMapError',
    'StartOccupiedError',
    'GoalOccupiedError',
    'NoPathError',
    'PlanningCancelledError',
    'PlanningTimeoutError',
]


class PlanningError(Exception):
    """Base class of every error the planning core raises on purpose."""

    code = 'planning_error'


class InvalidMapError(PlanningError, ValueError):
    """The map is malformed (shape, resolution, origin, values, size)."""

    code = 'invalid_map'


class InvalidConfigError(PlanningError, ValueError):
    """A configuration value is out of range or breaks a cross-field rule."""

    code = 'invalid_config'


class StartOutsideMapError(PlanningError):
    """The start lies outside the map."""

    code = 'start_outside_map'


class GoalOutsideMapError(PlanningError):
    """The goal lies outside the map."""

    code = 'goal_outside_map'


class StartOccupiedError(PlanningError):
    """The start is blocked and no free cell lies within the escape radius."""

    code = 'start_occupied'


class GoalOccupiedError(PlanningError):
    """The goal is blocked and no free cell lies within the goal tolerance."""

    code = 'goal_occupied'


class NoPathError(PlanningError):
    """No collision-free path connects start and goal."""

    code = 'no_path'


class PlanningCancelledError(PlanningError):
    """The caller's ``should_stop`` asked the plan to stop (e.g. the node is shutting down)."""

    code = 'cancelled'


class PlanningTimeoutError(PlanningError):
    """``max_planning_time_s`` ran out before any collision-free path was found."""

    code = 'timeout'
