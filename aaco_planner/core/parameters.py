"""
Every parameter of aaco_planner: one table and one coercion.

:data:`PARAMETERS` is the one table of the planner's 60 parameters: the
algorithm configuration (:class:`~aaco_planner.core.config.PlannerConfig` is
made from its rows), the map preparation, the output and the ROS node's own
ones.  The ROS layer builds its parameter descriptors from it, the node's
settings snapshot (:mod:`aaco_planner.core.settings`), ``aaco_plan`` and the
docs (:mod:`aaco_planner.core.parameter_docs`) read it too.  Each row
(:class:`ParameterSpec`) has its parameter name, type, default, meaning,
range or choices, mutability and group.

Groups
------
Each row belongs to one group; the docs list them in this order:

``algorithm``
    The planner's own knobs: what a user tunes on their maps.
``map``
    How a received map becomes the planning grid (its rows make
    :meth:`~aaco_planner.core.settings.PlannerSettings.map_key`).
``output``
    What the answer of a plan carries.
``ros``
    The node's serving: workers, queue, memory bounds, topics.
``paper / ablation``
    The rule: a row is here when the planner needs no value but its default,
    and its other values exist to reproduce the paper's rules (the ``paper``
    and ``traditional`` presets: its heuristics and their weights, greedy
    shortcuts, the sampled line-of-sight test, the 8-connected guide) or to
    switch one of our choices off or vary it for an ablation benchmark
    (``astar_init``, ``deposit_length: smoothed``, ``region_detour``,
    ``corridor_radius_cells``).  They stay settable.

The rows of the groups algorithm and paper / ablation are the fields of
``PlannerConfig`` (:data:`CONFIG_GROUPS`); three of them have a ``field`` name
with the unit (``goal_tolerance_m``, ``start_escape_m``,
``max_planning_time_s``) while the parameter name drops it and the
description states it.  The rows of the other groups are attributes of the
settings snapshot, under their ``field`` name (``robot_radius_m``, ...).

Defaults
--------
There is one set of defaults, the node's: the rows' ``default``.
``aaco_plan`` has none of its own and differs in nothing: it shares all of
them, with or without ``--params-file``
(robot_radius 0.3 m, max_planning_time 5 s, ...), so that it answers an input
as the node does; ``--set max_planning_time=0`` gives a plan that does not
depend on the machine's speed.  The one deliberate difference is
``PlannerConfig()``, the core's Python API, in one value
(:data:`CONFIG_DEFAULT_CHANGES`): ``max_planning_time_s`` is 0 (no budget),
because a library call is reproducible: a seeded plan gives the same path on
any machine under any load (the tests and benchmarks rely on it), while the
node bounds how long a robot waits for a path.

Types
-----
:func:`coerce` is the one type check.  It is strict for parameter files and
ROS sets (:func:`value_problem`): a double needs a float, as the ROS client
library's own check does, so write ``beta: 5.0``, not ``5``.  It is lenient
where the Python API always was: ``PlannerConfig(beta=5)`` is ``beta=5.0``
and ``PlannerConfig(ant_count=5.0)`` is ``ant_count=5``, lossless
conversions only; ``aaco_plan --set beta=5`` reads the text
(:func:`value_from_text`) and is lenient too, since a command line has no
typed numbers.

The README's table and ``config/aaco_planner.yaml`` are generated from the
table by :mod:`aaco_planner.core.parameter_docs`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from .costs import DEFAULT_OCCUPIED_THRESHOLD
from .errors import InvalidConfigError
from .grid import DEFAULT_MAX_MAP_CELLS

__all__ = ['ParameterSpec', 'PARAMETERS', 'PARAMETER_BY_NAME', 'PARAMETER_BY_FIELD',
           'GROUP_ALGORITHM', 'GROUP_MAP', 'GROUP_OUTPUT', 'GROUP_ROS', 'GROUP_PAPER', 'GROUPS',
           'CONFIG_GROUPS', 'CONFIG_DEFAULT_CHANGES', 'ALGORITHMS', 'HEURISTICS',
           'SMOOTHING_MODES', 'SHORTCUT_MODES', 'DEPOSIT_LENGTHS', 'DEFAULT_MAX_PLANNING_TIME_S',
           'DEFAULT_MAX_PLANNING_MEMORY_MB', 'DEFAULT_MAX_PATH_POSES', 'coerce', 'type_problem',
           'range_problem', 'value_problem', 'value_from_text', 'default_values',
           'constraints_text', 'GROUP_INTROS', 'TYPE_NAMES']

ALGORITHMS = ('aaco', 'aco', 'astar')
HEURISTICS = ('goal', 'bidirectional', 'bidirectional_enhanced', 'detour')
SMOOTHING_MODES = ('exact', 'sampled', 'none')
SHORTCUT_MODES = ('greedy', 'optimal')
DEPOSIT_LENGTHS = ('raw', 'smoothed')

GROUP_ALGORITHM = 'algorithm'
GROUP_MAP = 'map'
GROUP_OUTPUT = 'output'
GROUP_ROS = 'ros'
GROUP_PAPER = 'paper / ablation'
#: The groups in the order of the table and the docs: the planner's own knobs first.
GROUPS = (GROUP_ALGORITHM, GROUP_MAP, GROUP_OUTPUT, GROUP_ROS, GROUP_PAPER)
#: The groups whose rows are the fields of PlannerConfig.
CONFIG_GROUPS = (GROUP_ALGORITHM, GROUP_PAPER)
#: Per group: the docs' heading and sentence.
GROUP_INTROS = {
    GROUP_ALGORITHM: ('Algorithm', 'The planner\'s own knobs: what to tune on your maps.'),
    GROUP_MAP: ('Map', 'How a received map becomes the planning grid; a change prepares the '
                       'map again and empties the replan cache.'),
    GROUP_OUTPUT: ('Output', 'What the answer of a plan carries.'),
    GROUP_ROS: ('ROS', 'The node\'s serving: workers, queue, memory bounds, topics. '
                       '`aaco_plan` accepts and ignores them.'),
    GROUP_PAPER: ('Paper / ablation', 'Switches for the `paper` and `traditional` presets and '
                                      'the ablation benchmarks: the defaults are the measured '
                                      'best, the other values reproduce the paper or switch '
                                      'one of our choices off.'),
}

#: The node's time budget of a plan [s]: a robot waits at most this long for a path.
DEFAULT_MAX_PLANNING_TIME_S = 5.0
#: Memory budget of one plan [MiB]: fits a small robot computer (2-4 GB RAM).
DEFAULT_MAX_PLANNING_MEMORY_MB = 1024.0
#: Cap on the poses of a published Path.
DEFAULT_MAX_PATH_POSES = 100_000

#: Where ``PlannerConfig()`` differs from the table's defaults, and only here (see Defaults).
CONFIG_DEFAULT_CHANGES: dict[str, Any] = {'max_planning_time_s': 0.0}


class ParameterSpec(NamedTuple):
    """One parameter: name, type, default, group, meaning, range and mutability."""

    name: str
    type: type
    default: Any
    #: One of :data:`GROUPS`.
    group: str
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    #: True when ``min`` itself is not allowed (a strict lower bound).
    min_exclusive: bool = False
    #: Read-only parameters can only be set at start-up.
    read_only: bool = False
    #: True when an empty string is allowed (string parameters only).
    allow_empty: bool = True
    #: The name in Python (a PlannerConfig field or a settings attribute); None is ``name``.
    field_name: str | None = None

    @property
    def field(self) -> str:
        """Return the Python name: the PlannerConfig field or the settings attribute."""
        return self.field_name or self.name

    @property
    def core_field(self) -> str | None:
        """Return the PlannerConfig field this parameter feeds, or None for the others."""
        return self.field if self.group in CONFIG_GROUPS else None


# Short names for the rows below.
_A, _M, _O, _R, _P = GROUP_ALGORITHM, GROUP_MAP, GROUP_OUTPUT, GROUP_ROS, GROUP_PAPER
_Row = ParameterSpec

PARAMETERS: tuple[ParameterSpec, ...] = (
    # --- algorithm: the planner's own knobs ---
    _Row('algorithm', str, 'aaco', _A,
         'aaco (A*-guided ACO), aco (traditional ACO) or astar (A* + smoothing only)',
         choices=ALGORITHMS),
    _Row('alpha', float, 1.0, _A, 'pheromone exponent alpha', 0.0, 10.0),
    _Row('beta', float, 7.0, _A, 'heuristic exponent beta', 0.0, 20.0),
    _Row('rho', float, 0.9, _A, 'pheromone evaporation rate rho', 0.0, 1.0),
    _Row('q', float, 1.0, _A, 'pheromone deposit constant Q', 0.0, 1e6, min_exclusive=True),
    _Row('ant_count', int, 20, _A,
         'ants per iteration M (the paper: 50; 20 measured as short and faster with the detour '
         'heuristic)', 1, 1000),
    _Row('max_iterations', int, 100, _A, 'iteration limit', 1, 10000),
    _Row('tau_base', float, 2.0, _A, 'initial pheromone tau_0 on every edge',
         0.0, 1e6, min_exclusive=True),
    _Row('tau_astar', float, 15.0, _A, 'initial pheromone on A* path edges (tau_0 + dtau_A)',
         0.0, 1e6, min_exclusive=True),
    _Row('elite_weight', float, 2.0, _A,
         'improvement 4: elite deposit e*Q/L_best on the best path; 0 is off', 0.0, 1e3),
    _Row('pruning_k', int, 5, _A,
         'improvement 5: keep the K allowed neighbours nearest the goal; 8 is off', 1, 8),
    _Row('stagnation_limit', int, 3, _A,
         'stop after this many iterations without a shorter best path; 0 is off', 0, 10000),
    _Row('goal_tolerance', float, 0.5, _A,
         'a blocked goal moves to the nearest free cell within this distance [m]', 0.0, 1e3,
         field_name='goal_tolerance_m'),
    _Row('start_escape', float, 0.5, _A,
         'a blocked start (e.g. inside inflation) escapes to the nearest free cell within this '
         'distance [m]', 0.0, 1e3, field_name='start_escape_m'),
    _Row('max_planning_time', float, DEFAULT_MAX_PLANNING_TIME_S, _A,
         'time budget of the whole plan [s], every stage included, measured from the moment a '
         'worker starts it; a change applies to running plans too; when it runs out the best '
         'path so far is returned (status timeout), or an empty plan with code timeout if none '
         'was found yet; 0 is no budget', 0.0, 3600.0, field_name='max_planning_time_s'),
    _Row('seed', int, -1, _A, 'random seed; -1 draws a fresh one per plan', -1, 2**31 - 1),
    _Row('downsample_factor', int, 1, _A,
         'plan on a grid coarser by this odd factor (a coarse cell is blocked when any of its '
         'cells is); 1 is off', 1, 15),
    _Row('warm_start', bool, False, _A,
         'ours: a replan to a goal whose state is cached (Planner with a replan cache, the '
         'node) starts the colony from that plan\'s pheromone (its pattern scaled onto '
         'tau_base..tau_astar) as well as the A* seeding'),
    _Row('replan_iterations', int, 0, _A,
         'ours: colony iterations of a replan that reuses the cached state of its goal (the '
         'guide is a walk down the cached field and the rest of the last path to it is a '
         'candidate; with warm_start the ants start from that goal\'s pheromone); 0 smooths '
         'those candidates without a colony', 0, 10000),
    _Row('cost_weight', float, 0.0, _A,
         'ours: weight of the cost layer (grid.cost, in [0, 1)) in the objective J = length + '
         'cost_weight * integral of cost ds + turn_weight * turning; a step of length L between '
         'cells a and b costs L * (1 + cost_weight * (cost_a + cost_b) / 2) to the guide and the '
         'ants (a knight move: the mean over the four cells it passes), and smoothing takes a '
         'shortcut only when it does not raise length + cost_weight * cost; 0 is length-only '
         'planning (no effect without a cost layer)', 0.0, 1000.0),
    _Row('turn_weight', float, 0.0, _A,
         'ours: weight of turning in the objective J [m/rad]: the sum of |heading changes| of '
         'the smoothed path, which ranks the ants (deposit_length = smoothed) and the final '
         'candidates; 0 is off', 0.0, 1000.0),
    _Row('tour_exact_limit', int, 12, _A,
         'tours: orders of up to this many stops (the fixed end not counted) are exact '
         '(Held-Karp dynamic programming, time and memory 2^N N^2); above it an ant colony '
         'system with 2-opt and Or-opt orders them within the time budget', 0, 16),
    # --- map: the planning grid of a received map ---
    _Row('robot_radius', float, 0.3, _M,
         'obstacles are inflated by this radius before planning (a cell is blocked when its '
         'centre lies within the radius of an obstacle cell centre) [m]', 0.0, 10.0,
         field_name='robot_radius_m'),
    _Row('inflation_radius', float, 0.0, _M,
         'cost layer (Nav2\'s inflation layer): cells between robot_radius and this distance '
         'from an obstacle cost exp(-cost_scaling_factor (d - robot_radius)); used with '
         'cost_weight > 0; at most robot_radius is no gradient [m]', 0.0, 10.0,
         field_name='inflation_radius_m'),
    _Row('cost_scaling_factor', float, 3.0, _M,
         'decay of the inflation cost with distance (Nav2\'s name) [1/m]', 0.0, 100.0),
    _Row('occupied_threshold', int, DEFAULT_OCCUPIED_THRESHOLD, _M,
         'OccupancyGrid values >= this are obstacles (0..100 scale)', 1, 100),
    _Row('allow_unknown', bool, False, _M,
         'plan through unknown (-1) cells; when false they are obstacles'),
    # --- output: what a plan's answer carries ---
    _Row('path_resolution', float, 0.0, _O,
         'spacing of the poses of the published Path [m]; 0 is the map resolution', 0.0, 100.0,
         field_name='path_resolution_m'),
    _Row('max_path_poses', int, DEFAULT_MAX_PATH_POSES, _O,
         'most poses of a published Path: when path_resolution would give more, the spacing is '
         'widened to fit (logged, and noted in the reason)', 2, 10_000_000),
    _Row('publish_pheromone', bool, False, _O,
         'publish the pheromone of the last plan on pheromone_topic (0..100)'),
    # --- ros: the node's serving ---
    _Row('max_planning_memory_mb', float, DEFAULT_MAX_PLANNING_MEMORY_MB, _R,
         'memory budget of one plan [MiB] (estimated up front: the map\'s node graph plus the '
         'plan\'s own arrays); a map or request over it is refused with the estimate (code '
         'memory_budget)', 1.0, 1e6),
    _Row('max_tour_stops', int, 100, _R,
         'most stops of one tour (its fixed end included); a longer tour is refused at once '
         'with code too_many_stops', 1, 1000),
    _Row('replan_cache_mb', float, 200.0, _R,
         'memory for the per-goal state of replans to the same goal (the cost-to-go field, the '
         'last path, the pheromone with warm_start), least recently used out; a new map or '
         'robot_radius empties it; 0 is off [MB]', 0.0, 1e5, read_only=True),
    _Row('planner_threads', int, 0, _R,
         'planning workers, each plans one request at a time; 0 is the number of cores',
         0, 64, read_only=True),
    _Row('max_queued_plans', int, 16, _R,
         'requests waiting for a worker (running ones not counted); one more is refused at '
         'once with code busy', 0, 1000, read_only=True),
    _Row('max_map_cells', int, DEFAULT_MAX_MAP_CELLS, _R,
         'larger maps (width x height) are refused before any allocation [cells]',
         1, 2**31 - 1, read_only=True),
    _Row('map_subscribe_transient_local', bool, True, _R,
         'subscribe to the map with transient-local durability (map_server); false for a '
         'volatile map publisher', read_only=True),
    _Row('map_topic', str, 'map', _R, 'nav_msgs/OccupancyGrid input',
         read_only=True, allow_empty=False),
    _Row('initial_pose_topic', str, 'initialpose', _R,
         'geometry_msgs/PoseWithCovarianceStamped start pose (RViz 2D Pose Estimate)',
         read_only=True, allow_empty=False),
    _Row('pose_topic', str, '', _R,
         'an extra PoseWithCovarianceStamped start-pose topic (e.g. amcl_pose); empty is none',
         read_only=True),
    _Row('goal_topic', str, 'goal_pose', _R,
         'geometry_msgs/PoseStamped goal (RViz 2D Goal Pose); plans from the latest start pose',
         read_only=True, allow_empty=False),
    _Row('tour_topic', str, 'tour_stops', _R,
         'geometry_msgs/PoseArray of tour stops in the map frame; plans from the latest start '
         'pose through every stop in the best order, answered on plan_topic and '
         'tour_order_topic', read_only=True, allow_empty=False),
    _Row('tour_order_topic', str, 'tour_order', _R,
         'geometry_msgs/PoseArray output: the stops of the last tour in visiting order '
         '(transient local, depth 1)', read_only=True, allow_empty=False),
    _Row('plan_topic', str, 'plan', _R, 'nav_msgs/Path output (transient local, depth 1)',
         read_only=True, allow_empty=False),
    _Row('inflated_map_topic', str, 'inflated_map', _R,
         'nav_msgs/OccupancyGrid of the inflated map (transient local), for RViz',
         read_only=True, allow_empty=False),
    _Row('pheromone_topic', str, 'pheromone_map', _R,
         'nav_msgs/OccupancyGrid of the last plan\'s pheromone (transient local)',
         read_only=True, allow_empty=False),
    _Row('make_plan_service', str, 'make_plan', _R, 'nav_msgs/srv/GetPlan service',
         read_only=True, allow_empty=False),
    # --- paper / ablation: the paper's rules and the ablations' switches ---
    _Row('astar_connectivity', int, 16, _P,
         'moves of the guide (A* or the cost-to-go field it walks down): 8 (the paper) or 16 '
         '(ours: knight moves too, each crossing only free cells; paths nearer straight lines, '
         'which smooth shorter)', 8, 16),
    _Row('astar_init', bool, True, _P,
         'improvement 1: seed pheromone on the A* path (tau_astar) over tau_base'),
    _Row('heuristic', str, 'detour', _P,
         'improvement 2: the paper\'s goal = 1/d(j,E), bidirectional = 1/(d(S,j)+d(j,E)), '
         'bidirectional_enhanced = 1/(w_start d(S,j) + w_goal d(j,E) + epsilon)^gamma; or detour '
         '(ours) = 1/(1 + c_ij + D_j - D_i)^beta with D the exact cost-to-go to the goal, which '
         'keeps ants alive on large maps; pruning keeps the K moves nearest the goal (the '
         'paper) or with the smallest detour', choices=HEURISTICS),
    _Row('w_start', float, 0.1, _P, 'enhanced heuristic weight w1 on d(S,j)', 0.0, 100.0),
    _Row('w_goal', float, 1.0, _P, 'enhanced heuristic weight w2 on d(j,E)', 0.0, 100.0),
    _Row('heuristic_epsilon', float, 1.0, _P, 'enhanced heuristic offset epsilon [cells]',
         0.0, 1e6),
    _Row('gamma', float, 3.0, _P, 'enhanced heuristic exponent gamma', 0.0, 10.0,
         min_exclusive=True),
    _Row('smoothing', str, 'exact', _P,
         'improvement 3: line-of-sight shortcutting with the exact (every touched cell) or the '
         'paper\'s sampled test, or none', choices=SMOOTHING_MODES),
    _Row('shortcut', str, 'optimal', _P,
         'how smoothing picks shortcuts: greedy (the paper: farthest visible point) or optimal '
         '(ours: the shortest chain of mutually visible path points, for the guide and the '
         'colony path that smooths shortest greedily)', choices=SHORTCUT_MODES),
    _Row('deposit_length', str, 'raw', _P,
         'the length that scores an ant (deposit, iteration best, elite, stagnation): raw (the '
         'paper: its 8-connected length) or smoothed (ours: after greedy shortcutting with the '
         'smoothing test; shorter paths, several times slower)', choices=DEPOSIT_LENGTHS),
    _Row('los_sample_step', float, 0.5, _P,
         'sample spacing delta of the sampled line-of-sight test [cells]', 0.01, 10.0),
    _Row('region_detour', float, 0.1, _P,
         'ours, with the detour heuristic: the ants may use the cells j with octile(S, j) + D_j '
         '<= (1 + region_detour) D_S, so every path at most that fraction longer than the '
         'optimum stays open and the pheromone covers no more', 0.0, 100.0),
    _Row('corridor_radius_cells', int, 0, _P,
         'restrict the colony to cells within this distance of the A* path [planning cells]; 0 '
         'is the whole map', 0, 100000),
)

PARAMETER_BY_NAME: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}
#: The same rows by their Python name (``goal_tolerance_m``, ``robot_radius_m``, ...).
PARAMETER_BY_FIELD: dict[str, ParameterSpec] = {spec.field: spec for spec in PARAMETERS}

TYPE_NAMES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}


def _check_table() -> None:
    """Refuse a table bug at import: a duplicate name, a group out of order, a bad default."""
    if len(PARAMETER_BY_NAME) != len(PARAMETERS) or len(PARAMETER_BY_FIELD) != len(PARAMETERS):
        raise RuntimeError('duplicate parameter names in PARAMETERS')
    order = [GROUPS.index(spec.group) for spec in PARAMETERS]
    if order != sorted(order):
        raise RuntimeError('PARAMETERS must list its rows group by group, in GROUPS order')
    for spec in PARAMETERS:
        problem = type_problem(spec, spec.default) or range_problem(spec, spec.default)
        if problem is not None:
            raise RuntimeError(f'the default of {spec.name} is not valid: {problem}')


def type_problem(spec: ParameterSpec, value: Any, *, strict: bool = True) -> str | None:
    """
    Return why ``value`` is not of ``spec``'s type, or None when it is (or converts).

    See :func:`coerce`, which this is the check of.
    """
    try:
        coerce(spec, value, strict=strict)
    except InvalidConfigError as exc:
        return str(exc)
    return None


def coerce(spec: ParameterSpec, value: Any, *, strict: bool = True) -> Any:
    """
    Return ``value`` as ``spec``'s type: the one type check of every front end.

    Parameters
    ----------
    spec : ParameterSpec
        The row (or anything with its ``name`` and ``type``).
    value : object
        The value offered.
    strict : bool
        True (parameter files, ROS sets): the value must already be of the
        type; a double needs a float.  False (the Python API, ``--set``):
        lossless conversions too, an integral number for an integer
        (``5.0``) and any number for a double (``5``).  Neither turns a bool
        into a number or a string into anything.

    Returns
    -------
    bool, int, float or str
        ``value`` itself, or its lossless conversion.

    Raises
    ------
    InvalidConfigError
        Naming the parameter, the type and the value.

    """
    kind = spec.type
    if kind is bool or kind is str:
        if isinstance(value, kind):
            return value
        what = 'a bool (true or false)' if kind is bool else 'a string'
        raise InvalidConfigError(f'{spec.name} must be {what}, got {value!r}')
    if isinstance(value, (bool, str)):
        pass  # never a number, in either mode
    elif kind is int:
        if isinstance(value, int) or (not strict and hasattr(value, '__index__')):
            return int(value)
        if not strict and isinstance(value, float) and value.is_integer():
            return int(value)
    elif isinstance(value, float):
        return float(value)
    elif strict and isinstance(value, int):
        raise InvalidConfigError(f'{spec.name} must be a double, got {value!r} '
                                 f'(write {value}.0)')
    elif not strict:
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    expected = 'an integer' if kind is int else 'a double' if strict else 'a number'
    raise InvalidConfigError(f'{spec.name} must be {expected}, got {value!r}')


def value_from_text(spec: ParameterSpec, text: str) -> Any:
    """
    Return the value a command-line text gives for ``spec``, checked by :func:`coerce`.

    ``true`` / ``false`` (any case) for a bool; a number for an integer or a
    double (leniently: ``5`` is 5.0 for a double); the text itself for a
    string.

    Raises
    ------
    InvalidConfigError
        When the text is not a value of the parameter's type.

    Examples
    --------
    >>> value_from_text(PARAMETER_BY_NAME['beta'], '5')
    5.0
    >>> value_from_text(PARAMETER_BY_NAME['astar_init'], 'False')
    False

    """
    value: Any = text
    stripped = text.strip()
    if spec.type is bool and stripped.lower() in ('true', 'false'):
        value = stripped.lower() == 'true'
    elif spec.type in (int, float):
        for parse in (int, float):
            try:
                value = parse(stripped)
                break
            except ValueError:
                continue
    return coerce(spec, value, strict=False)


def range_problem(spec: ParameterSpec, value: Any) -> str | None:
    """
    Return why ``value`` breaks ``spec``'s choices or range, or None when it fits.

    Types are not checked here (:func:`coerce` does).
    """
    if spec.choices is not None:
        if value in spec.choices:
            return None
        return f'{spec.name} = {value!r} is not one of {", ".join(spec.choices)}'
    if spec.type not in (int, float) or isinstance(value, bool):
        return None
    number = float(value)
    if not math.isfinite(number):
        return f'{spec.name} = {value} must be finite'
    if spec.min is not None:
        if spec.min_exclusive and number <= spec.min:
            return f'{spec.name} = {value} must be > {spec.min:g}'
        if number < spec.min:
            return f'{spec.name} = {value} must be >= {spec.min:g}'
    if spec.max is not None and number > spec.max:
        return f'{spec.name} = {value} must be <= {spec.max:g}'
    return None


def value_problem(name: str, value: Any) -> str | None:
    """
    Check one value of a parameter file or a ROS set against its row (strictly).

    Returns
    -------
    str or None
        A sentence naming the parameter, the value and the rule (type,
        finiteness, range, choices, not empty), or None when the value is
        fine.  Unknown names are a problem too.

    """
    spec = PARAMETER_BY_NAME.get(name)
    if spec is None:
        return f'unknown parameter {name!r}'
    problem = type_problem(spec, value, strict=True) or range_problem(spec, value)
    if problem is None and spec.type is str and not spec.allow_empty and not value:
        problem = f'{name} must not be empty'
    return problem


def default_values() -> dict[str, Any]:
    """Return ``{name: default}`` for every parameter (the node's defaults)."""
    return {spec.name: spec.default for spec in PARAMETERS}


def constraints_text(spec: ParameterSpec) -> str:
    """Return the row's choices, range, emptiness and mutability as one line."""
    parts = []
    if spec.choices is not None:
        parts.append('one of: ' + ', '.join(spec.choices))
    if spec.min is not None and spec.max is not None:
        low = '(' if spec.min_exclusive else '['
        if spec.type is int:
            parts.append(f'range {low}{int(spec.min)}, {int(spec.max)}]')
        else:
            parts.append(f'range {low}{spec.min:g}, {spec.max:g}]')
    if spec.type is str and not spec.allow_empty:
        parts.append('not empty')
    if spec.read_only:
        parts.append('read-only (set at start-up)')
    return '; '.join(parts)


_check_table()
