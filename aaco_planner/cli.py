"""
``aaco_plan``: plan one path on a map file from the command line, without ROS.

Examples
--------
Plan on the bundled Nav2 warehouse map with a 0.3 m robot, in metres::

    MAP=$(python -c 'import aaco_planner.core.maps as m; print(m.bundled_map_path())')
    aaco_plan "$MAP" --world --start -12.5 -20 --goal 10 20 --robot-radius 0.3 --json

Plan a Moving AI scenario (cells are ``x`` = column, ``y`` = row as in ``.scen``)::

    aaco_plan den312d.map --start 29 54 --goal 28 8 --algorithm astar

Exit status: 0 with a path, 2 for bad input (arguments, map, configuration,
start/goal outside the map or occupied), 3 when no path exists.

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

from .core.config import CONFIG_FIELDS, PlannerConfig, PRESETS
from .core.endpoints import path_with_exact_ends, polyline_length_m
from .core.errors import InvalidConfigError, InvalidMapError, NoPathError, PlanningError
from .core.grid import GridMap
from .core.maps import load_map_server_yaml, load_movingai_map

__all__ = ['main', 'build_parser', 'parse_set_options', 'EXIT_OK', 'EXIT_BAD_INPUT',
           'EXIT_NO_PATH']

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_NO_PATH = 3

#: ``--algorithm`` -> (preset, overrides).  ``aco`` is the paper's traditional ACO;
#: the others start from ``--preset`` (the measured defaults unless named).
_ALGORITHM_PRESETS = {
    'aaco': (None, {}),
    'aco': ('traditional', {}),
    'astar': (None, {'algorithm': 'astar'}),
}
_FIELDS = {spec.name: spec for spec in CONFIG_FIELDS}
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
               'Configuration fields for --set: ' + ', '.join(_FIELDS) + '.')
    parser.add_argument('map', metavar='MAP', help='map_server .yaml or Moving AI .map file')
    parser.add_argument('--start', nargs=2, metavar=('X', 'Y'), required=True,
                        help='start: cell x (column) and y (row) index of the grid, '
                             'or metres with --world')
    parser.add_argument('--goal', nargs=2, metavar=('X', 'Y'), required=True,
                        help='goal, same convention as --start')
    parser.add_argument('--world', action='store_true',
                        help='--start/--goal are world coordinates [m], not cell indices')
    parser.add_argument('--robot-radius', type=float, default=0.0, metavar='M',
                        help='inflate obstacles by this radius [m] (default 0)')
    parser.add_argument('--algorithm', choices=sorted(_ALGORITHM_PRESETS), default='aaco',
                        help="aaco (A*-guided ACO, default), aco (the 'traditional' preset) "
                             'or astar (A* + smoothing only)')
    parser.add_argument('--preset', choices=sorted(PRESETS), default='default',
                        help="start from this configuration: default (the measured best), "
                             "paper (the paper's A*-ACO rules), traditional (its baseline)")
    parser.add_argument('--seed', type=int, default=None, metavar='N',
                        help='random seed (reproducible plans)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides',
                        help='override a configuration field, e.g. --set ant_count=20 '
                             '(repeatable; bools take true/false)')
    parser.add_argument('--occupied-threshold', type=int, default=65, metavar='V',
                        help='map_server maps: occupancy >= V is an obstacle (default 65)')
    parser.add_argument('--allow-unknown', action='store_true',
                        help='map_server maps: treat unknown cells as free')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--png', metavar='FILE', default=None,
                        help="draw map, inflation and paths to FILE (needs matplotlib: "
                             "pip install 'aaco_planner[plot]')")
    return parser


def _parse_value(name: str, text: str) -> Any:
    """Convert ``text`` to the type of configuration field ``name``."""
    spec = _FIELDS[name]
    if spec.type is bool:
        lowered = text.strip().lower()
        if lowered == 'true':
            return True
        if lowered == 'false':
            return False
        raise InvalidConfigError(f'{name} is a bool: use true or false, got {text!r}')
    if spec.type is int:
        try:
            return int(text)
        except ValueError:
            raise InvalidConfigError(f'{name} must be an integer, got {text!r}') from None
    if spec.type is float:
        try:
            return float(text)
        except ValueError:
            raise InvalidConfigError(f'{name} must be a number, got {text!r}') from None
    return text


def parse_set_options(items: Sequence[str]) -> dict[str, Any]:
    """
    Parse ``NAME=VALUE`` strings into typed configuration overrides.

    Parameters
    ----------
    items : sequence of str
        ``--set`` arguments; a later one wins over an earlier one.

    Returns
    -------
    dict
        ``{name: value}`` with each value of its field's type.

    Raises
    ------
    InvalidConfigError
        For a missing ``=``, an unknown name or a value of the wrong type.

    Examples
    --------
    >>> parse_set_options(['ant_count=20', 'astar_init=false', 'beta=5'])
    {'ant_count': 20, 'astar_init': False, 'beta': 5.0}

    """
    overrides: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise InvalidConfigError(f'--set expects NAME=VALUE, got {item!r}')
        if name not in _FIELDS:
            raise InvalidConfigError(
                f'unknown configuration field {name!r} in --set; valid names: '
                f'{", ".join(_FIELDS)}')
        overrides[name] = _parse_value(name, text)
    return overrides


def _build_config(args: argparse.Namespace) -> PlannerConfig:
    """Return the validated configuration for the command line."""
    preset, base = _ALGORITHM_PRESETS[args.algorithm]
    preset = preset or args.preset
    overrides = dict(base)
    if args.seed is not None:
        overrides['seed'] = args.seed
    overrides.update(parse_set_options(args.overrides))
    return PlannerConfig.preset(preset, **overrides)


def _load_grid(path_text: str, args: argparse.Namespace) -> tuple[GridMap, str]:
    """Load the map file; return the grid and its kind."""
    path = Path(path_text)
    suffix = path.suffix.lower()
    if suffix in _MAP_SERVER_SUFFIXES:
        loaded = load_map_server_yaml(path)
        return (loaded.to_grid(occupied_threshold=args.occupied_threshold,
                               allow_unknown=args.allow_unknown), 'map_server')
    if suffix in _MOVINGAI_SUFFIXES:
        return load_movingai_map(path), 'movingai'
    raise InvalidMapError(
        f'cannot tell the map format of {path_text!r}: use a map_server .yaml or a '
        'Moving AI .map file')


def _extent_text(grid: GridMap) -> str:
    """Return the map's extent in metres and cells, for "outside the map" messages."""
    x_max = grid.origin_x_m + grid.width * grid.resolution_m
    y_max = grid.origin_y_m + grid.height * grid.resolution_m
    return (f'x {grid.origin_x_m:.3f}..{x_max:.3f} m, y {grid.origin_y_m:.3f}..{y_max:.3f} m; '
            f'cells x 0..{grid.width - 1}, y 0..{grid.height - 1}')


def _point_to_cell(grid: GridMap, values: Sequence[str], world: bool,
                   what: str) -> tuple[tuple[int, int], tuple[float, float]]:
    """
    Turn ``--start``/``--goal`` X Y into a ``(row, col)`` cell and its exact world point.

    A point outside the map is refused here, with the point as given (not a
    clamped cell) and the map's extent.  In cell mode the world point is the
    cell's centre.
    """
    code = 'start_outside_map' if what == 'start' else 'goal_outside_map'
    if world:
        try:
            x_m, y_m = (float(v) for v in values)
        except ValueError:
            raise _UsageError(f'--{what} X Y must be numbers [m], got {" ".join(values)}') \
                from None
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise _UsageError(f'--{what} must be finite, got {" ".join(values)}')
        cell = grid.world_to_cell(x_m, y_m)
        if not grid.contains(*cell):
            raise _UsageError(f'{what} ({x_m:.3f}, {y_m:.3f}) m is outside the map '
                              f'({_extent_text(grid)})', code)
        return cell, (x_m, y_m)
    try:
        x, y = (int(v) for v in values)
    except ValueError:
        raise _UsageError(
            f'--{what} X Y must be integer cell indices (or use --world for metres), '
            f'got {" ".join(values)}') from None
    if not grid.contains(y, x):
        x_m, y_m = grid.cell_to_world(y, x)
        raise _UsageError(f'{what} cell x={x} y={y} (centre ({x_m:.3f}, {y_m:.3f}) m) is '
                          f'outside the map ({_extent_text(grid)})', code)
    return (y, x), grid.cell_to_world(y, x)


def _xy(cell: Sequence[int]) -> list[int]:
    """Return a ``(row, col)`` cell as ``[x, y]`` (the --start convention)."""
    return [int(cell[1]), int(cell[0])]


def _finite_or_none(value: float | None) -> float | None:
    """Return a JSON-safe float: None for None, inf or nan."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _result_json(result, grid: GridMap, args: argparse.Namespace, kind: str,
                 config: PlannerConfig, startup_s: float = 0.0) -> dict[str, Any]:
    """
    Return the ``--json`` object of a successful plan.

    ``time_s`` is the plan alone; ``startup_s`` the one-off loading (or first
    compiling) of the compiled kernels before it.

    ``path_world`` and ``length_m`` are the final polyline from the exact
    start to the exact goal (what the node publishes); ``length_cells`` is
    the planner's length between cell centres.
    """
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
        'map': str(args.map),
        'map_format': kind,
        'map_width': grid.width,
        'map_height': grid.height,
        'resolution_m': grid.resolution_m,
        'robot_radius_m': float(args.robot_radius),
    }


def _summary(result, grid: GridMap) -> str:
    """Return a short human-readable account of the plan."""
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
        f'  {result.reason}',
    ]
    return '\n'.join(lines)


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
    if not (math.isfinite(args.robot_radius) and args.robot_radius >= 0.0):
        return _fail(f'--robot-radius must be finite and >= 0, got {args.robot_radius}',
                     EXIT_BAD_INPUT, args, 'bad_argument')

    started = time.perf_counter()
    from .core import jit
    from .core.inflation import inflate
    from .core.planner import plan
    jit.warm_up()  # compile or load the kernels here, so time_s is the plan alone
    startup_s = time.perf_counter() - started

    try:
        config = _build_config(args)
        grid, kind = _load_grid(args.map, args)
        start_rc, start_xy = _point_to_cell(grid, args.start, args.world, 'start')
        goal_rc, goal_xy = _point_to_cell(grid, args.goal, args.world, 'goal')
        planning_grid = inflate(grid, args.robot_radius) if args.robot_radius > 0 else grid
        result = plan(planning_grid, start_rc, goal_rc, config)
    except _UsageError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT, args, exc.code)
    except NoPathError as exc:
        return _fail(str(exc), EXIT_NO_PATH, args, exc.code)
    except PlanningError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT, args, exc.code)

    # The same ends as the node's Path: the exact points, no sub-cell hooks.
    polyline = path_with_exact_ends(planning_grid, result.waypoints_world, start_xy, goal_xy)
    result = dataclasses.replace(result, waypoints_world=polyline,
                                 length_m=polyline_length_m(polyline))

    if args.png is not None:
        from .plotting import save_plan_png
        try:
            save_plan_png(args.png, grid, planning_grid, result)
        except (RuntimeError, OSError) as exc:
            return _fail(f'cannot write {args.png}: {exc}', EXIT_BAD_INPUT, args, 'png_failed')

    if args.json:
        print(json.dumps(_result_json(result, grid, args, kind, config, startup_s)))
    else:
        print(_summary(result, grid))
        if args.png is not None:
            print(f'  picture: {args.png}')
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
