"""Shared helpers of the benchmarks: environment header, one timed plan, statistics, tables."""

from __future__ import annotations

import datetime
import math
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import time
from typing import Any, Iterable, NamedTuple, Sequence

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from aaco_planner.core import GridMap, PlannerConfig, PlanningError  # noqa: E402
from aaco_planner.core.line_of_sight import segments_clear  # noqa: E402
from aaco_planner.core.planner import plan  # noqa: E402

__all__ = ['REPO', 'environment_lines', 'Run', 'timed_plan', 'summary', 'fmt_ms', 'md_table',
           'ROWS', 'row_config']


def _version(module: str) -> str:
    try:
        mod = __import__(module)
    except ImportError:
        return 'not installed'
    return str(getattr(mod, '__version__', 'unknown'))


def _dist_version(name: str) -> str:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001 - any metadata problem means unknown
        return 'not installed'


def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def _git_commit() -> str:
    try:
        sha = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--', 'aaco_planner'],
                               cwd=REPO, capture_output=True, text=True).stdout.strip()
        return sha + (' (aaco_planner/ has uncommitted changes)' if dirty else '')
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def environment_lines(command: str) -> list[str]:
    """Return the markdown lines that say where and how results were produced."""
    import aaco_planner
    return [
        f'- Date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}',
        f'- Command: `{command}`',
        f'- Machine: {_cpu_model()}, {os.cpu_count()} logical cores '
        f'(shared with other work while measured), {platform.system()} {platform.release()}',
        f'- Python {platform.python_version()}, numpy {np.__version__}, '
        f'aaco_planner {getattr(aaco_planner, "__version__", "?")} at commit {_git_commit()}',
        f'- matplotlib {_version("matplotlib")}, pyastar2d {_dist_version("pyastar2d")}, '
        f'scikit-image {_dist_version("scikit-image")}, '
        f'pathfinding {_dist_version("pathfinding")}',
        f'- OPENBLAS_CORETYPE={os.environ.get("OPENBLAS_CORETYPE", "(unset)")}',
    ]


class Run(NamedTuple):
    """One plan as the benchmark records it."""

    ok: bool
    error: str
    length_cells: float
    raw_length_cells: float
    iterations: int
    iterations_run: int
    dead_ants: int
    time_total_s: float
    wall_s: float
    time_astar_s: float
    time_colony_s: float
    time_smoothing_s: float
    collision_free: bool
    history: Any
    waypoints: Any
    raw_cells: Any
    source: str = ''


def _collision_free(blocked: np.ndarray, waypoints: np.ndarray) -> bool:
    if len(waypoints) < 2:
        return True
    return bool(segments_clear(blocked, waypoints[:-1], waypoints[1:]).all())


def timed_plan(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
               config: PlannerConfig) -> Run:
    """Plan once; time it from outside too; check every returned segment (strict test)."""
    t0 = time.perf_counter()
    try:
        result = plan(grid, start, goal, config)
    except PlanningError as exc:
        wall = time.perf_counter() - t0
        nan = math.nan
        return Run(False, f'{exc.code}: {exc}', nan, nan, 0, 0, 0, nan, wall, nan, nan, nan,
                   True, None, None, None, '')
    wall = time.perf_counter() - t0
    ok = (tuple(result.waypoints_cells[0]) == tuple(start)
          and tuple(result.waypoints_cells[-1]) == tuple(goal))
    return Run(ok, '' if ok else 'endpoints differ', result.length_cells,
               result.raw_length_cells, result.iterations, result.iterations_run,
               result.dead_ants, result.time_total_s, wall, result.time_astar_s,
               result.time_colony_s, result.time_smoothing_s,
               _collision_free(grid.blocked, result.waypoints_cells),
               np.asarray(result.best_length_per_iteration), result.waypoints_cells,
               result.raw_cells, str(getattr(result, 'source', '')))


def summary(values: Iterable[float]) -> dict[str, float]:
    """Return median, mean, sd, min, max and n of the finite values."""
    vals = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return {'n': 0, 'median': math.nan, 'mean': math.nan, 'sd': math.nan,
                'min': math.nan, 'max': math.nan}
    return {'n': len(vals), 'median': statistics.median(vals), 'mean': statistics.fmean(vals),
            'sd': statistics.stdev(vals) if len(vals) > 1 else 0.0,
            'min': min(vals), 'max': max(vals)}


def fmt_ms(seconds: float) -> str:
    """Format seconds as milliseconds."""
    return '–' if not math.isfinite(seconds) else f'{seconds * 1e3:.1f}'


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """Return markdown lines of a table."""
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for row in rows:
        out.append('| ' + ' | '.join(str(x) for x in row) + ' |')
    return out


#: Rows of Tables 1 and 2: (label, preset, overrides).
ROWS: list[tuple[str, str, dict[str, Any]]] = [
    ('traditional ACO', 'traditional', {}),
    ('A*-ACO', 'paper', {}),
    ('A* alone', 'paper', {'algorithm': 'astar', 'smoothing': 'none'}),
    ('A* + smoothing', 'paper', {'algorithm': 'astar'}),
    ('A*-ACO without A* init (1)', 'paper', {'astar_init': False}),
    ('A*-ACO without bidirectional heuristic (2)', 'paper', {'heuristic': 'goal'}),
    ('A*-ACO without smoothing (3)', 'paper', {'smoothing': 'none'}),
    ('A*-ACO without elite (4)', 'paper', {'elite_weight': 0.0}),
    ('A*-ACO without pruning (5)', 'paper', {'pruning_k': 8}),
    ('A*-ACO without stagnation stop', 'paper', {'stagnation_limit': 0}),
]


def row_config(preset: str, overrides: dict[str, Any], seed: int) -> PlannerConfig:
    """Return the configuration of one table row with a seed."""
    return PlannerConfig.preset(preset, **overrides, seed=seed)
