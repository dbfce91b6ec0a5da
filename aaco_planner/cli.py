"""
``aaco_plan``: plan one path, or a tour through many stops, on a map file, without ROS.

Examples
--------
Plan on the bundled Nav2 warehouse map with a 0.3 m robot, in metres::

    MAP=$(python -c 'import aaco_planner.mapfiles as m; print(m.bundled_map_path())')
    aaco_plan "$MAP" --world --start -12.5 -20 --goal 10 20 --robot-radius 0.3 --json

Plan a Moving AI scenario (cells are ``x`` = column, ``y`` = row as in ``.scen``)::

    aaco_plan den312d.map --start 29 54 --goal 28 8 --algorithm astar

Try the node's warehouse profile offline (the node's parameter YAML, its names)::

    aaco_plan "$MAP" --world --start -13 -22 --goal 12 22 \
        --params-file config/warehouse.yaml --json

Plan a tour: from the start through every ``--stop`` in the best order (and,
with ``--end``, to a fixed last stop), one path; ``order`` in the JSON gives
the ``--stop`` indices in visiting order::

    aaco_plan "$MAP" --world --start -12.5 -20 --stop 10 20 --stop -5 5 \
        --stop 3 -15 --end -12 -21 --json --png tour.png

The settings are made in this order, each over the one before: the node's
defaults (the CLI has none of its own: see "Defaults" in
:mod:`aaco_planner.core.parameters`), ``--preset``, ``--params-file``, the
flags ``--robot-radius``, ``--occupied-threshold``, ``--allow-unknown``,
``--algorithm`` and ``--seed``, then ``--set``.  ``--algorithm`` sets the
node's ``algorithm`` parameter and nothing else, as ``--set algorithm=...``
does; ``--preset traditional`` is the paper's baseline ACO.

The map is prepared and the request answered by the node's request path
(:func:`aaco_planner.core.request.prepare_map` and
:func:`aaco_planner.core.request.plan_request`, and
:func:`aaco_planner.core.request.plan_tour_request` for a tour), so the node
and ``aaco_plan`` give one input the same answer: the same polyline, reason
and code.

Exit status: 0 with a path, 2 for bad input (arguments, map, configuration,
start/goal outside the map or occupied, a bad stop: every one named), 3 when
no path exists (for a tour: a stop the start cannot reach).

"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
import sys
import time
from typing import Any, Sequence

import numpy as np

from .core.config import PRESETS
from .core.errors import InvalidConfigError, InvalidMapError, NoPathError, PlanningError
from .core.grid import GridMap
from .core.parameters import (ALGORITHMS, CONFIG_GROUPS, default_values, GROUP_MAP,
                              PARAMETER_BY_FIELD, PARAMETER_BY_NAME, PARAMETERS,
                              value_from_text, value_problem)
from .core.request import bounds_text, PreparedMap, RequestOutcome, TourOutcome
from .core.result import objective_values, PlanResult
from .core.settings import PlannerSettings, settings_from_values
from .core.tours import StopUnreachableError
from .mapfiles import load_map_server_yaml, load_movingai_map

__all__ = ['main', 'build_parser', 'parse_set_options', 'EXIT_OK', 'EXIT_BAD_INPUT',
           'EXIT_NO_PATH']

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_NO_PATH = 3

#: The node's bounds that the shared request path applies offline too.
_BOUNDS_USED = ('max_planning_memory_mb', 'max_tour_stops')
#: The parameters aaco_plan uses: the configuration, the map preparation and the bounds.
_USED = tuple(spec.name for spec in PARAMETERS
              if spec.group in CONFIG_GROUPS or spec.group == GROUP_MAP
              or spec.name in _BOUNDS_USED)
#: The node's other parameters (output, topics, queue, threads, ...): accepted, ignored.
_NODE_ONLY = tuple(spec.name for spec in PARAMETERS if spec.name not in _USED)
#: Core field names that --set takes besides the parameter names (``goal_tolerance_m``).
_FIELD_ALIASES = tuple(spec.field for spec in PARAMETERS if spec.field != spec.name
                       and spec.core_field is not None)
#: The node's defaults, which aaco_plan shares (see Defaults in aaco_planner.core.parameters).
_DEFAULTS = default_values()
#: Top-level keys of a parameter file that address this node.
_NODE_KEYS = ('aaco_planner', '/aaco_planner', '/**')
_MAP_SERVER_SUFFIXES = ('.yaml', '.yml')
_MOVINGAI_SUFFIXES = ('.map',)
#: What ``--png`` writes: a PNG, whatever matplotlib could also do.
_PICTURE_SUFFIXES = ('.png',)


class _UsageError(Exception):
    """Bad command-line input found after argparse (exit 2), with its error code."""

    def __init__(self, message: str, code: str = 'bad_argument') -> None:
        super().__init__(message)
        self.code = code


def build_parser() -> argparse.ArgumentParser:
    """Return the ``aaco_plan`` argument parser."""
    parser = argparse.ArgumentParser(
        prog='aaco_plan',
        description='Plan a path with the A*-guided ant colony planner on a map file '
                    '(map_server .yaml + .pgm/.png, or Moving AI .map).',
        epilog='Exit status: 0 path found, 2 bad input, 3 no path. '
               'Parameters for --params-file and --set (the node\'s names): '
               + ', '.join(_USED) + '; --set also takes the core names '
               + ', '.join(_FIELD_ALIASES)
               + '. The node\'s other parameters are accepted and ignored: '
               + ', '.join(_NODE_ONLY) + '. Defaults are the node\'s, with or without '
               '--params-file.')
    parser.add_argument('map', metavar='MAP', help='map_server .yaml or Moving AI .map file')
    parser.add_argument('--start', nargs=2, metavar=('X', 'Y'), required=True,
                        help='start: cell x (column) and y (row) index of the grid, '
                             'or metres with --world')
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument('--goal', nargs=2, metavar=('X', 'Y'),
                        help='goal, same convention as --start')
    target.add_argument('--stop', nargs=2, metavar=('X', 'Y'), action='append', dest='stops',
                        help='a stop of a tour (repeatable; same convention as --start): '
                             'the path visits every stop in the best order (exact up to '
                             'tour_exact_limit stops, an ant colony above); the JSON\'s '
                             'order lists the --stop indices in visiting order')
    parser.add_argument('--end', nargs=2, metavar=('X', 'Y'), default=None,
                        help='with --stop: a fixed last stop (a drop-off, the charger)')
    parser.add_argument('--world', action='store_true',
                        help='--start/--goal/--stop/--end are world coordinates [m], not cell '
                             'indices')
    parser.add_argument('--robot-radius', type=float, default=None, metavar='M',
                        help='inflate obstacles by this radius [m] (the node\'s robot_radius; '
                             f'default {_DEFAULTS["robot_radius"]}, the node\'s, or the '
                             'params file\'s; 0 plans on the map as it is)')
    parser.add_argument('--algorithm', choices=ALGORITHMS, default=None,
                        help='the node\'s algorithm parameter, nothing else: aaco (A*-guided '
                             'ACO, default), aco (ACO without the A* guide and the paper\'s '
                             'improvements) or astar (A* + smoothing only); the paper\'s '
                             'baseline with its parameters is --preset traditional')
    parser.add_argument('--preset', choices=sorted(PRESETS), default='default',
                        help="start from this configuration: default (the measured best), "
                             "paper (the paper's A*-ACO rules), traditional (its baseline)")
    parser.add_argument('--seed', type=int, default=None, metavar='N',
                        help='random seed (reproducible plans)')
    parser.add_argument('--params-file', metavar='FILE', default=None,
                        help="the node's parameter YAML (<node name or /**>: ros__parameters: "
                             '...), e.g. config/warehouse.yaml; names it leaves out keep the '
                             "node's defaults (robot_radius "
                             f'{_DEFAULTS["robot_radius"]}, max_planning_time '
                             f'{_DEFAULTS["max_planning_time"]}); checked as the node checks '
                             'it (strict types: 5.0, not 5)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides',
                        help='override a parameter, e.g. --set ant_count=20 or '
                             '--set inflation_radius=0.55 (repeatable; the node\'s names or '
                             'the core\'s; bools take true/false; max_planning_time=0 makes '
                             'a seeded plan independent of the machine\'s speed)')
    parser.add_argument('--occupied-threshold', type=int, default=None, metavar='V',
                        help='map_server maps: occupancy >= V is an obstacle (default '
                             f'{_DEFAULTS["occupied_threshold"]})')
    parser.add_argument('--allow-unknown', action='store_true', default=None,
                        help='map_server maps: treat unknown cells as free')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--png', metavar='FILE', default=None,
                        help="draw map, inflation and paths to FILE (needs matplotlib: "
                             "pip install 'aaco_planner[plot]')")
    return parser


def _parsed_set_items(items: Sequence[str]) -> list[tuple[str, str, Any]]:
    """Return ``(name as given, node name, typed value)`` per ``--set`` item, in order."""
    parsed = []
    for item in items:
        name, sep, text = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise InvalidConfigError(f'--set expects NAME=VALUE, got {item!r}')
        spec = PARAMETER_BY_NAME.get(name)
        if spec is None and name in _FIELD_ALIASES:
            spec = PARAMETER_BY_FIELD[name]
        if spec is None:
            raise InvalidConfigError(
                f'unknown configuration field {name!r} in --set; valid names: '
                f'{", ".join(PARAMETER_BY_NAME)} (the node\'s) and '
                f'{", ".join(_FIELD_ALIASES)} (the core\'s)')
        parsed.append((name, spec.name, value_from_text(spec._replace(name=name), text)))
    return parsed


def parse_set_options(items: Sequence[str]) -> dict[str, Any]:
    """
    Parse ``NAME=VALUE`` strings into typed parameter values.

    Parameters
    ----------
    items : sequence of str
        ``--set`` arguments: a node parameter name (``goal_tolerance``,
        ``inflation_radius``, ...) or a core field name (``goal_tolerance_m``);
        a later one wins over an earlier one.

    Returns
    -------
    dict
        ``{name: value}`` under the names as given, each value of its
        parameter's type, read by
        :func:`aaco_planner.core.parameters.value_from_text` (an integer text
        is a float for a double).

    Raises
    ------
    InvalidConfigError
        For a missing ``=``, an unknown name or a value of the wrong type.

    Examples
    --------
    >>> parse_set_options(['ant_count=20', 'astar_init=false', 'beta=5'])
    {'ant_count': 20, 'astar_init': False, 'beta': 5.0}
    >>> parse_set_options(['inflation_radius=0.55', 'goal_tolerance_m=0'])
    {'inflation_radius': 0.55, 'goal_tolerance_m': 0.0}

    """
    return {name: value for name, _, value in _parsed_set_items(items)}


def _flatten(values: dict, prefix: str = '') -> dict[str, Any]:
    """Return nested parameter mappings as dotted names, as rcl reads them."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def _read_params_file(path_text: str | Path) -> dict[str, Any]:
    """
    Read the node's parameters from a ROS 2 parameter YAML file.

    Parameters
    ----------
    path_text : str or path-like
        A file of the form ``<node>: ros__parameters: {name: value, ...}``.
        The node key is ``aaco_planner``, ``/aaco_planner`` or ``/**``
        (several of them are merged in file order), or any single key.

    Returns
    -------
    dict
        ``{name: value}`` as written, every name and value checked with the
        node's table (:func:`aaco_planner.core.parameters.value_problem`).
        The node-only names (topics, queue, threads, ...) are kept; the
        caller ignores them.

    Raises
    ------
    InvalidConfigError
        For an unknown name or a bad value (type, range, choices), naming
        the file, the parameter and the rule; all problems in one line.
    _UsageError
        When the file cannot be read, is not YAML or has no
        ``ros__parameters``; code ``missing_dependency`` without PyYAML.

    """
    try:
        import yaml
    except ImportError:
        raise _UsageError('--params-file needs PyYAML, which is not installed; install it '
                          'with: pip install pyyaml', 'missing_dependency') from None
    where = str(path_text)
    try:
        text = Path(path_text).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise _UsageError(f'cannot read --params-file {where}: {reason}') from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        line = f' at line {mark.line + 1}' if mark is not None else ''
        raise _UsageError(f'{where} is not valid YAML ({problem}{line})') from None
    shape = '<node name or /**>: ros__parameters: {name: value, ...}'
    if not isinstance(document, dict) or not document:
        raise _UsageError(f'{where} has no parameters: expected {shape}')
    keys = [key for key in document if key in _NODE_KEYS]
    if not keys and len(document) == 1:
        keys = list(document)
    if not keys:
        raise _UsageError(f'{where} has parameters for several nodes '
                          f'({", ".join(map(str, document))}), none of them '
                          f'{", ".join(_NODE_KEYS)}')
    values: dict[str, Any] = {}
    for key in keys:
        section = document[key]
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise _UsageError(f'{where}: {key} has no ros__parameters: expected {shape}')
        parameters = section['ros__parameters'] or {}
        if not isinstance(parameters, dict):
            raise _UsageError(f'{where}: {key}: ros__parameters is not a mapping: expected '
                              f'{shape}')
        values.update(_flatten(parameters))
    problems = [problem for name, value in values.items()
                if (problem := value_problem(str(name), value)) is not None]
    if problems:
        hint = (' (aaco_plan --help lists the parameters)'
                if any(name not in PARAMETER_BY_NAME for name in values) else '')
        raise InvalidConfigError(f'{where}: {"; ".join(problems)}{hint}')
    return values


def _build_settings(args: argparse.Namespace) -> PlannerSettings:
    """
    Return the validated settings of the command line, as the node would hold them.

    Each layer overrides the one before: the node's defaults, the preset,
    the params file, the flags, ``--set``.
    """
    values = default_values()
    values.update({PARAMETER_BY_FIELD[field].name: value
                   for field, value in PRESETS[args.preset].items()})
    if args.params_file is not None:
        values.update(_read_params_file(args.params_file))
    flags: dict[str, Any] = {}
    if args.algorithm is not None:
        flags['algorithm'] = args.algorithm
    if args.robot_radius is not None:
        flags['robot_radius'] = float(args.robot_radius)
    if args.occupied_threshold is not None:
        flags['occupied_threshold'] = args.occupied_threshold
    if args.allow_unknown:
        flags['allow_unknown'] = True
    if args.seed is not None:
        flags['seed'] = args.seed
    values.update(flags)
    values.update({node_name: value for _, node_name, value in _parsed_set_items(args.overrides)})
    return settings_from_values(values)


def _load_grid(path_text: str, settings: PlannerSettings) -> tuple[GridMap, str]:
    """Load the map file; return the grid and its kind."""
    path = Path(path_text)
    suffix = path.suffix.lower()
    if suffix in _MAP_SERVER_SUFFIXES:
        loaded = load_map_server_yaml(path)
        return (loaded.to_grid(occupied_threshold=settings.occupied_threshold,
                               allow_unknown=settings.allow_unknown), 'map_server')
    if suffix in _MOVINGAI_SUFFIXES:
        return load_movingai_map(path), 'movingai'
    raise InvalidMapError(
        f'cannot tell the map format of {path_text!r}: use a map_server .yaml or a '
        'Moving AI .map file')


def _extent_text(grid: GridMap) -> str:
    """Return the map's extent in metres and cells, for "outside the map" messages."""
    return f'{bounds_text(grid)}; cells x 0..{grid.width - 1}, y 0..{grid.height - 1}'


def _request_point(grid: GridMap, values: Sequence[str], world: bool,
                   what: str, check_inside: bool = True) -> tuple[float, float]:
    """
    Turn ``--start``/``--goal`` X Y into the exact world point of the request.

    With ``--world`` the numbers are the point [m]; the request path checks
    it (finite, inside the map).  In cell mode they are a cell's x (column)
    and y (row), refused here when outside the map (with the cell as given
    and the map's extent) unless ``check_inside`` is False (a tour's stops:
    the request path names every bad stop at once); the point is the cell's
    centre.
    """
    if world:
        try:
            x_m, y_m = (float(v) for v in values)
        except ValueError:
            raise _UsageError(f'--{what} X Y must be numbers [m], got {" ".join(values)}') \
                from None
        return x_m, y_m
    try:
        x, y = (int(v) for v in values)
    except ValueError:
        raise _UsageError(
            f'--{what} X Y must be integer cell indices (or use --world for metres), '
            f'got {" ".join(values)}') from None
    if check_inside and not grid.contains(y, x):
        x_m, y_m = grid.cell_to_world(y, x)
        code = 'start_outside_map' if what == 'start' else 'goal_outside_map'
        raise _UsageError(f'{what} cell x={x} y={y} (centre ({x_m:.3f}, {y_m:.3f}) m) is '
                          f'outside the map ({_extent_text(grid)})', code)
    return grid.cell_to_world(y, x)


def _same_cell_result(outcome: RequestOutcome, grid: GridMap, time_s: float) -> PlanResult:
    """Return the same-cell answer (no search ran) as a result for the JSON and the picture."""
    cell = grid.world_to_cell(*outcome.points_xy[0])
    cells = np.array([cell], dtype=np.intp)
    return PlanResult(
        status=outcome.code, reason=outcome.reason, raw_cells=cells, waypoints_cells=cells,
        waypoints_world=outcome.points_xy, length_cells=0.0, length_m=outcome.length_m,
        raw_length_cells=0.0, astar_length_cells=None, iterations=0, iterations_run=0,
        best_length_per_iteration=np.zeros(0), dead_ants=0, time_astar_s=0.0,
        time_colony_s=0.0, time_smoothing_s=0.0, time_total_s=time_s, start_cell=cell,
        goal_cell=cell, requested_start_cell=cell, requested_goal_cell=cell, source='')


def _xy(cell: Sequence[int]) -> list[int]:
    """Return a ``(row, col)`` cell as ``[x, y]`` (the --start convention)."""
    return [int(cell[1]), int(cell[0])]


def _finite_or_none(value: float | None) -> float | None:
    """Return a JSON-safe float: None for None, inf or nan."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _map_json(args: argparse.Namespace, kind: str, grid: GridMap, planning: GridMap,
              settings: PlannerSettings) -> dict[str, Any]:
    """Return the JSON keys that say which map was planned on and how it was prepared."""
    return {
        'map': str(args.map),
        'map_format': kind,
        'map_width': grid.width,
        'map_height': grid.height,
        'resolution_m': grid.resolution_m,
        'robot_radius_m': settings.robot_radius_m,
        'inflation_radius_m': settings.inflation_radius_m,
        'cost_scaling_factor': settings.cost_scaling_factor,
        'cost_layer': planning.cost is not None,
    }


def _result_json(result: PlanResult, grid: GridMap, planning: GridMap,
                 args: argparse.Namespace, kind: str, settings: PlannerSettings,
                 startup_s: float = 0.0) -> dict[str, Any]:
    """
    Return the ``--json`` object of a successful plan.

    ``time_s`` is the plan alone; ``startup_s`` the one-off loading (or first
    compiling) of the compiled kernels before it.

    ``path_world`` and ``length_m`` are the final polyline from the exact
    start to the exact goal (what the node publishes); ``length_cells`` is
    the planner's length between cell centres.  The objective J, its parts
    and the clearance are the node's ``/diagnostics`` values (of the plan's
    waypoints; ``null`` where the node says ``nan``).  The same-cell answer
    (no search) has one cell, zero counts and an empty ``source``, as the
    node's diagnostics.
    """
    config = settings.config
    waypoints = np.asarray(result.waypoints_cells).reshape(-1, 2)
    raw = np.asarray(result.raw_cells).reshape(-1, 2)
    return {
        'status': result.status,
        'reason': result.reason,
        'length_cells': float(result.length_cells),
        'length_m': float(result.length_m),
        'raw_length_cells': float(result.raw_length_cells),
        'astar_length_cells': _finite_or_none(result.astar_length_cells),
        'iterations': int(result.iterations),
        'iterations_run': int(result.iterations_run),
        'dead_ants': int(result.dead_ants),
        'ants_total': int(result.ants_total),
        'ants_arrived': int(result.ants_arrived),
        'reused': bool(result.reused),
        'time_s': float(result.time_total_s),
        'startup_s': float(startup_s),
        'time_field_s': float(result.time_field_s),
        'time_astar_s': float(result.time_astar_s),
        'time_colony_s': float(result.time_colony_s),
        'time_smoothing_s': float(result.time_smoothing_s),
        'source': result.source,
        'algorithm': config.algorithm,
        'seed': config.seed,
        'start_cell': _xy(result.start_cell),
        'goal_cell': _xy(result.goal_cell),
        'requested_start_cell': _xy(result.requested_start_cell),
        'requested_goal_cell': _xy(result.requested_goal_cell),
        'waypoints_cells': [_xy(cell) for cell in waypoints.tolist()],
        'path_world': [[float(x), float(y)] for x, y in
                       np.asarray(result.waypoints_world, dtype=float).reshape(-1, 2).tolist()],
        'raw_path_cells': [_xy(cell) for cell in raw.tolist()],
        'best_length_per_iteration': [
            _finite_or_none(v) for v in np.asarray(result.best_length_per_iteration).tolist()],
        **_map_json(args, kind, grid, planning, settings),
        **{key: _finite_or_none(value) for key, value in objective_values(result).items()},
    }


def _summary(result: PlanResult, grid: GridMap) -> str:
    """Return a short human-readable account of the plan."""
    if not result.source:  # the same-cell answer: no search ran
        return (f'{result.status}: {result.reason}: a straight segment of '
                f'{result.length_m:.3f} m, no search')
    astar = result.astar_length_cells
    astar_text = f', A* {astar:.2f}' if astar is not None and math.isfinite(astar) else ''
    lines = [
        f'{result.status}: {result.source} path with {len(result.waypoints_cells)} waypoints, '
        f'{result.length_m:.3f} m ({result.length_cells:.2f} cells between cell centres, '
        f'raw {result.raw_length_cells:.2f}{astar_text})',
        f'  from cell x={result.start_cell[1]} y={result.start_cell[0]} to '
        f'x={result.goal_cell[1]} y={result.goal_cell[0]} on a {grid.width} x {grid.height} '
        f'map at {grid.resolution_m:g} m/cell',
        f'  {result.iterations_run} colony iterations run, best found in iteration '
        f'{result.iterations}; {result.ants_arrived} of {result.ants_total} ants reached '
        f'the goal',
        f'  time {result.time_total_s * 1000.0:.1f} ms (field {result.time_field_s * 1000.0:.1f}, '
        f'guide {result.time_astar_s * 1000.0:.1f}, '
        f'colony {result.time_colony_s * 1000.0:.1f}, '
        f'smoothing {result.time_smoothing_s * 1000.0:.1f})',
        f'  objective J {result.objective:.3f} m (length {result.objective_length_m:.3f} m, '
        f'cost {result.objective_cost:.3f} m, turning {result.objective_turn:.3f} rad); '
        f'clearance min {result.clearance_min_m:.3f} m, mean {result.clearance_mean_m:.3f} m',
        f'  {result.reason}',
    ]
    return '\n'.join(lines)


def _stop_label(node: int, n_stops: int) -> int | str:
    """Return a tour node as the JSON names it: ``'start'``, a ``--stop`` index, ``'end'``."""
    if node == 0:
        return 'start'
    return node - 1 if node <= n_stops else 'end'


def _tour_json(outcome: TourOutcome, start_xy, stops_xy, end_xy, grid: GridMap,
               planning: GridMap, args: argparse.Namespace, kind: str,
               settings: PlannerSettings, startup_s: float) -> dict[str, Any]:
    """
    Return the ``--json`` object of a tour.

    The whole Path has the keys of a plan that apply to it (``status``,
    ``reason``, ``path_world``, ``length_m``, ``time_s``, ``startup_s``, the
    map's and the settings' keys); beside them ``order`` (the ``--stop``
    indices in visiting order; a fixed ``--end`` is always last and not
    among them), ``order_exact`` (proven optimal on the leg-cost matrix),
    the time of each stage (``time_fields_s``, ``time_order_s``,
    ``time_legs_s``), ``stop_path_index`` (where each visited stop, then the
    end, lies in ``path_world``) and ``legs``, each with its ``from`` and
    ``to`` (``'start'``, a ``--stop`` index or ``'end'``) and its part of
    ``path_world``.
    """
    tour = outcome.tour
    config = settings.config
    n_stops = len(stops_xy)
    points = outcome.points_xy
    bounds = (0,) + tuple(outcome.stop_point_index)
    legs = []
    for k, leg in enumerate(tour.legs):
        part = points[bounds[k]:bounds[k + 1] + 1]
        legs.append({
            'from': _stop_label(leg.from_node, n_stops), 'to': _stop_label(leg.to_node, n_stops),
            'length_m': float(np.hypot(*np.diff(part, axis=0).T).sum()) if len(part) > 1
            else 0.0,
            'source': leg.source, 'status': leg.status, 'field_reused': bool(leg.field_reused),
            'time_s': float(leg.time_s),
            'path_world': [[float(x), float(y)] for x, y in part.tolist()]})
    return {
        'status': outcome.code,
        'reason': outcome.reason,
        'length_m': float(outcome.length_m),
        'objective': _finite_or_none(tour.objective),
        'time_s': float(tour.time_total_s),
        'startup_s': float(startup_s),
        'time_fields_s': float(tour.time_fields_s),
        'time_order_s': float(tour.time_order_s),
        'time_legs_s': float(tour.time_legs_s),
        'order': [int(k) for k in outcome.order],
        'order_exact': bool(tour.order_exact),
        'order_method': tour.order_method,
        'order_cost_cells': _finite_or_none(tour.order_cost),
        'colony_iterations': int(tour.colony_iterations),
        'fields_computed': int(tour.costs.fields_computed),
        'start_world': [float(v) for v in start_xy],
        'stops_world': [[float(x), float(y)] for x, y in stops_xy],
        'end_world': [float(v) for v in end_xy] if end_xy is not None else None,
        'stop_path_index': [int(i) for i in outcome.stop_point_index],
        'path_world': [[float(x), float(y)] for x, y in points.tolist()],
        'legs': legs,
        'algorithm': config.algorithm,
        'seed': config.seed,
        'tour_exact_limit': config.tour_exact_limit,
        'max_tour_stops': settings.max_tour_stops,
        **_map_json(args, kind, grid, planning, settings),
    }


def _tour_summary(outcome: TourOutcome, n_stops: int) -> str:
    """Return a short human-readable account of the tour."""
    tour = outcome.tour
    order = ' -> '.join(['start'] + [str(k) for k in outcome.order]
                        + (['end'] if tour.costs.fixed_end else []))
    return '\n'.join([
        f'{outcome.code}: tour through {n_stops} stop(s), {outcome.length_m:.3f} m, '
        f'{len(outcome.points_xy)} points',
        f'  order {order} ({"exact" if tour.order_exact else "not proven optimal"}, '
        f'{tour.order_method})',
        f'  time {tour.time_total_s * 1000.0:.1f} ms (fields {tour.time_fields_s * 1000.0:.1f}, '
        f'order {tour.time_order_s * 1000.0:.1f}, legs {tour.time_legs_s * 1000.0:.1f})',
        f'  {outcome.reason}',
    ])


def _fail(message: str, code: int, args: argparse.Namespace | None,
          error_code: str) -> int:
    """Report a failure on stderr (and as JSON on stdout with --json); return ``code``."""
    print(f'aaco_plan: error: {message}', file=sys.stderr)
    if args is not None and args.json:
        print(json.dumps({'status': 'error', 'code': error_code, 'reason': message}))
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """
    Run ``aaco_plan``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        0 with a path, 2 for bad input, 3 when no path exists.

    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed the usage error (or --help)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if args.png is not None and Path(args.png).suffix.lower() not in _PICTURE_SUFFIXES:
        return _fail(f'--png writes a PNG picture: give a file name ending in .png, got '
                     f'{args.png!r}', EXIT_BAD_INPUT, args, 'bad_argument')
    if args.png is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return _fail("--png needs matplotlib, which is not installed; install it with: "
                         "pip install 'aaco_planner[plot]'", EXIT_BAD_INPUT, args,
                         'missing_dependency')
    if args.end is not None and args.stops is None:
        return _fail('--end is the fixed last stop of a tour: give it with --stop',
                     EXIT_BAD_INPUT, args, 'bad_argument')
    if args.robot_radius is not None and not (math.isfinite(args.robot_radius)
                                              and args.robot_radius >= 0.0):
        return _fail(f'--robot-radius must be finite and >= 0, got {args.robot_radius}',
                     EXIT_BAD_INPUT, args, 'bad_argument')

    started = time.perf_counter()
    from .core import jit
    from .core.request import plan_request, plan_tour_request, prepare_map
    jit.warm_up()  # compile or load the kernels here, so time_s is the plan alone
    startup_s = time.perf_counter() - started

    try:
        settings = _build_settings(args)
        grid, kind = _load_grid(args.map, settings)
        start_xy = _request_point(grid, args.start, args.world, 'start')
        if args.stops is not None:
            stops_xy = [_request_point(grid, values, args.world, 'stop', check_inside=False)
                        for values in args.stops]
            end_xy = (_request_point(grid, args.end, args.world, 'end', check_inside=False)
                      if args.end is not None else None)
        else:
            goal_xy = _request_point(grid, args.goal, args.world, 'goal')
        # The node's request path: the map's memory estimate, cost layer and inflation, then
        # the request (bounds, start = goal, same cell, memory, plan, exact ends).  One plan:
        # no replan cache.
        prepared: PreparedMap = prepare_map(
            grid, robot_radius_m=settings.robot_radius_m,
            inflation_radius_m=settings.inflation_radius_m,
            cost_scaling_factor=settings.cost_scaling_factor,
            max_planning_memory_mb=settings.max_planning_memory_mb, config=settings.config)
        asked = time.perf_counter()
        if args.stops is not None:
            tour = plan_tour_request(prepared, start_xy, stops_xy, settings.config,
                                     end_xy=end_xy, max_stops=settings.max_tour_stops,
                                     max_planning_memory_mb=settings.max_planning_memory_mb)
        else:
            outcome = plan_request(prepared, start_xy, goal_xy, settings.config,
                                   max_planning_memory_mb=settings.max_planning_memory_mb)
        answer_s = time.perf_counter() - asked
    except _UsageError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT, args, exc.code)
    except (NoPathError, StopUnreachableError) as exc:
        return _fail(str(exc), EXIT_NO_PATH, args, exc.code)
    except PlanningError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT, args, exc.code)

    planning = prepared.grid
    if args.stops is not None:
        return _answer_tour(tour, start_xy, stops_xy, end_xy, grid, planning, args, kind,
                            settings, startup_s)
    if outcome.result is None:
        result = _same_cell_result(outcome, planning, answer_s)
    else:
        # The node's Path: the polyline from the exact start to the exact goal.
        result = dataclasses.replace(outcome.result, status=outcome.code,
                                     reason=outcome.reason, waypoints_world=outcome.points_xy,
                                     length_m=outcome.length_m)

    if args.png is not None:
        from .plotting import save_plan_png
        try:
            save_plan_png(args.png, grid, planning, result)
        except (RuntimeError, OSError) as exc:
            return _fail(f'cannot write {args.png}: {exc}', EXIT_BAD_INPUT, args, 'png_failed')

    if args.json:
        print(json.dumps(_result_json(result, grid, planning, args, kind, settings,
                                      startup_s)))
    else:
        print(_summary(result, grid))
        if args.png is not None:
            print(f'  picture: {args.png}')
    return EXIT_OK


def _answer_tour(tour: TourOutcome, start_xy, stops_xy, end_xy, grid: GridMap,
                 planning: GridMap, args: argparse.Namespace, kind: str,
                 settings: PlannerSettings, startup_s: float) -> int:
    """Draw (``--png``) and print a planned tour; return the exit status."""
    if args.png is not None:
        from .plotting import save_tour_png
        try:
            save_tour_png(args.png, grid, planning, tour.points_xy, start_xy, stops_xy,
                          tour.order, tour.stop_point_index, end_xy)
        except (RuntimeError, OSError) as exc:
            return _fail(f'cannot write {args.png}: {exc}', EXIT_BAD_INPUT, args, 'png_failed')
    if args.json:
        print(json.dumps(_tour_json(tour, start_xy, stops_xy, end_xy, grid, planning, args,
                                    kind, settings, startup_s)))
    else:
        print(_tour_summary(tour, len(stops_xy)))
        if args.png is not None:
            print(f'  picture: {args.png}')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
