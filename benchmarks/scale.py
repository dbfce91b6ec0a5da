"""
Planning time and memory against map size, one fresh subprocess per map.

Each case plans A*-ACO (``paper`` preset) and A* + smoothing between a stated
pair of cells.  The subprocess reports the median of the repeated plans with
the time split, the peak of ``tracemalloc`` during one extra plan (numpy
reports its buffers to tracemalloc) and the process's peak resident set size
(``VmHWM`` of ``/proc/self/status``, which a fresh process starts anew; the
``ru_maxrss`` of ``resource.getrusage`` is used where /proc is missing, but
on Linux it carries over the parent's peak across ``exec``) after loading the
map and after planning.

Run one case by hand: ``python -m benchmarks.scale CASE REPEATS``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time
import tracemalloc
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

__all__ = ['CASES', 'run_scale', 'scale_markdown']

#: name -> (kind, source)
CASES: dict[str, tuple[str, str]] = {
    '20x20 random (map 0)': ('paper', '20x20'),
    '30x30 random (map 0)': ('paper', '30x30'),
    'Moving AI random-32-32-20': ('movingai', 'random-32-32-20'),
    'Moving AI den312d': ('movingai', 'den312d'),
    'Moving AI warehouse-10-20-10-2-1': ('movingai', 'warehouse-10-20-10-2-1'),
    'turtlebot3 world': ('ros', 'turtlebot3 world'),
    'Nav2 depot': ('ros_extra', 'ros/nav2_bringup/depot.yaml'),
    'Nav2 warehouse': ('ros', 'Nav2 warehouse'),
    'AWS small warehouse': ('ros', 'AWS small warehouse'),
}
QUICK_CASES = ['20x20 random (map 0)', '30x30 random (map 0)', 'Moving AI den312d',
               'turtlebot3 world', 'AWS small warehouse']


def _load(name: str):
    """Return ``(grid, start, goal, pair note)`` of a case (inflated for ROS maps)."""
    from benchmarks import maps as bmaps
    from benchmarks import suite_real
    from aaco_planner.core import GridMap
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml, load_movingai_map, \
        load_movingai_scenarios
    kind, source = CASES[name]
    if kind == 'paper':
        pm = bmaps.paper_maps(source, 1)[0]
        return GridMap(pm.blocked, 1.0, 0.0, 0.0), pm.start, pm.goal, 'corner to corner'
    if kind == 'movingai':
        path = suite_real.map_file(f'movingai/{source}.map', f'movingai/{source}-even-1.scen')
        if path is None:
            raise FileNotFoundError(suite_real.SKIPPED[-1])
        grid = load_movingai_map(path)
        scen = load_movingai_scenarios(path.with_name(f'{source}-even-1.scen'))
        s = max(scen, key=lambda x: x.optimal_length)
        return (grid, (s.start_y, s.start_x), (s.goal_y, s.goal_x),
                'longest scenario of even-1')
    if kind == 'ros_extra':
        path = suite_real.map_file(source)
        if path is None:
            raise FileNotFoundError(suite_real.SKIPPED[-1])
        grid = inflate(load_map_server_yaml(path).to_grid(), suite_real.ROBOT_RADIUS_M)
        case = suite_real.ros_cases_for(grid, source)
    else:
        cases = suite_real.ros_cases(True, only=source)
        if not cases:
            raise FileNotFoundError(suite_real.SKIPPED[-1])
        case = cases[0]
    tag, start, goal = case['pairs'][0]
    return case['grid'], start, goal, f'pair {tag} of the ROS rule'


def _peak_rss_mb() -> float:
    try:
        for line in Path('/proc/self/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _worker(name: str, repeats: int) -> dict[str, Any]:
    from aaco_planner.core import PlannerConfig
    from aaco_planner.core.planner import plan
    grid, start, goal, note = _load(name)
    rss_load = _peak_rss_mb()
    out: dict[str, Any] = {'name': name, 'shape': list(grid.shape),
                           'cells': int(grid.blocked.size),
                           'free': int((~grid.blocked).sum()), 'start': list(start),
                           'goal': list(goal), 'note': note}
    for label, cfg in (('aaco', PlannerConfig.preset('paper', seed=0)),
                       ('astar_smooth', PlannerConfig.preset('paper', algorithm='astar'))):
        plan(grid, start, goal, cfg)  # warm-up
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = plan(grid, start, goal, cfg)
            times.append((time.perf_counter() - t0, r.time_total_s, r.time_astar_s,
                          r.time_colony_s, r.time_smoothing_s))
        med = [statistics.median(t[i] for t in times) for i in range(5)]
        out[label] = {'wall_s': med[0], 'total_s': med[1], 'astar_s': med[2],
                      'colony_s': med[3], 'smoothing_s': med[4],
                      'length_cells': r.length_cells, 'length_m': r.length_m,
                      'raw_length_cells': r.raw_length_cells,
                      'iterations_run': r.iterations_run}
    rss_plan = _peak_rss_mb()
    tracemalloc.start()
    plan(grid, start, goal, PlannerConfig.preset('paper', seed=0))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    out['tracemalloc_peak_mb'] = peak / 2**20
    out['rss_after_load_mb'] = rss_load
    out['rss_peak_mb'] = rss_plan
    return out


def _available(name: str) -> bool:
    """Tell whether a case's map is there (a missing one is noted in SKIPPED)."""
    from benchmarks import suite_real
    kind, source = CASES[name]
    if kind == 'movingai':
        return suite_real.map_file(f'movingai/{source}.map',
                                   f'movingai/{source}-even-1.scen') is not None
    if kind == 'ros_extra':
        return suite_real.map_file(source) is not None
    if kind == 'ros':
        return suite_real.map_file(suite_real.ROS_MAPS[source]) is not None
    return True


def run_scale(quick: bool, repeats: int) -> list[dict[str, Any]]:
    """Run every case whose map is there in its own subprocess; return the parsed reports."""
    names = [name for name in (QUICK_CASES if quick else list(CASES)) if _available(name)]
    out = []
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    for name in names:
        proc = subprocess.run([sys.executable, '-m', 'benchmarks.scale', name, str(repeats)],
                              cwd=REPO, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            out.append({'name': name, 'error': proc.stderr.strip().splitlines()[-1:]})
            continue
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


def scale_markdown(data: list[dict[str, Any]], repeats: int) -> list[str]:
    """Return the scale table."""
    from benchmarks.common import md_table
    lines = ['## Scale: planning time and memory against map size', '',
             f'One subprocess per map; medians of {repeats} plans after one warm-up; ROS maps '
             'inflated by 0.3 m. Memory: tracemalloc peak during one A*-ACO plan, and the '
             'process\'s peak RSS (`VmHWM`) after loading and after all plans (Python, '
             'numpy and the map included).', '']
    header = ['map', 'cells (H×W)', 'free cells', 'start → goal', 'path [cells]',
              'A*-ACO time [ms]', 'A* / colony / smoothing [ms]', 'colony iterations run',
              'A* + smoothing [ms]', 'tracemalloc peak [MB]', 'RSS load → peak [MB]']
    rows = []
    for d in data:
        if 'error' in d:
            rows.append([d['name'], 'failed: ' + ' '.join(d['error'])] + [''] * 9)
            continue
        a = d['aaco']
        rows.append([
            d['name'], f'{d["cells"]} ({d["shape"][0]}×{d["shape"][1]})', d['free'],
            f'{tuple(d["start"])} → {tuple(d["goal"])} ({d["note"]})',
            f'{a["length_cells"]:.1f}', f'{a["total_s"] * 1e3:.1f}',
            f'{a["astar_s"] * 1e3:.1f} / {a["colony_s"] * 1e3:.1f} / '
            f'{a["smoothing_s"] * 1e3:.1f}', a['iterations_run'],
            f'{d["astar_smooth"]["total_s"] * 1e3:.1f}', f'{d["tracemalloc_peak_mb"]:.1f}',
            f'{d["rss_after_load_mb"]:.0f} → {d["rss_peak_mb"]:.0f}'])
    lines += md_table(header, rows)
    lines.append('')
    return lines


if __name__ == '__main__':
    print(json.dumps(_worker(sys.argv[1], int(sys.argv[2]))))
