"""
The planning core: numpy, numba and the standard library only, no ROS.

Typical use::

    from aaco_planner.core import GridMap, PlannerConfig, inflate, plan
    grid = inflate(GridMap.from_occupancy(data, w, h, 0.05), robot_radius_m=0.3)
    result = plan(grid, start_cell=(row, col), goal_cell=(row, col),
                  config=PlannerConfig(seed=1))
"""

from .config import CONFIG_FIELDS, PlannerConfig, PRESETS, validation_problems
from .errors import (GoalOccupiedError, GoalOutsideMapError, InvalidConfigError,
                     InvalidMapError, InvalidRequestError, MemoryBudgetError, NoPathError,
                     PathTooLongError, PlanningCancelledError, PlanningError,
                     PlanningTimeoutError, StartEqualsGoalError, StartOccupiedError,
                     StartOutsideMapError)
from .grid import DEFAULT_MAX_MAP_CELLS, GridMap
from .result import PlanResult, STATUS_SUCCESS, STATUS_TIMEOUT

__all__ = [
    'CONFIG_FIELDS', 'PlannerConfig', 'PRESETS', 'validation_problems',
    'GoalOccupiedError', 'GoalOutsideMapError', 'InvalidConfigError', 'InvalidMapError',
    'InvalidRequestError', 'MemoryBudgetError', 'NoPathError', 'PathTooLongError',
    'PlanningCancelledError', 'PlanningError', 'PlanningTimeoutError', 'StartEqualsGoalError',
    'StartOccupiedError',
    'StartOutsideMapError',
    'DEFAULT_MAX_MAP_CELLS', 'GridMap', 'PlanResult', 'STATUS_SUCCESS', 'STATUS_TIMEOUT',
]

from .inflation import inflate, inflate_mask, planning_grid  # noqa: E402
from .line_of_sight import segment_is_clear, segments_clear, segments_clear_sampled  # noqa: E402
from .astar import astar, path_length  # noqa: E402
from .smoothing import path_is_clear, smooth_path  # noqa: E402
from .planner import nearest_free_cell, plan, Planner  # noqa: E402
from .request import plan_request, prepare_map, PreparedMap, RequestOutcome  # noqa: E402

__all__ += ['inflate', 'inflate_mask', 'planning_grid', 'segment_is_clear', 'segments_clear',
            'segments_clear_sampled', 'astar', 'path_length', 'path_is_clear', 'smooth_path',
            'nearest_free_cell', 'plan', 'Planner', 'plan_request', 'prepare_map', 'PreparedMap',
            'RequestOutcome']
