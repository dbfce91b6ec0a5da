"""
The node's ``/diagnostics``: the status of each plan and the planner's state at 1 Hz.

The key/value pairs are built from plain values (:func:`plan_values`,
:func:`planner_values`); :func:`diagnostic_array` wraps them into the
message.  The keys, names, levels and messages are part of the interface
(README "ROS interface"; ``send_goal`` and the tests read them).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue

from aaco_planner.core.result import objective_values
from aaco_planner.core.result import PlanResult
from aaco_planner.core.settings import MAP_SETTINGS
from aaco_planner.server.scheduler import SchedulerState

__all__ = ['diagnostic_array', 'plan_level', 'plan_summary', 'plan_values', 'planner_status',
           'planner_values']

_BEST_FROM = {'astar': 'the guide (A*)', 'colony': 'the colony',
              'last_plan': 'the last plan to this goal'}


def plan_summary(poses: int, length_m: float, time_s: float, result: PlanResult | None) -> str:
    """Return the one-line summary of a plan that its log line and ``last_plan`` show."""
    if result is not None:
        best = _BEST_FROM.get(result.source, result.source)
        search = (f'{result.iterations_run} colony iterations run, best from {best} '
                  f'(iteration {result.iterations}), {result.ants_arrived} of '
                  f'{result.ants_total} ants arrived'
                  + (', reused the cached state of the goal' if result.reused else ''))
    else:
        search = 'no search'
    return f'{poses} poses, {length_m:.2f} m, {time_s:.3f} s, {search}'


def plan_level(code: str, has_path: bool) -> bytes:
    """
    Return the level of a plan's status.

    OK for a path, WARN for a timeout or a refused request (the request's
    warning, not an error state of the planner), ERROR only for an internal
    error.
    """
    if has_path and code != 'timeout':
        return DiagnosticStatus.OK
    if code == 'internal_error':
        return DiagnosticStatus.ERROR
    return DiagnosticStatus.WARN


def plan_values(*, code: str, reason: str, source: str, algorithm: str, time_s: float,
                wait_s: float, length_m: float, poses: int,
                result: PlanResult | None, map_key: tuple | None = None) -> dict[str, str]:
    """
    Return the key/value pairs of a plan's status (``aaco_planner: plan``), in order.

    ``map_key`` is the map settings of the grid the path was planned on (the
    values of :data:`~aaco_planner.core.settings.MAP_SETTINGS`, in order):
    they are reported as ``grid_<parameter name>`` (``nan`` without a plan).
    """
    grid = dict(zip(MAP_SETTINGS, map_key)) if map_key is not None else {}
    return {
        'status': code,
        'reason': reason,
        'request': source,
        'algorithm': algorithm,
        'planning_time_s': f'{time_s:.6f}',
        'queue_wait_s': f'{wait_s:.6f}',
        **{name: f'{getattr(result, name):.6f}' if result is not None else '0'
           for name in ('time_field_s', 'time_astar_s', 'time_colony_s', 'time_smoothing_s')},
        'length_m': f'{length_m:.6f}',
        'poses': str(poses),
        'iterations': str(result.iterations if result is not None else 0),
        'iterations_run': str(result.iterations_run if result is not None else 0),
        'dead_ants': str(result.dead_ants if result is not None else 0),
        'ants_total': str(result.ants_total if result is not None else 0),
        'ants_arrived': str(result.ants_arrived if result is not None else 0),
        'source': result.source if result is not None else '',
        'reused': str(bool(result is not None and result.reused)).lower(),
        **{name: _number_text(value) for name, value in objective_values(result).items()},
        **{f'grid_{name}': _setting_text(grid[name]) if name in grid else 'nan'
           for name in MAP_SETTINGS},
    }


def planner_status(state: SchedulerState, has_map: bool) -> tuple[bytes, str]:
    """Return the level and message of the planner's status (``aaco_planner: planner``)."""
    message = f'{state.running} of {state.workers} workers busy, {state.queued} queued'
    if not has_map:
        return DiagnosticStatus.WARN, f'no map yet; {message}'
    return DiagnosticStatus.OK, message


def planner_values(state: SchedulerState, last_plan: str) -> dict[str, str]:
    """Return the key/value pairs of the planner's status, in order."""
    return {'queue_length': str(state.queued), 'max_queued_plans': str(state.max_queued),
            'busy_workers': str(state.running), 'workers': str(state.workers),
            'plans_served': str(state.served), 'plans_refused': str(state.refused),
            'last_plan': last_plan}


def diagnostic_array(name: str, level: bytes, message: str, hardware_id: str,
                     values: dict[str, str], stamp) -> DiagnosticArray:
    """
    Return a DiagnosticArray of one status.

    Parameters
    ----------
    name, level, message, hardware_id
        The ``DiagnosticStatus`` fields.
    values : dict of str to str
        Its key/value pairs, in order.
    stamp : builtin_interfaces.msg.Time
        The header stamp.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray

    """
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array


def _setting_text(value) -> str:
    """Return a map setting as diagnostics give it: ``0.5``, ``65``, ``true``."""
    if isinstance(value, bool):
        return str(value).lower()
    return f'{value:g}' if isinstance(value, float) else str(value)


def _number_text(value: float) -> str:
    """Return a diagnostics value: six decimals, or 'nan' when not known."""
    return f'{value:.6f}' if math.isfinite(value) else 'nan'
