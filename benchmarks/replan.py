"""
Replanning to the same goal (issue 12): a robot driven along its first path asks again every 2 m.

All plans in one run on one machine: the first plan (cold, it fills the cache), 20 replans
from points every 2 m along the first path (reusing the cached state of the goal), and for
each of those starts a cold plan (a planner without a cache) and A* + the same smoothing.
"""

from __future__ import annotations

import statistics
import sys
import time
from typing import Any

import numpy as np

from benchmarks import suite_real
from benchmarks.common import fmt_ms, md_table
from benchmarks.engine import far_pairs
from aaco_planner.core import jit
from aaco_planner.core.config import PlannerConfig
from aaco_planner.core.planner import Planner

__all__ = ['replan_markdown', 'points_along']

CACHE_MB = 400.0


def points_along(grid, waypoints_cells, spacing_m: float, count: int) -> list[tuple[int, int]]:
    """Return the cells of points every ``spacing_m`` along a polyline of cells."""
    pts = np.asarray(waypoints_cells, dtype=np.float64)
    seg = np.diff(pts, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1]) * grid.resolution_m
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    out = []
    for k in range(1, count + 1):
        d = k * spacing_m
        if d >= cum[-1]:
            break
        i = int(np.searchsorted(cum, d, side='right') - 1)
        t = (d - cum[i]) / lengths[i]
        p = pts[i] + t * seg[i]
        cell = (int(round(p[0])), int(round(p[1])))
        if grid.blocked[cell]:
            cell = (int(pts[i + 1][0]), int(pts[i + 1][1]))
        out.append(cell)
    return out


def _drive(grid, start, goal, config: PlannerConfig, replans: int) -> dict[str, Any]:
    planner = Planner(grid, replan_cache_mb=CACHE_MB)
    t0 = time.perf_counter()
    first = planner.plan(start, goal, config)
    t_first = time.perf_counter() - t0
    rows = []
    for cell in points_along(grid, first.waypoints_cells, 2.0, replans):
        t0 = time.perf_counter()
        again = planner.plan(cell, goal, config)
        t_again = time.perf_counter() - t0
        cold_planner = Planner(grid)
        t0 = time.perf_counter()
        cold = cold_planner.plan(cell, goal, config)
        t_cold = time.perf_counter() - t0
        ref = cold_planner.plan(cell, goal, config.replace(algorithm='astar'))
        rows.append({'start': cell, 't': t_again, 't_cold': t_cold, 'reused': again.reused,
                     'len': again.length_m, 'len_cold': cold.length_m, 'len_ref': ref.length_m})
    return {'t_first': t_first, 'first_len': first.length_m, 'rows': rows,
            'cache_mb': planner.cache.nbytes / 1e6}


def _cache_for_goals(grid, config: PlannerConfig, goals: int) -> float:
    planner = Planner(grid, replan_cache_mb=CACHE_MB)
    for start, goal in far_pairs(grid, goals, 21):
        planner.plan(start, goal, config)
    return planner.cache.nbytes / 1e6, len(planner.cache)


def replan_markdown(quick: bool) -> tuple[list[str], dict[str, Any]]:
    """Run the replanning benchmark; return the markdown body and the raw data."""
    jit.warm_up()
    replans = 8 if quick else 20
    cases = suite_real.ros_cases(quick=False, only='Nav2 warehouse')
    if not cases:
        return ['Nav2 warehouse map not available: skipped.'], {}
    case = cases[0]
    grid = case['grid']
    variants = [('defaults (replan_iterations 0)', PlannerConfig(seed=0)),
                ('replan_iterations 2', PlannerConfig(seed=0, replan_iterations=2)),
                ('warm_start, replan_iterations 2',
                 PlannerConfig(seed=0, warm_start=True, replan_iterations=2))]
    table, data = [], {}
    for tag, start, goal in case['pairs']:
        for label, config in variants:
            d = _drive(grid, start, goal, config, replans)
            rows = d['rows']
            t_med = statistics.median(r['t'] for r in rows)
            ratio_t = max(r['t'] for r in rows) / d['t_first']
            ratio_len = max(r['len'] / r['len_cold'] for r in rows)
            over_ref = sum(r['len'] > r['len_ref'] + 1e-9 for r in rows)
            data[f'{tag} {label}'] = d
            table.append([f'pair {tag}', label, fmt_ms(d['t_first']), fmt_ms(t_med),
                          f'{ratio_t:.3f}', fmt_ms(statistics.median(r['t_cold'] for r in rows)),
                          f'{ratio_len:.5f}', f'{over_ref} of {len(rows)}',
                          f'{sum(r["reused"] for r in rows)} of {len(rows)}'])
    mb, n = _cache_for_goals(grid, PlannerConfig(seed=0, warm_start=True), 10)
    lines = [f'Nav2 warehouse at full resolution ({grid.width} x {grid.height} cells), robot '
             f'radius {suite_real.ROBOT_RADIUS_M} m, {replans} replans from points every 2 m '
             'along the first path, same goal. "worst replan / first" is the slowest replan '
             'over the first plan\'s time (target <= 0.15); "worst length / cold" the '
             'largest ratio of a replan\'s length to a cold plan\'s from the same start '
             '(target <= 1.001); "longer than A* + smoothing" counts replans longer than '
             'the guide + the same smoothing from that start (target 0).', '']
    lines += md_table(['pair', 'configuration', 'first plan [ms]', 'replan median [ms]',
                       'worst replan / first', 'cold plan median [ms]', 'worst length / cold',
                       'longer than A* + smoothing', 'reused'], table)
    lines += ['', f'Cache after plans to {n} far-apart goals (warm_start on, so pheromone '
              f'is kept too): {mb:.1f} MB (target <= 150 MB for 10 goals).']
    data['cache_10_goals_mb'] = mb
    return lines, data


if __name__ == '__main__':
    body, _ = replan_markdown('--quick' in sys.argv)
    print('\n'.join(body))
