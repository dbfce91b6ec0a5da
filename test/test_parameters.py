"""The one parameter table: names, groups, coercion, validation, snapshots, shipped files."""

from __future__ import annotations

import math
from pathlib import Path
import re

import pytest

from aaco_planner.core import parameter_docs as D
from aaco_planner.core import parameters as P
from aaco_planner.core import settings as S
from aaco_planner.core.config import CONFIG_FIELDS
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD

REPO = Path(__file__).resolve().parents[1]

ISSUE_NAMES = {
    'alpha', 'beta', 'rho', 'q', 'ant_count', 'max_iterations', 'pruning_k',
    'stagnation_limit', 'tau_base', 'tau_astar', 'elite_weight', 'heuristic', 'w_start',
    'w_goal', 'heuristic_epsilon', 'gamma', 'smoothing', 'robot_radius', 'occupied_threshold',
    'allow_unknown', 'goal_tolerance', 'max_planning_time', 'seed', 'path_resolution',
    'algorithm',
}


def test_table_has_every_name_the_issue_asks_for():
    assert ISSUE_NAMES <= set(P.PARAMETER_BY_NAME)
    assert len(P.PARAMETER_BY_NAME) == len(P.PARAMETERS)


def test_every_core_field_is_one_parameter_with_the_core_range():
    by_field = {spec.core_field: spec for spec in P.PARAMETERS if spec.core_field}
    assert set(by_field) == {f.name for f in CONFIG_FIELDS}
    for field in CONFIG_FIELDS:
        spec = by_field[field.name]
        assert (spec.type, spec.min, spec.max, spec.choices,
                spec.min_exclusive) == (field.type, field.min, field.max,
                                        field.choices, field.min_exclusive), field.name
        assert spec.group == field.group and spec.description == field.description
        if field.name in P.CONFIG_DEFAULT_CHANGES:
            # The node bounds every plan by default (issue 14); PlannerConfig() does not.
            assert field.default == P.CONFIG_DEFAULT_CHANGES[field.name] != spec.default
        else:
            assert spec.default == field.default, field.name
    assert P.CONFIG_DEFAULT_CHANGES == {'max_planning_time_s': 0.0}
    assert P.PARAMETER_BY_NAME['max_planning_time'].default == P.DEFAULT_MAX_PLANNING_TIME_S
    assert PlannerConfig().max_planning_time_s == 0.0


def test_new_node_parameters_have_documented_defaults():
    by_name = P.PARAMETER_BY_NAME
    assert by_name['max_planning_memory_mb'].default == 1024.0
    assert by_name['max_path_poses'].default == 100_000
    assert by_name['planner_threads'].read_only and by_name['planner_threads'].default == 0
    assert by_name['max_queued_plans'].read_only
    assert 'whole plan' in by_name['max_planning_time'].description


@pytest.mark.parametrize('order', [0, 1])
def test_cross_field_rules_do_not_depend_on_the_order_of_a_set(order):
    current = P.default_values()
    # tau_base must stay below tau_astar: [20, 30] is legal as a whole, not one at a time.
    members = [('tau_base', 20.0), ('tau_astar', 30.0)]
    if order:
        members.reverse()
    whole = dict(members)
    for name, value in members:
        assert S.validation_problems_for_set(current, {name: value}, whole) == [], name
        current[name] = value
    assert S.validation_problems(current) == []


def test_a_set_that_breaks_a_rule_refuses_each_member_with_the_same_reason():
    current = P.default_values()
    whole = {'tau_base': 50.0, 'tau_astar': 30.0, 'beta': 'bad'}
    first = S.validation_problems_for_set(current, {'tau_base': 50.0}, whole)
    second = S.validation_problems_for_set(current, {'tau_astar': 30.0}, whole)
    assert first and first == second
    # The badly typed member is refused for its type alone and does not count in the result.
    assert 'beta must be a double' in S.validation_problems_for_set(
        current, {'beta': 'bad'}, whole)[0]


@pytest.mark.parametrize('name, field, unit', [
    ('goal_tolerance', 'goal_tolerance_m', '[m]'),
    ('max_planning_time', 'max_planning_time_s', '[s]'),
    ('robot_radius', None, '[m]'),
    ('path_resolution', None, '[m]'),
])
def test_unitless_names_state_their_unit(name, field, unit):
    spec = P.PARAMETER_BY_NAME[name]
    assert spec.core_field == field
    assert unit in spec.description


def test_topic_names_are_read_only_and_algorithm_values_are_not():
    for spec in P.PARAMETERS:
        if spec.name.endswith(('_topic', '_service')) or spec.name == \
                'map_subscribe_transient_local':
            assert spec.read_only, spec.name
        if spec.name in ISSUE_NAMES:
            assert not spec.read_only, spec.name


def test_defaults_are_valid_and_give_the_core_defaults():
    assert S.validation_problems(P.default_values()) == []
    settings = S.settings_from_values({})
    # The core's defaults, but the node bounds every plan in time (issue 14).
    assert settings.config == PlannerConfig(max_planning_time_s=P.DEFAULT_MAX_PLANNING_TIME_S)
    assert settings.robot_radius_m == P.PARAMETER_BY_NAME['robot_radius'].default
    assert settings.occupied_threshold == DEFAULT_OCCUPIED_THRESHOLD == 65
    assert settings.allow_unknown is False


@pytest.mark.parametrize('name, value, words', [
    ('beta', -1.0, ['beta', '>= 0']),
    ('beta', 21.0, ['beta', '<= 20']),
    ('beta', 'x', ['beta', 'double']),
    ('beta', 5, ['beta', 'double', 'write 5.0']),
    ('alpha', math.nan, ['alpha', 'finite']),
    ('alpha', math.inf, ['alpha', 'finite']),
    ('q', 0.0, ['q', '> 0']),
    ('ant_count', 0, ['ant_count', '>= 1']),
    ('ant_count', 1.5, ['ant_count', 'integer']),
    ('ant_count', True, ['ant_count', 'integer']),
    ('algorithm', 'dijkstra', ['algorithm', 'aaco', 'aco', 'astar']),
    ('heuristic', 3, ['heuristic', 'string']),
    ('allow_unknown', 1, ['allow_unknown', 'bool']),
    ('occupied_threshold', 101, ['occupied_threshold', '<= 100']),
    ('robot_radius', -0.1, ['robot_radius', '>= 0']),
    ('map_topic', '', ['map_topic', 'empty']),
    ('no_such_parameter', 1.0, ['unknown', 'no_such_parameter']),
])
def test_bad_values_are_refused_with_a_reason(name, value, words):
    problem = P.value_problem(name, value)
    assert problem is not None
    for word in words:
        assert word in problem
    assert S.validation_problems({name: value}) != []
    with pytest.raises(ValueError):
        S.settings_from_values({name: value})


def test_range_ends_are_accepted():
    for spec in P.PARAMETERS:
        if spec.type not in (int, float) or spec.min is None:
            continue
        ends = [spec.max] if spec.min_exclusive else [spec.min, spec.max]
        for end in ends:
            value = spec.type(end)
            assert P.value_problem(spec.name, value) is None, (spec.name, value)


@pytest.mark.parametrize('values, words', [
    ({'tau_base': 20.0, 'tau_astar': 10.0}, ['tau_astar', 'tau_base']),
    ({'max_iterations': 5, 'stagnation_limit': 6}, ['stagnation_limit', 'max_iterations']),
])
def test_cross_field_rules_are_checked(values, words):
    problems = S.validation_problems(values)
    assert problems
    for word in words:
        assert word in '; '.join(problems)


def test_valid_cross_field_combination_is_accepted():
    assert S.validation_problems({'tau_base': 20.0, 'tau_astar': 30.0}) == []


def test_snapshot_maps_ros_names_to_core_fields_and_is_immutable():
    settings = S.settings_from_values({'goal_tolerance': 0.7, 'max_planning_time': 2.5,
                                       'beta': 5.0, 'robot_radius': 0.45,
                                       'path_resolution': 0.2})
    assert settings.config.goal_tolerance_m == 0.7
    assert settings.config.max_planning_time_s == 2.5
    assert settings.config.beta == 5.0
    assert settings.robot_radius_m == 0.45
    assert settings.path_resolution_m == 0.2
    assert settings.map_key() == (0.45, 0.0, 3.0, 65, False)
    with pytest.raises(TypeError):
        settings.values['beta'] = 1.0
    with pytest.raises(Exception):
        settings.robot_radius_m = 1.0


def test_descriptors_carry_ranges_choices_and_read_only():
    pytest.importorskip('rcl_interfaces')
    from rcl_interfaces.msg import ParameterType

    from aaco_planner.ros import parameters as R

    beta = R.descriptor(P.PARAMETER_BY_NAME['beta'])
    assert beta.type == ParameterType.PARAMETER_DOUBLE
    assert len(beta.floating_point_range) == 1
    rng = beta.floating_point_range[0]
    assert (rng.from_value, rng.to_value, rng.step) == (0.0, 20.0, 0.0)
    ants = R.descriptor(P.PARAMETER_BY_NAME['ant_count'])
    assert ants.type == ParameterType.PARAMETER_INTEGER
    assert (ants.integer_range[0].from_value, ants.integer_range[0].to_value,
            ants.integer_range[0].step) == (1, 1000, 0)
    algorithm = R.descriptor(P.PARAMETER_BY_NAME['algorithm'])
    assert algorithm.type == ParameterType.PARAMETER_STRING
    assert 'aaco, aco, astar' in algorithm.additional_constraints
    q = R.descriptor(P.PARAMETER_BY_NAME['q'])
    assert '(0,' in q.additional_constraints
    assert R.descriptor(P.PARAMETER_BY_NAME['map_topic']).read_only
    assert not R.descriptor(P.PARAMETER_BY_NAME['beta']).read_only
    assert [name for name, _, _ in R.declarations()] == [s.name for s in P.PARAMETERS]


def _load_params_file(name: str) -> dict:
    yaml = pytest.importorskip('yaml')
    document = yaml.safe_load((REPO / 'config' / name).read_text())
    assert list(document) == ['/aaco_planner']
    return document['/aaco_planner']['ros__parameters']


def test_default_params_file_has_every_default_with_its_type():
    values = _load_params_file('aaco_planner.yaml')
    assert set(values) == set(P.PARAMETER_BY_NAME)
    for name, value in values.items():
        default = P.PARAMETER_BY_NAME[name].default
        assert type(value) is type(default) and value == default, name


def test_default_params_file_is_the_generated_text():
    text = (REPO / 'config' / 'aaco_planner.yaml').read_text()
    assert text == D.defaults_yaml(), (
        'config/aaco_planner.yaml is out of date; regenerate it with '
        'python -m aaco_planner.core.parameter_docs --yaml > config/aaco_planner.yaml')


def test_warehouse_params_file_is_valid_and_typed():
    values = _load_params_file('warehouse.yaml')
    assert values
    for name, value in values.items():
        assert P.value_problem(name, value) is None, name
    assert S.validation_problems(values) == []
    settings = S.settings_from_values(values)
    # Full resolution, and the cost layer on (issue 10's AGV profile).
    assert settings.config.downsample_factor == 1
    assert settings.inflation_radius_m > settings.robot_radius_m
    assert settings.config.cost_weight > 0.0


def test_markdown_table_lists_every_parameter_once_group_by_group():
    table = D.markdown_table()
    rows = [line for line in table.splitlines() if line.startswith('| `')]
    assert [row.split('`')[1] for row in rows] == [spec.name for spec in P.PARAMETERS]
    assert '| `beta` | double | `7.0` | range [0, 20] |' in table
    headings = [line for line in table.splitlines() if line.startswith('### ')]
    assert headings == ['### Algorithm parameters', '### Map parameters',
                        '### Output parameters', '### ROS parameters',
                        '### Paper / ablation parameters']
    # The planner's own knobs come first, the paper's switches last.
    assert table.index('`ant_count`') < table.index('`robot_radius`') \
        < table.index('`map_topic`') < table.index('`w_start`')


def test_docs_parameter_table_matches_the_code():
    text = (REPO / 'docs' / 'parameters.md').read_text()
    start, end = '<!-- parameters:start -->\n', '<!-- parameters:end -->'
    assert start in text and end in text, 'docs/parameters.md lost its parameter table markers'
    section = text[text.index(start) + len(start):text.index(end)]
    assert section == D.markdown_table(), (
        'the docs parameter table differs from the code; paste the output of '
        'python -m aaco_planner.core.parameter_docs between the markers')


# ---------------------------------------------------------------------------
# groups, the generic snapshot, the one coercion

#: The rows of the paper / ablation group (the rule is in aaco_planner.core.parameters).
PAPER_ROWS = ['astar_connectivity', 'astar_init', 'heuristic', 'w_start', 'w_goal',
              'heuristic_epsilon', 'gamma', 'smoothing', 'shortcut', 'deposit_length',
              'los_sample_step', 'region_detour', 'corridor_radius_cells']


def test_every_row_has_a_group_and_the_table_is_in_group_order():
    assert P.GROUPS == ('algorithm', 'map', 'output', 'ros', 'paper / ablation')
    groups = [spec.group for spec in P.PARAMETERS]
    assert set(groups) == set(P.GROUPS)
    assert [P.GROUPS.index(g) for g in groups] == sorted(P.GROUPS.index(g) for g in groups)
    by_group = {group: [s.name for s in P.PARAMETERS if s.group == group] for group in P.GROUPS}
    assert by_group['paper / ablation'] == PAPER_ROWS
    assert by_group['map'] == ['robot_radius', 'inflation_radius', 'cost_scaling_factor',
                               'occupied_threshold', 'allow_unknown']
    assert by_group['output'] == ['path_resolution', 'max_path_poses', 'publish_pheromone']
    # The groups algorithm and paper / ablation are exactly PlannerConfig's fields.
    config_rows = [s for s in P.PARAMETERS if s.group in P.CONFIG_GROUPS]
    assert {s.core_field for s in config_rows} == set(PlannerConfig().as_dict())
    assert all(s.core_field is None for s in P.PARAMETERS if s.group not in P.CONFIG_GROUPS)
    # Every paper preset / ablation value is a paper / ablation row or a colony number.
    from aaco_planner.core.config import PRESETS
    assert set(PRESETS) == {'default', 'paper', 'traditional'}
    for name, values in PRESETS.items():
        for field in values:
            spec = P.PARAMETER_BY_FIELD[field]
            assert spec.group == 'paper / ablation' or field in (
                'algorithm', 'ant_count', 'elite_weight', 'pruning_k', 'stagnation_limit'), \
                (name, field)


def test_snapshot_is_built_from_the_table():
    settings = S.settings_from_values({'robot_radius': 0.45, 'planner_threads': 3,
                                       'map_topic': 'costmap'})
    # The names the node uses.
    for name in ('config', 'robot_radius_m', 'inflation_radius_m', 'cost_scaling_factor',
                 'occupied_threshold', 'allow_unknown', 'path_resolution_m', 'max_path_poses',
                 'max_planning_memory_mb', 'max_map_cells', 'replan_cache_mb',
                 'publish_pheromone', 'values'):
        assert hasattr(settings, name), name
    # Every row that is not a PlannerConfig field is an attribute, under its field name.
    for spec in P.PARAMETERS:
        if spec.core_field is None:
            assert getattr(settings, spec.field) == settings.values[spec.name], spec.name
            assert type(getattr(settings, spec.field)) is spec.type, spec.name
        else:
            assert getattr(settings.config, spec.core_field) == settings.values[spec.name]
    assert settings.planner_threads == 3 and settings.map_topic == 'costmap'
    assert S.MAP_SETTINGS == tuple(s.name for s in P.PARAMETERS if s.group == 'map')
    changed = S.settings_from_values({'robot_radius': 0.45, 'beta': 5.0, 'map_topic': 'x'})
    assert changed.map_key() == settings.map_key()
    for name, value in (('allow_unknown', True), ('occupied_threshold', 99),
                        ('inflation_radius', 0.5), ('cost_scaling_factor', 1.0)):
        other = S.settings_from_values({'robot_radius': 0.45, name: value})
        assert other.map_key() != settings.map_key(), name


def test_planner_config_is_lenient_and_parameter_files_are_strict():
    # PlannerConfig keeps its lossless conversions (the Python API).
    assert PlannerConfig(beta=5).beta == 5.0 and type(PlannerConfig(beta=5).beta) is float
    assert PlannerConfig(ant_count=5.0).ant_count == 5
    for name, value in (('beta', True), ('beta', '5'), ('ant_count', 2.5), ('astar_init', 1)):
        with pytest.raises(InvalidConfigError, match=name):
            PlannerConfig(**{name: value})
    # A parameter file or a ROS set: the same routine, strict.
    beta = P.PARAMETER_BY_NAME['beta']
    assert P.coerce(beta, 5, strict=False) == 5.0
    with pytest.raises(InvalidConfigError, match=r'beta must be a double, got 5 \(write 5.0\)'):
        P.coerce(beta, 5)
    assert P.value_problem('beta', 5) == 'beta must be a double, got 5 (write 5.0)'
    assert P.value_problem('ant_count', 5.0) == 'ant_count must be an integer, got 5.0'
    assert S.validation_problems({'beta': 5}) == ['beta must be a double, got 5 (write 5.0)']


@pytest.mark.parametrize('name, text, value', [
    ('beta', '5', 5.0), ('beta', '2.5', 2.5), ('ant_count', '3', 3), ('ant_count', '3.0', 3),
    ('astar_init', 'False', False), ('allow_unknown', 'true', True),
    ('heuristic', 'goal', 'goal'), ('map_topic', '123', '123'), ('seed', '-1', -1),
])
def test_value_from_text(name, text, value):
    got = P.value_from_text(P.PARAMETER_BY_NAME[name], text)
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize('name, text, words', [
    ('beta', 'high', 'beta must be a number'),
    ('ant_count', '2.5', 'ant_count must be an integer'),
    ('astar_init', '1', 'astar_init must be a bool (true or false)'),
    ('astar_init', 'yes', 'true or false'),
])
def test_value_from_text_refuses(name, text, words):
    with pytest.raises(InvalidConfigError, match=re.escape(words)):
        P.value_from_text(P.PARAMETER_BY_NAME[name], text)


def test_the_generator_runs_as_a_module():
    import subprocess
    import sys
    done = subprocess.run([sys.executable, '-m', 'aaco_planner.core.parameter_docs', '--yaml'],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == D.defaults_yaml()
    bad = subprocess.run([sys.executable, '-m', 'aaco_planner.core.parameter_docs', '--html'],
                         cwd=REPO, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'usage' in bad.stderr
