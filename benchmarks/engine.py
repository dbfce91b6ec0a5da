"""
The full-resolution engine (issue 9): real maps, memory, a 16 M-cell map, paper maps, start-up.

Every figure is measured in this run: times are medians of repeated plans
(interleaved per pair), ratios compare rows of the same run, peak memory is
the ``VmHWM`` of a fresh subprocess that loads, inflates and plans.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from benchmarks import optimal
from benchmarks import peers as bpeers
from benchmarks import suite_real
from benchmarks.common import fmt_ms, md_table, REPO
from benchmarks.maps import paper_maps
from aaco_planner.core import jit
from aaco_planner.core.astar import astar
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.errors import PlanningError
from aaco_planner.core.grid import GridMap
from aaco_planner.core.planner import Planner

__all__ = ['engine_markdown', 'far_pairs', 'synthetic_warehouse']

ENGINE_MAPS = ('Nav2 warehouse', 'AWS small warehouse')
#: Targets of issue 9 (seconds per plan with the defaults).
TARGET_S = {'Nav2 warehouse': 0.4, 'AWS small warehouse': 0.2}


def far_pairs(grid: GridMap, count: int, seed: int,
              min_fraction: float = 0.5) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """
    Draw ``count`` seeded start/goal pairs of the largest free component, far apart.

    Both cells are uniform among the component's cells; a pair is kept when the
    two are at least ``min_fraction`` of the component's bounding-box diagonal
    apart (Euclidean).
    """
    from skimage.measure import label
    free = ~grid.blocked
    lab = label(free, connectivity=1)
    counts = np.bincount(lab.ravel())
    counts[0] = 0
    rr, cc = np.nonzero(lab == counts.argmax())
    diag = float(np.hypot(rr.max() - rr.min(), cc.max() - cc.min()))
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        i, j = rng.integers(0, len(rr), size=2)
        a, b = (int(rr[i]), int(cc[i])), (int(rr[j]), int(cc[j]))
        if np.hypot(a[0] - b[0], a[1] - b[1]) >= min_fraction * diag:
            out.append((a, b))
    return out


def _median(values):
    return statistics.median(values) if values else float('nan')


def _real_maps(quick: bool) -> tuple[list[str], list[dict[str, Any]]]:
    repeats = 3 if quick else 5
    n_random = 2 if quick else 6
    pyastar = next((p for p in bpeers.available_peers() if p.name.startswith('pyastar2d')),
                   None)
    rows, data = [], []
    for name in ENGINE_MAPS:
        cases = suite_real.ros_cases(quick=False, only=name)
        if not cases:
            continue
        case = cases[0]
        grid = case['grid']
        planner = Planner(grid)
        pairs = [(tag, s, g) for tag, s, g in case['pairs']]
        pairs += [(f'R{k}', s, g) for k, (s, g) in enumerate(far_pairs(grid, n_random, 9))]
        for tag, start, goal in pairs:
            rec: dict[str, Any] = {'map': name, 'pair': tag, 'start': start, 'goal': goal}
            t_aaco, t_ref, t_astar, t_peer = [], [], [], []
            res = ref = None
            for rep in range(repeats):
                cfg = PlannerConfig(seed=rep)
                t0 = time.perf_counter()
                res = planner.plan(start, goal, cfg)
                t_aaco.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                ref = planner.plan(start, goal, cfg.replace(algorithm='astar'))
                t_ref.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                _, cost = astar(grid.blocked, start, goal)
                t_astar.append(time.perf_counter() - t0)
                if pyastar is not None:
                    t0 = time.perf_counter()
                    pyastar.run(grid.blocked, start, goal)
                    t_peer.append(time.perf_counter() - t0)
                rec.setdefault('arrived', []).append(res.ants_arrived / max(res.ants_total, 1))
                rec.setdefault('gain', []).append(1.0 - res.length_cells / ref.length_cells)
                rec.setdefault('source', []).append(res.source)
            rec.update(t_aaco=_median(t_aaco), t_ref=_median(t_ref), t_astar=_median(t_astar),
                       t_peer=_median(t_peer), length_m=res.length_m, ref_length_m=ref.length_m,
                       iterations_run=res.iterations_run, time_field_s=res.time_field_s,
                       time_colony_s=res.time_colony_s, time_smoothing_s=res.time_smoothing_s)
            data.append(rec)
            rows.append([
                f'{name} {tag}', fmt_ms(rec['t_aaco']),
                f'{fmt_ms(res.time_field_s)} / {fmt_ms(res.time_colony_s)} / '
                f'{fmt_ms(res.time_smoothing_s)}',
                fmt_ms(rec['t_ref']), fmt_ms(rec['t_astar']),
                fmt_ms(rec['t_peer']) if t_peer else 'n/a',
                f'{100 * min(rec["arrived"]):.1f} %',
                f'{res.length_m:.3f} / {ref.length_m:.3f}',
                f'{100 * _median(rec["gain"]):+.2f} % '
                f'({sum(g > 1e-9 for g in rec["gain"])}/{len(rec["gain"])} shorter, '
                f'{sum(g < -1e-9 for g in rec["gain"])} longer)',
            ])
    header = ['map / pair', 'A*-ACO [ms]', 'field / colony / smoothing [ms]',
              'A* + same smoothing [ms]', 'A* alone [ms]', 'pyastar2d [ms]',
              'ants arrived (worst run)', 'length A*-ACO / A*+smoothing [m] (seed 0..)',
              'A*-ACO shorter by (median; runs)']
    lines = [f'Full resolution, robot radius {suite_real.ROBOT_RADIUS_M} m, the defaults '
             f'(`PlannerConfig(seed=k)`), {repeats} repeats per pair, interleaved. Pairs A and '
             f'B follow the ROS rule of `ros_maps.md`; R0.. are seeded random pairs of the '
             f'largest component at least half its bounding-box diagonal apart. "A* + same '
             f'smoothing" is `algorithm="astar"` with the same smoothing settings; "A* '
             f'alone" is our compiled 8-connected A* (no smoothing), pyastar2d cuts corners.', '']
    lines += md_table(header, rows)
    summary = []
    for name in ENGINE_MAPS:
        mine = [d for d in data if d['map'] == name]
        if not mine:
            continue
        worst = max(d['t_aaco'] for d in mine)
        ratio = max(d['t_astar'] / d['t_peer'] for d in mine) if mine[0]['t_peer'] == \
            mine[0]['t_peer'] else float('nan')
        longer = sum(sum(g < -1e-9 for g in d['gain']) for d in mine)
        shorter_pairs = sum(_median(d['gain']) > 1e-9 for d in mine)
        summary.append(
            f'- {name}: slowest pair {fmt_ms(worst)} ms per plan (target '
            f'{TARGET_S[name] * 1e3:.0f} ms); A* / pyastar2d at most {ratio:.2f}x; ants '
            f'arrived >= {100 * min(min(d["arrived"]) for d in mine):.1f} %; A*-ACO '
            f'longer than A* + smoothing in {longer} runs; shorter (median) on '
            f'{shorter_pairs} of {len(mine)} pairs.')
    return lines + [''] + summary, data


_MEMORY_SCRIPT = r'''
import json, sys, time
import pathlib
sys.path.insert(0, sys.argv[1])
def hwm():
    for line in pathlib.Path('/proc/self/status').read_text().splitlines():
        if line.startswith('VmHWM:'):
            return float(line.split()[1]) / 1024.0
from aaco_planner.core import jit
from aaco_planner.core.planner import Planner
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.errors import PlanningError
jit.warm_up()
after_import = hwm()
kind = sys.argv[2]
t0 = time.perf_counter()
if kind == 'synthetic':
    from benchmarks.engine import synthetic_warehouse
    grid, start, goal = synthetic_warehouse(int(sys.argv[3]))
else:
    from benchmarks import suite_real
    case = suite_real.ros_cases(quick=True, only=kind)[0]
    grid = case['grid']
    _, start, goal = case['pairs'][0]
t_load = time.perf_counter() - t0
times = []
planner = Planner(grid)
for seed in range(int(sys.argv[4])):
    t0 = time.perf_counter()
    r = planner.plan(start, goal, PlannerConfig(seed=seed))
    times.append(time.perf_counter() - t0)
print(json.dumps({'after_import_mb': after_import, 'peak_mb': hwm(), 'load_s': t_load,
                  'times': times, 'shape': list(grid.shape), 'length_m': r.length_m,
                  'arrived': r.ants_arrived, 'ants': r.ants_total, 'source': r.source}))
'''


def _memory_run(kind: str, size: int, repeats: int) -> dict[str, Any]:
    out = subprocess.run([sys.executable, '-c', _MEMORY_SCRIPT, str(REPO), kind, str(size),
                          str(repeats)], capture_output=True, text=True, cwd=REPO)
    if out.returncode != 0:
        return {'error': out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def synthetic_warehouse(size: int = 4000, resolution_m: float = 0.05):
    """
    Return ``(inflated grid, start, goal)`` of a synthetic warehouse of ``size`` x ``size`` cells.

    Rack rows 1 m deep with 3 m aisles, 20 m racks with 4 m cross aisles, an
    outer wall; inflated by 0.3 m.  Start and goal are opposite corners.
    """
    from aaco_planner.core.inflation import inflate
    blocked = np.zeros((size, size), dtype=bool)
    blocked[:, :2] = blocked[:, -2:] = blocked[:2, :] = blocked[-2:, :] = True
    rack, aisle = int(1.0 / resolution_m), int(3.0 / resolution_m)
    length, cross = int(20.0 / resolution_m), int(4.0 / resolution_m)
    margin = int(5.0 / resolution_m)
    for r0 in range(margin, size - margin, rack + aisle):
        for c0 in range(margin, size - margin, length + cross):
            blocked[r0:r0 + rack, c0:min(c0 + length, size - margin)] = True
    grid = inflate(GridMap(blocked, resolution_m), 0.3)
    return grid, (margin // 2, margin // 2), (size - margin // 2, size - margin // 2)


def _memory(quick: bool) -> tuple[list[str], dict[str, Any]]:
    repeats = 2 if quick else 3
    runs = {name: _memory_run(name, 0, repeats) for name in ENGINE_MAPS
            if suite_real.map_file(suite_real.ROS_MAPS[name]) is not None}
    size = 2000 if quick else 4000
    runs[f'synthetic {size}x{size}'] = _memory_run('synthetic', size, repeats)
    rows = []
    for name, r in runs.items():
        if 'error' in r:
            rows.append([name, 'failed: ' + ' '.join(r['error']), '', '', '', ''])
            continue
        rows.append([name, f'{r["shape"][0]} x {r["shape"][1]}',
                     f'{r["after_import_mb"]:.0f}', f'{r["peak_mb"]:.0f}',
                     fmt_ms(statistics.median(r['times'])),
                     f'{r["arrived"]}/{r["ants"]}'])
    lines = ['Each row is a fresh subprocess: import and warm the kernels, load and inflate '
             f'the map, plan pair A (synthetic: corner to corner) {repeats} times with the '
             'defaults. Peak = VmHWM of the process, everything included.', '']
    lines += md_table(['map', 'cells', 'after import + warm-up [MB]', 'peak [MB]',
                       'plan median [ms]', 'ants arrived (last plan)'], rows)
    return lines, runs


def _paper(quick: bool) -> tuple[list[str], dict[str, Any]]:
    rows, data = [], {}
    for family in ('20x20', '30x30'):
        maps = paper_maps(family, 3 if quick else None)
        seeds = 1 if quick else 3
        t_def, t_trad, ratios = [], [], []
        trad_failed = 0
        for pm in maps:
            grid = GridMap(pm.blocked, 1.0)
            best = optimal.cell_centre_optimum(pm.blocked, pm.start, pm.goal)
            planner = Planner(grid)
            for seed in range(seeds):
                t0 = time.perf_counter()
                r = planner.plan(pm.start, pm.goal, PlannerConfig(seed=seed))
                t_def.append(time.perf_counter() - t0)
                ratios.append(r.length_cells / best)
                t0 = time.perf_counter()
                try:
                    planner.plan(pm.start, pm.goal,
                                 PlannerConfig.preset('traditional', seed=seed))
                except PlanningError:
                    trad_failed += 1  # no ant arrived: timed all the same
                t_trad.append(time.perf_counter() - t0)
        data[family] = {'t_default': _median(t_def), 't_traditional': _median(t_trad),
                        'mean_ratio': float(np.mean(ratios)), 'runs': len(ratios),
                        'traditional_failed': trad_failed}
        rows.append([family, len(maps), fmt_ms(_median(t_def)), f'{np.mean(ratios):.4f}',
                     fmt_ms(_median(t_trad)), f'{_median(t_trad) / _median(t_def):.1f}x',
                     f'{trad_failed} of {len(t_trad)}'])
    lines = ['The paper-size maps of `tables.md`, the defaults against the `traditional` '
             'preset; length as a multiple of the best strict cell-centre path '
             '(`optimal.cell_centre_optimum`). Targets: <= 3 ms, <= 1.005, traditional >= 4x '
             'slower.', '']
    lines += md_table(['maps', 'count', 'defaults median [ms]', 'mean length / optimum',
                       'traditional ACO median [ms]', 'traditional / defaults',
                       'traditional: no ant arrived'], rows)
    return lines, data


_STARTUP_SCRIPT = r'''
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
from aaco_planner.core import jit
import aaco_planner.core.planner  # noqa: F401 - registers every kernel
t1 = time.perf_counter()
jit.warm_up()
print(t1 - t0, time.perf_counter() - t1)
'''


def _startup() -> tuple[list[str], dict[str, Any]]:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        env['NUMBA_CACHE_DIR'] = cache
        runs = []
        for label in ('cold cache', 'warm cache', 'warm cache'):
            out = subprocess.run([sys.executable, '-c', _STARTUP_SCRIPT, str(REPO)],
                                 capture_output=True, text=True, env=env, cwd=REPO)
            imp, warm = (float(v) for v in out.stdout.split())
            runs.append((label, imp, warm))
    lines = ['A fresh process imports the planner and compiles (cold: an empty '
             '`NUMBA_CACHE_DIR`) or loads (warm) every kernel with `jit.warm_up()`. '
             'The node does the same before it announces it is ready; its own start-up '
             'time, from exec to its ready log line, is quoted in the README.', '']
    lines += md_table(['run', 'import [s]', 'warm-up [s]'],
                      [[label, f'{a:.2f}', f'{b:.2f}'] for label, a, b in runs])
    return lines, {'runs': runs}


def engine_markdown(quick: bool) -> tuple[list[str], dict[str, Any]]:
    """Run every engine section; return the markdown body and the raw data."""
    jit.warm_up()
    body, data = [], {}
    for title, fn in (('Real maps at full resolution', lambda: _real_maps(quick)),
                      ('Memory (fresh processes)', lambda: _memory(quick)),
                      ('Paper-size maps', lambda: _paper(quick)),
                      ('Start-up', _startup)):
        t0 = time.perf_counter()
        lines, data[title] = fn()
        body += [f'## {title}', ''] + lines + ['', f'({time.perf_counter() - t0:.0f} s)', '']
        print(f'engine: {title} done', flush=True)
    return body, data


if __name__ == '__main__':
    lines, _ = engine_markdown('--quick' in sys.argv)
    print('\n'.join(lines))
