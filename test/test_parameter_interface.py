"""
The node's parameter interface, pinned: what a ROS user sees must not change.

Every one of the 60 parameters (56 at 1bfda92, four added for tours) with its type, default,
range or choices, strict lower bound, read-only flag, whether an empty string is allowed, and
the ``additional_constraints`` text of its descriptor.  The first 56 rows were taken at
1bfda92 (generated from that commit's ``aaco_planner.ros.parameters.PARAMETERS`` and
``declarations()``) and are literal data, so a change to the table that changes the
interface fails here, whatever the table looks like.
"""

from __future__ import annotations

import math

import pytest

from aaco_planner.core.parameters import PARAMETER_BY_NAME
from aaco_planner.core.parameters import value_problem

#: (name, type, default, min, max, choices, min_exclusive, read_only, allow_empty,
#:  additional_constraints), as at 1bfda92.
INTERFACE = [
    ('algorithm', str, 'aaco', None, None, ('aaco', 'aco', 'astar'), False, False, True,
     'one of: aaco, aco, astar'),
    ('alpha', float, 1.0, 0.0, 10.0, None, False, False, True,
     'range [0, 10]'),
    ('beta', float, 7.0, 0.0, 20.0, None, False, False, True,
     'range [0, 20]'),
    ('rho', float, 0.9, 0.0, 1.0, None, False, False, True,
     'range [0, 1]'),
    ('q', float, 1.0, 0.0, 1000000.0, None, True, False, True,
     'range (0, 1e+06]'),
    ('ant_count', int, 20, 1, 1000, None, False, False, True,
     'range [1, 1000]'),
    ('max_iterations', int, 100, 1, 10000, None, False, False, True,
     'range [1, 10000]'),
    ('astar_connectivity', int, 16, 8, 16, None, False, False, True,
     'range [8, 16]'),
    ('astar_init', bool, True, None, None, None, False, False, True,
     ''),
    ('tau_base', float, 2.0, 0.0, 1000000.0, None, True, False, True,
     'range (0, 1e+06]'),
    ('tau_astar', float, 15.0, 0.0, 1000000.0, None, True, False, True,
     'range (0, 1e+06]'),
    ('heuristic', str, 'detour', None, None,
     ('goal', 'bidirectional', 'bidirectional_enhanced', 'detour'), False, False, True,
     'one of: goal, bidirectional, bidirectional_enhanced, detour'),
    ('w_start', float, 0.1, 0.0, 100.0, None, False, False, True,
     'range [0, 100]'),
    ('w_goal', float, 1.0, 0.0, 100.0, None, False, False, True,
     'range [0, 100]'),
    ('heuristic_epsilon', float, 1.0, 0.0, 1000000.0, None, False, False, True,
     'range [0, 1e+06]'),
    ('gamma', float, 3.0, 0.0, 10.0, None, True, False, True,
     'range (0, 10]'),
    ('elite_weight', float, 2.0, 0.0, 1000.0, None, False, False, True,
     'range [0, 1000]'),
    ('pruning_k', int, 5, 1, 8, None, False, False, True,
     'range [1, 8]'),
    ('stagnation_limit', int, 3, 0, 10000, None, False, False, True,
     'range [0, 10000]'),
    ('smoothing', str, 'exact', None, None, ('exact', 'sampled', 'none'), False, False, True,
     'one of: exact, sampled, none'),
    ('shortcut', str, 'optimal', None, None, ('greedy', 'optimal'), False, False, True,
     'one of: greedy, optimal'),
    ('deposit_length', str, 'raw', None, None, ('raw', 'smoothed'), False, False, True,
     'one of: raw, smoothed'),
    ('los_sample_step', float, 0.5, 0.01, 10.0, None, False, False, True,
     'range [0.01, 10]'),
    ('goal_tolerance', float, 0.5, 0.0, 1000.0, None, False, False, True,
     'range [0, 1000]'),
    ('start_escape', float, 0.5, 0.0, 1000.0, None, False, False, True,
     'range [0, 1000]'),
    ('max_planning_time', float, 5.0, 0.0, 3600.0, None, False, False, True,
     'range [0, 3600]'),
    ('seed', int, -1, -1, 2147483647, None, False, False, True,
     'range [-1, 2147483647]'),
    ('downsample_factor', int, 1, 1, 15, None, False, False, True,
     'range [1, 15]'),
    ('warm_start', bool, False, None, None, None, False, False, True,
     ''),
    ('replan_iterations', int, 0, 0, 10000, None, False, False, True,
     'range [0, 10000]'),
    ('region_detour', float, 0.1, 0.0, 100.0, None, False, False, True,
     'range [0, 100]'),
    ('cost_weight', float, 0.0, 0.0, 1000.0, None, False, False, True,
     'range [0, 1000]'),
    ('turn_weight', float, 0.0, 0.0, 1000.0, None, False, False, True,
     'range [0, 1000]'),
    ('corridor_radius_cells', int, 0, 0, 100000, None, False, False, True,
     'range [0, 100000]'),
    ('robot_radius', float, 0.3, 0.0, 10.0, None, False, False, True,
     'range [0, 10]'),
    ('inflation_radius', float, 0.0, 0.0, 10.0, None, False, False, True,
     'range [0, 10]'),
    ('cost_scaling_factor', float, 3.0, 0.0, 100.0, None, False, False, True,
     'range [0, 100]'),
    ('occupied_threshold', int, 65, 1, 100, None, False, False, True,
     'range [1, 100]'),
    ('allow_unknown', bool, False, None, None, None, False, False, True,
     ''),
    ('path_resolution', float, 0.0, 0.0, 100.0, None, False, False, True,
     'range [0, 100]'),
    ('max_path_poses', int, 100000, 2, 10000000, None, False, False, True,
     'range [2, 10000000]'),
    ('max_planning_memory_mb', float, 1024.0, 1.0, 1000000.0, None, False, False, True,
     'range [1, 1e+06]'),
    ('replan_cache_mb', float, 200.0, 0.0, 100000.0, None, False, True, True,
     'range [0, 100000]; read-only (set at start-up)'),
    ('planner_threads', int, 0, 0, 64, None, False, True, True,
     'range [0, 64]; read-only (set at start-up)'),
    ('max_queued_plans', int, 16, 0, 1000, None, False, True, True,
     'range [0, 1000]; read-only (set at start-up)'),
    ('publish_pheromone', bool, False, None, None, None, False, False, True,
     ''),
    ('max_map_cells', int, 64000000, 1, 2147483647, None, False, True, True,
     'range [1, 2147483647]; read-only (set at start-up)'),
    ('map_subscribe_transient_local', bool, True, None, None, None, False, True, True,
     'read-only (set at start-up)'),
    ('map_topic', str, 'map', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('initial_pose_topic', str, 'initialpose', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('pose_topic', str, '', None, None, None, False, True, True,
     'read-only (set at start-up)'),
    ('goal_topic', str, 'goal_pose', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('plan_topic', str, 'plan', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('inflated_map_topic', str, 'inflated_map', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('pheromone_topic', str, 'pheromone_map', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('make_plan_service', str, 'make_plan', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
]

#: The rows the tours (issue 22) added after 1bfda92, pinned the same way.
INTERFACE += [
    ('tour_exact_limit', int, 12, 0, 16, None, False, False, True,
     'range [0, 16]'),
    ('max_tour_stops', int, 100, 1, 1000, None, False, False, True,
     'range [1, 1000]'),
    ('tour_topic', str, 'tour_stops', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
    ('tour_order_topic', str, 'tour_order', None, None, None, False, True, False,
     'not empty; read-only (set at start-up)'),
]

BY_NAME = {row[0]: row for row in INTERFACE}
_ROS_TYPES = {bool: 'PARAMETER_BOOL', int: 'PARAMETER_INTEGER', float: 'PARAMETER_DOUBLE',
              str: 'PARAMETER_STRING'}


def test_there_are_60_parameters_with_these_names():
    assert len(INTERFACE) == len(BY_NAME) == 60
    assert set(PARAMETER_BY_NAME) == set(BY_NAME)
    assert len(PARAMETER_BY_NAME) == 60


@pytest.mark.parametrize('row', INTERFACE, ids=lambda row: row[0])
def test_table_row_is_as_at_1bfda92(row):
    name, kind, default, low, high, choices, min_exclusive, read_only, allow_empty, _ = row
    spec = PARAMETER_BY_NAME[name]
    assert spec.type is kind
    assert type(spec.default) is kind and spec.default == default
    assert (spec.min, spec.max, spec.choices) == (low, high, choices)
    assert spec.min_exclusive is min_exclusive
    assert spec.read_only is read_only
    assert spec.allow_empty is allow_empty


@pytest.mark.parametrize('row', INTERFACE, ids=lambda row: row[0])
def test_declaration_is_as_at_1bfda92(row):
    pytest.importorskip('rcl_interfaces')
    from rcl_interfaces.msg import ParameterType

    from aaco_planner.ros import parameters as ros_parameters

    name, kind, default, low, high, _, _, read_only, _, constraints = row
    declared = {entry[0]: entry for entry in ros_parameters.declarations()}
    _, declared_default, descriptor = declared[name]
    assert type(declared_default) is kind and declared_default == default
    assert descriptor.name == name
    assert descriptor.type == getattr(ParameterType, _ROS_TYPES[kind])
    assert descriptor.read_only is read_only
    assert descriptor.additional_constraints == constraints
    assert descriptor.description
    ranges = [(r.from_value, r.to_value, r.step) for r in descriptor.floating_point_range]
    integer_ranges = [(r.from_value, r.to_value, r.step) for r in descriptor.integer_range]
    if kind is float and low is not None:
        assert ranges == [(low, high, 0.0)] and integer_ranges == []
    elif kind is int and low is not None:
        assert integer_ranges == [(low, high, 0)] and ranges == []
    else:
        assert ranges == integer_ranges == []


_WRONG_TYPES = {
    bool: [1, 0, 'true', 1.0],
    int: [1.0, 2.5, True, '3'],
    float: [1, True, '1.0'],
    str: [1, 1.0, True],
}


@pytest.mark.parametrize('row', INTERFACE, ids=lambda row: row[0])
def test_types_are_strict_and_ranges_as_at_1bfda92(row):
    name, kind, default, low, high, choices, min_exclusive, _, allow_empty, _ = row
    assert value_problem(name, default) is None
    for wrong in _WRONG_TYPES[kind]:
        assert value_problem(name, wrong) is not None, (name, wrong)
    if low is not None:
        assert value_problem(name, kind(high)) is None
        above = high + 1 if kind is int else high * (1 + 1e-9) + 1e-9
        assert value_problem(name, kind(above)) is not None
        if min_exclusive:
            assert value_problem(name, kind(low)) is not None
        else:
            assert value_problem(name, kind(low)) is None
        below = low - 1 if kind is int else low - 1e-9
        assert value_problem(name, kind(below)) is not None
    if kind is float:
        for value in (math.nan, math.inf):
            assert value_problem(name, value) is not None
    if choices is not None:
        for choice in choices:
            assert value_problem(name, choice) is None
        assert value_problem(name, choices[0] + '_x') is not None
    if kind is str and choices is None:
        assert (value_problem(name, '') is None) is allow_empty
