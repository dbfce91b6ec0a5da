"""
The node's parameters: one table for declaration, validation and the docs.

:data:`PARAMETERS` lists every ROS parameter of ``aaco_planner``.  The
algorithm entries are built from :data:`aaco_planner.core.config.CONFIG_FIELDS`
(so the ranges can never drift from the core); ``core_field`` names the
:class:`~aaco_planner.core.config.PlannerConfig` field a parameter feeds when
the ROS name differs (ROS names drop the unit suffix, the description states
the unit).  The ROS-only entries (inflation, map interpretation, output and
topic names) follow.

The same table gives

* :func:`declarations`: the ``(name, default, ParameterDescriptor)`` list for
  ``Node.declare_parameters`` with ``FloatingPointRange``/``IntegerRange``
  (``step`` 0) and the choices or strict bounds in ``additional_constraints``;
* :func:`value_problem` and :func:`validation_problems`: per-value and
  whole-set checks (types, finiteness, ranges, choices and the core's
  cross-field rules), used by the node's on-set callback;
* :func:`settings_from_values`: the immutable :class:`PlannerSettings`
  snapshot a plan runs with;
* :func:`markdown_table`: the README's parameter list
  (``python -m aaco_planner.ros.parameters`` prints it);
* :func:`defaults_yaml`: ``config/aaco_planner.yaml``
  (``python -m aaco_planner.ros.parameters --yaml`` prints it).

Types are strict, as rclpy's are: a double parameter needs a double value, so
write ``beta: 5.0`` (not ``5``) in YAML and ``ros2 param set /aaco_planner
beta 5.0``.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
from typing import Any, Mapping, NamedTuple

from aaco_planner.core.config import CONFIG_FIELDS
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.config import range_problem
from aaco_planner.core.config import validation_problems as core_validation_problems
from aaco_planner.core.grid import DEFAULT_MAX_MAP_CELLS

__all__ = ['ParameterSpec', 'PARAMETERS', 'PARAMETER_BY_NAME', 'PlannerSettings',
           'MAP_SETTINGS', 'declarations', 'descriptor', 'value_problem',
           'validation_problems', 'validation_problems_for_set', 'settings_from_values',
           'default_values', 'markdown_table', 'defaults_yaml', 'DEFAULT_MAX_PLANNING_TIME_S',
           'DEFAULT_MAX_PLANNING_MEMORY_MB', 'DEFAULT_MAX_PATH_POSES']


class ParameterSpec(NamedTuple):
    """One ROS parameter: name, type, default, meaning, range and mutability."""

    name: str
    type: type
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    #: True when ``min`` itself is not allowed (a strict lower bound).
    min_exclusive: bool = False
    #: Read-only parameters can only be set at start-up.
    read_only: bool = False
    #: The PlannerConfig field this parameter feeds, or None for ROS-only ones.
    core_field: str | None = None
    #: True when an empty string is allowed (string parameters only).
    allow_empty: bool = True


#: Core fields whose ROS name drops the unit suffix.
#: The node's default time budget of a plan [s]: a robot waits at most this long for a path.
DEFAULT_MAX_PLANNING_TIME_S = 5.0
#: Default memory budget of one plan [MiB]: fits a small robot computer (2-4 GB RAM).
DEFAULT_MAX_PLANNING_MEMORY_MB = 1024.0
#: Default cap on the poses of a published Path.
DEFAULT_MAX_PATH_POSES = 100_000

_ROS_NAME_OF_CORE_FIELD = {
    'goal_tolerance_m': 'goal_tolerance',
    'start_escape_m': 'start_escape',
    'max_planning_time_s': 'max_planning_time',
}


#: ROS defaults and meanings that differ from the core's (the node bounds every plan).
_ROS_OVERRIDES = {
    'max_planning_time_s': dict(
        default=DEFAULT_MAX_PLANNING_TIME_S,
        description='time budget of the whole plan [s], every stage included, measured from '
                    'the moment a worker starts it; a change applies to running plans too; '
                    'when it runs out the best path so far is returned (status timeout), or '
                    'an empty plan with code timeout if none was found yet; 0 is no budget'),
}


def _core_parameters() -> tuple[ParameterSpec, ...]:
    specs = []
    for field in CONFIG_FIELDS:
        override = _ROS_OVERRIDES.get(field.name, {})
        specs.append(ParameterSpec(
            name=_ROS_NAME_OF_CORE_FIELD.get(field.name, field.name),
            type=field.type, default=override.get('default', field.default),
            description=override.get('description', field.description),
            min=field.min, max=field.max, choices=field.choices,
            min_exclusive=field.min_exclusive, read_only=False, core_field=field.name))
    return tuple(specs)


_ROS_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('robot_radius', float, 0.3,
                  'obstacles are inflated by this radius before planning (a cell is blocked '
                  'when its centre lies within the radius of an obstacle cell centre) [m]',
                  0.0, 10.0),
    ParameterSpec('inflation_radius', float, 0.0,
                  'cost layer (Nav2\'s inflation layer): cells between robot_radius and this '
                  'distance from an obstacle cost exp(-cost_scaling_factor (d - robot_radius)); '
                  'used with cost_weight > 0; at most robot_radius is no gradient [m]',
                  0.0, 10.0),
    ParameterSpec('cost_scaling_factor', float, 3.0,
                  'decay of the inflation cost with distance (Nav2\'s name) [1/m]', 0.0, 100.0),
    ParameterSpec('occupied_threshold', int, 65,
                  'OccupancyGrid values >= this are obstacles (0..100 scale)', 1, 100),
    ParameterSpec('allow_unknown', bool, False,
                  'plan through unknown (-1) cells; when false they are obstacles'),
    ParameterSpec('path_resolution', float, 0.0,
                  'spacing of the poses of the published Path [m]; 0 is the map resolution',
                  0.0, 100.0),
    ParameterSpec('max_path_poses', int, DEFAULT_MAX_PATH_POSES,
                  'most poses of a published Path: when path_resolution would give more, the '
                  'spacing is widened to fit (logged, and noted in the reason)', 2, 10_000_000),
    ParameterSpec('max_planning_memory_mb', float, DEFAULT_MAX_PLANNING_MEMORY_MB,
                  'memory budget of one plan [MiB] (estimated up front: the map\'s node graph '
                  'plus the plan\'s own arrays); a map or request over it is refused with the '
                  'estimate (code memory_budget)', 1.0, 1e6),
    ParameterSpec('replan_cache_mb', float, 200.0,
                  'memory for the per-goal state of replans to the same goal (the cost-to-go '
                  'field, the last path, the pheromone with warm_start), least recently used '
                  'out; a new map or robot_radius empties it; 0 is off [MB]', 0.0, 1e5,
                  read_only=True),
    ParameterSpec('planner_threads', int, 0,
                  'planning workers, each plans one request at a time; 0 is the number of '
                  'cores', 0, 64, read_only=True),
    ParameterSpec('max_queued_plans', int, 16,
                  'requests waiting for a worker (running ones not counted); one more is '
                  'refused at once with code busy', 0, 1000, read_only=True),
    ParameterSpec('publish_pheromone', bool, False,
                  'publish the pheromone of the last plan on pheromone_topic (0..100)'),
    ParameterSpec('max_map_cells', int, DEFAULT_MAX_MAP_CELLS,
                  'larger maps (width x height) are refused before any allocation [cells]',
                  1, 2**31 - 1, read_only=True),
    ParameterSpec('map_subscribe_transient_local', bool, True,
                  'subscribe to the map with transient-local durability (map_server); '
                  'false for a volatile map publisher', read_only=True),
    ParameterSpec('map_topic', str, 'map', 'nav_msgs/OccupancyGrid input',
                  read_only=True, allow_empty=False),
    ParameterSpec('initial_pose_topic', str, 'initialpose',
                  'geometry_msgs/PoseWithCovarianceStamped start pose (RViz 2D Pose Estimate)',
                  read_only=True, allow_empty=False),
    ParameterSpec('pose_topic', str, '',
                  'an extra PoseWithCovarianceStamped start-pose topic (e.g. amcl_pose); '
                  'empty is none', read_only=True),
    ParameterSpec('goal_topic', str, 'goal_pose',
                  'geometry_msgs/PoseStamped goal (RViz 2D Goal Pose); plans from the latest '
                  'start pose', read_only=True, allow_empty=False),
    ParameterSpec('plan_topic', str, 'plan', 'nav_msgs/Path output (transient local, depth 1)',
                  read_only=True, allow_empty=False),
    ParameterSpec('inflated_map_topic', str, 'inflated_map',
                  'nav_msgs/OccupancyGrid of the inflated map (transient local), for RViz',
                  read_only=True, allow_empty=False),
    ParameterSpec('pheromone_topic', str, 'pheromone_map',
                  'nav_msgs/OccupancyGrid of the last plan\'s pheromone (transient local)',
                  read_only=True, allow_empty=False),
    ParameterSpec('make_plan_service', str, 'make_plan', 'nav_msgs/srv/GetPlan service',
                  read_only=True, allow_empty=False),
)

#: Every parameter of the node, algorithm fields first.
PARAMETERS: tuple[ParameterSpec, ...] = _core_parameters() + _ROS_PARAMETERS

PARAMETER_BY_NAME: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}

#: Parameters that change how the received map is turned into the planning grid.
MAP_SETTINGS = ('robot_radius', 'inflation_radius', 'cost_scaling_factor', 'occupied_threshold',
                'allow_unknown')

_TYPE_NAMES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}

if len(PARAMETER_BY_NAME) != len(PARAMETERS):  # pragma: no cover - a table bug
    raise RuntimeError('duplicate parameter names in PARAMETERS')


def validation_problems_for_set(current: Mapping[str, Any], offered: Mapping[str, Any],
                                whole_set: Mapping[str, Any] | None = None) -> list[str]:
    """
    Return the problems of setting ``offered`` on top of ``current`` (empty when fine).

    Parameters
    ----------
    current : mapping
        The values in force.
    offered : mapping
        The values this call sets (one parameter of a non-atomic set, or the
        whole of an atomic one).
    whole_set : mapping, optional
        Every value of the request ``offered`` belongs to.  The cross-field
        rules are checked against the values the whole set leaves: ``current``
        with each of its individually valid values applied, so a legal set
        passes whatever its order, and every member of a set whose result
        breaks a rule is refused with the same reason.

    """
    problems = [problem for name, value in offered.items()
                if (problem := value_problem(name, value)) is not None]
    if problems:
        return problems
    values = dict(current)
    for name, value in (whole_set or {}).items():
        if name in PARAMETER_BY_NAME and value_problem(name, value) is None \
                and not PARAMETER_BY_NAME[name].read_only:
            values[name] = value
    values.update(offered)
    return validation_problems(values)


@dataclass(frozen=True)
class PlannerSettings:
    """
    The immutable settings one plan runs with.

    Attributes
    ----------
    config : PlannerConfig
        The algorithm configuration.
    robot_radius_m : float
        Inflation radius [m].
    inflation_radius_m, cost_scaling_factor : float
        The cost layer's gradient (Nav2's inflation-layer names).
    occupied_threshold : int
        OccupancyGrid values at or above it are obstacles.
    allow_unknown : bool
        Unknown cells are free when true.
    path_resolution_m : float
        Pose spacing of the published Path [m]; 0 is the map resolution.
    publish_pheromone : bool
        Whether the pheromone of each plan is published.
    max_map_cells : int
        Largest accepted map [cells].
    max_path_poses : int
        Most poses of a published Path.
    max_planning_memory_mb : float
        Memory budget of one plan [MiB].
    replan_cache_mb : float
        Memory of the per-goal replan cache of a map [MB].
    values : mapping
        Every parameter value by ROS name.

    """

    config: PlannerConfig
    robot_radius_m: float
    inflation_radius_m: float
    cost_scaling_factor: float
    occupied_threshold: int
    allow_unknown: bool
    path_resolution_m: float
    publish_pheromone: bool
    max_map_cells: int
    max_path_poses: int
    max_planning_memory_mb: float
    replan_cache_mb: float
    values: Mapping[str, Any]

    def map_key(self) -> tuple:
        """Return the settings that decide the planning grid of a map."""
        return (self.robot_radius_m, self.occupied_threshold, self.allow_unknown,
                self.inflation_radius_m, self.cost_scaling_factor)


def _format_bound(value: float) -> str:
    return f'{value:g}'


def _constraints(spec: ParameterSpec) -> str:
    parts = []
    if spec.choices is not None:
        parts.append('one of: ' + ', '.join(spec.choices))
    if spec.min is not None and spec.max is not None:
        low = '(' if spec.min_exclusive else '['
        if spec.type is int:
            parts.append(f'range {low}{int(spec.min)}, {int(spec.max)}]')
        else:
            parts.append(f'range {low}{_format_bound(spec.min)}, {_format_bound(spec.max)}]')
    if spec.type is str and not spec.allow_empty:
        parts.append('not empty')
    if spec.read_only:
        parts.append('read-only (set at start-up)')
    return '; '.join(parts)


def descriptor(spec: ParameterSpec):
    """
    Return a fresh ``ParameterDescriptor`` for ``spec``.

    Ranges are inclusive ``FloatingPointRange``/``IntegerRange`` with ``step``
    0; a strict lower bound is stated in ``additional_constraints`` and
    enforced by :func:`value_problem`.
    """
    from rcl_interfaces.msg import FloatingPointRange
    from rcl_interfaces.msg import IntegerRange
    from rcl_interfaces.msg import ParameterDescriptor
    from rcl_interfaces.msg import ParameterType

    types = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
    desc = ParameterDescriptor(name=spec.name, type=types[spec.type],
                               description=spec.description,
                               additional_constraints=_constraints(spec),
                               read_only=spec.read_only)
    if spec.type is float and spec.min is not None and spec.max is not None:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min), to_value=float(spec.max), step=0.0)]
    elif spec.type is int and spec.min is not None and spec.max is not None:
        desc.integer_range = [IntegerRange(
            from_value=int(spec.min), to_value=int(spec.max), step=0)]
    return desc


def declarations() -> list[tuple[str, Any, Any]]:
    """Return ``[(name, default, ParameterDescriptor), ...]`` for ``declare_parameters``."""
    return [(spec.name, spec.default, descriptor(spec)) for spec in PARAMETERS]


def default_values() -> dict[str, Any]:
    """Return ``{name: default}`` for every parameter."""
    return {spec.name: spec.default for spec in PARAMETERS}


def value_problem(name: str, value: Any) -> str | None:
    """
    Check one value against its table entry (type, finiteness, range, choices).

    Returns
    -------
    str or None
        A sentence naming the parameter, the value and the rule, or None when
        the value is fine.  Unknown names are a problem too.

    """
    spec = PARAMETER_BY_NAME.get(name)
    if spec is None:
        return f'unknown parameter {name!r}'
    expected = _TYPE_NAMES[spec.type]
    if spec.type is bool:
        ok = isinstance(value, bool)
    elif spec.type is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif spec.type is float:
        ok = isinstance(value, float)
    else:
        ok = isinstance(value, str)
    if not ok:
        hint = ''
        if spec.type is float and isinstance(value, int) and not isinstance(value, bool):
            hint = f' (write {value}.0)'
        return f'{name} must be a {expected}, got {value!r}{hint}'
    problem = range_problem(spec, value)
    if problem is not None:
        return problem
    if spec.type is str and not spec.allow_empty and not value:
        return f'{name} must not be empty'
    return None


def _core_values(values: Mapping[str, Any]) -> dict[str, Any]:
    return {spec.core_field: values[spec.name] for spec in PARAMETERS
            if spec.core_field is not None and spec.name in values}


def validation_problems(values: Mapping[str, Any]) -> list[str]:
    """
    Return every problem of a ``{name: value}`` set (empty when it is valid).

    Names missing from ``values`` take their defaults.  Each value is checked
    with :func:`value_problem`; when all pass, the core's cross-field rules
    (:func:`aaco_planner.core.config.validation_problems`) are checked too.
    """
    problems = [problem for name, value in values.items()
                if (problem := value_problem(name, value)) is not None]
    if problems:
        return problems
    merged = {**default_values(), **values}
    return core_validation_problems(_core_values(merged))


def settings_from_values(values: Mapping[str, Any]) -> PlannerSettings:
    """
    Build the immutable settings snapshot from ``{name: value}``.

    Missing names take their defaults.

    Raises
    ------
    aaco_planner.core.errors.InvalidConfigError
        If the values are not valid (see :func:`validation_problems`).

    """
    from aaco_planner.core.errors import InvalidConfigError

    problems = validation_problems(values)
    if problems:
        raise InvalidConfigError('; '.join(problems))
    merged = {**default_values(), **values}
    config = PlannerConfig(**_core_values(merged))
    return PlannerSettings(
        config=config,
        robot_radius_m=float(merged['robot_radius']),
        inflation_radius_m=float(merged['inflation_radius']),
        cost_scaling_factor=float(merged['cost_scaling_factor']),
        occupied_threshold=int(merged['occupied_threshold']),
        allow_unknown=bool(merged['allow_unknown']),
        path_resolution_m=float(merged['path_resolution']),
        publish_pheromone=bool(merged['publish_pheromone']),
        max_map_cells=int(merged['max_map_cells']),
        max_path_poses=int(merged['max_path_poses']),
        max_planning_memory_mb=float(merged['max_planning_memory_mb']),
        replan_cache_mb=float(merged['replan_cache_mb']),
        values=_FrozenDict(merged),
    )


class _FrozenDict(dict):
    """A dict that refuses changes (the snapshot must stay as it was)."""

    def _refuse(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError('parameter snapshots are immutable')

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse


def _markdown_default(spec: ParameterSpec) -> str:
    value = spec.default
    if isinstance(value, bool):
        return f'`{str(value).lower()}`'
    if isinstance(value, str):
        return f"`'{value}'`" if value else "`''`"
    return f'`{value!r}`'


def markdown_table() -> str:
    """
    Return the parameter list as a Markdown table (the README's copy).

    Columns: name, type, default, range or choices, description.
    """
    lines = ['| name | type | default | range / choices | description |',
             '| --- | --- | --- | --- | --- |']
    for spec in PARAMETERS:
        description = spec.description.replace('|', '\\|')
        constraints = _constraints(spec).replace('|', '\\|')
        lines.append(f'| `{spec.name}` | {_TYPE_NAMES[spec.type]} | {_markdown_default(spec)} '
                     f'| {constraints} | {description} |')
    return '\n'.join(lines) + '\n'


def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, float):
        text = repr(value)
        return text if ('.' in text or 'e' in text or 'n' in text) else text + '.0'
    return str(value)


def defaults_yaml(node_name: str = 'aaco_planner') -> str:
    """
    Return a ROS 2 parameter file with every default, each commented.

    ``config/aaco_planner.yaml`` is this text; regenerate it with
    ``python -m aaco_planner.ros.parameters --yaml > config/aaco_planner.yaml``.
    """
    import textwrap

    lines = ['# Every parameter of the aaco_planner node with its default value.',
             '# Generated by: python -m aaco_planner.ros.parameters --yaml',
             '# (from the one parameter table; test/test_parameters.py keeps them equal).',
             '#',
             '# Types are strict: doubles need a decimal point (beta: 5.0, not 5).',
             '# Use: ros2 run aaco_planner planner_node --ros-args --params-file '
             'config/aaco_planner.yaml',
             f'/{node_name}:', '  ros__parameters:']
    for spec in PARAMETERS:
        constraints = _constraints(spec)
        text = spec.description + (f' ({constraints})' if constraints else '')
        lines.extend('    # ' + line
                     for line in textwrap.wrap(text, 88, break_on_hyphens=False))
        lines.append(f'    {spec.name}: {_yaml_value(spec.default)}')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    """Print the parameter table as Markdown (default) or, with ``--yaml``, a params file."""
    args = sys.argv[1:] if argv is None else argv
    if args == ['--yaml']:
        sys.stdout.write(defaults_yaml())
    elif args in ([], ['--markdown']):
        sys.stdout.write(markdown_table())
    else:
        sys.stderr.write('usage: python -m aaco_planner.ros.parameters [--markdown | --yaml]\n')
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
