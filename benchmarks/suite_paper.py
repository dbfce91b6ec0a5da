"""Tables 1 and 2 on the paper-size random maps, with ablations, limits and the issue-2 targets."""

from __future__ import annotations

import math
import statistics
from typing import Any

from benchmarks import maps as bmaps
from benchmarks import optimal
from benchmarks.common import fmt_ms, md_table, ROWS, row_config, summary, timed_plan
from aaco_planner.core import GridMap, PlannerConfig

__all__ = ['PAPER', 'run_family', 'family_markdown', 'targets_markdown']

#: The paper's Tables 1 and 2 (MATLAB, unknown hardware): time [s], length [cells], iterations.
PAPER = {
    '20x20': {'traditional ACO': (2.54, 30.62, 14.47), 'A*-ACO': (0.67, 29.36, 5.23),
              'ACO of ref. [13]': (0.71, 30.40, 8.47)},
    '30x30': {'traditional ACO': (12.38, 44.48, 54.97), 'A*-ACO': (1.06, 41.72, 9.57),
              'ACO of ref. [13]': (1.38, 42.82, 14.33)},
}


def map_limits(pm: bmaps.PaperMap) -> dict[str, float]:
    """Return the three limits of one map [cells]."""
    octile = optimal.octile_length(pm.blocked, pm.start, pm.goal)
    return {
        'octile': octile,
        'centre': optimal.cell_centre_optimum(pm.blocked, pm.start, pm.goal),
        'any_angle': optimal.any_angle_optimum(pm.blocked, pm.start, pm.goal, octile),
    }


def run_family(family: str, map_count: int | None, seeds: int) -> dict[str, Any]:
    """Run every row on every map of a family with ``seeds`` seeds each, interleaved."""
    maps = bmaps.paper_maps(family, map_count)
    limits = [map_limits(pm) for pm in maps]
    # Warm up imports and caches outside the measurement.
    warm = GridMap(maps[0].blocked, 1.0, 0.0, 0.0)
    timed_plan(warm, maps[0].start, maps[0].goal, PlannerConfig.preset('paper', seed=0))
    runs: dict[str, list[tuple[int, int, Any]]] = {label: [] for label, _, _ in ROWS}
    for mi, pm in enumerate(maps):
        grid = GridMap(pm.blocked, 1.0, 0.0, 0.0)
        for seed in range(seeds):
            for label, preset, overrides in ROWS:
                run = timed_plan(grid, pm.start, pm.goal, row_config(preset, overrides, seed))
                runs[label].append((mi, seed, run))
    return {'family': family, 'maps': maps, 'limits': limits, 'runs': runs, 'seeds': seeds}


def _pm(stats: dict[str, float], scale: float = 1.0, digits: int = 2) -> str:
    if stats['n'] == 0:
        return '–'
    return f'{stats["mean"] * scale:.{digits}f} ± {stats["sd"] * scale:.{digits}f}'


def _row_stats(data: dict[str, Any], label: str) -> dict[str, Any]:
    limits = data['limits']
    rows = data['runs'][label]
    ok = [(mi, r) for mi, _, r in rows if r.ok]
    return {
        'time': summary(r.time_total_s for _, r in ok),
        'wall': summary(r.wall_s for _, r in ok),
        'length': summary(r.length_cells for _, r in ok),
        'ratio_centre': summary(r.length_cells / limits[mi]['centre'] for mi, r in ok),
        'ratio_any': summary(r.length_cells / limits[mi]['any_angle'] for mi, r in ok),
        'iterations': summary(r.iterations for _, r in ok),
        'iterations_run': summary(r.iterations_run for _, r in ok),
        'dead': summary(r.dead_ants for _, r in ok),
        'success': len(ok) / max(1, len(rows)),
        'n': len(rows),
        'collisions': sum(1 for _, r in ok if not r.collision_free),
        'colony_won': sum(1 for _, r in ok if r.source == 'colony') / max(1, len(ok)),
        'errors': sorted({r.error for _, _, r in rows if not r.ok}),
    }


def family_markdown(data: dict[str, Any], table_no: int) -> list[str]:
    """Return the markdown of one table."""
    family = data['family']
    fam = bmaps.FAMILIES[family]
    maps = data['maps']
    lim = data['limits']
    lines = [
        f'## Table {table_no}: {family}, {fam.obstacle_count} obstacle cells '
        f'({100 * fam.obstacle_count / fam.size ** 2:.1f} %), {len(maps)} maps × '
        f'{data["seeds"]} seeds',
        '',
        f'Maps: seeds {maps[0].seed}..{maps[-1].seed} of `benchmarks/maps.py` '
        f'(draws per map: {", ".join(str(m.draws) for m in maps)}); start (0, 0), goal '
        f'({fam.size - 1}, {fam.size - 1}); the paper\'s parameters (50 ants, 100 iterations, '
        'α 1, β 7, ρ 0.9, Q 1); planner seeds 0..'
        f'{data["seeds"] - 1}. Limits over the maps: octile (8-connected optimum) '
        f'{statistics.fmean(x["octile"] for x in lim):.2f}, best strict cell-centre path '
        f'{statistics.fmean(x["centre"] for x in lim):.2f}, exact any-angle '
        f'{statistics.fmean(x["any_angle"] for x in lim):.2f} cells (means); cell-centre / '
        f'any-angle = {statistics.fmean(x["centre"] / x["any_angle"] for x in lim):.4f}.',
        '',
        'Time = `PlanResult.time_total_s` (A* included) per plan; wall = measured around '
        '`plan()`; length = returned path [cells]; iterations = iteration at which the final '
        'best was first found (0 = the A* path won); dead = dead ants per plan (of 50 × '
        'iterations run).',
        '',
    ]
    header = ['algorithm', 'time median [ms]', 'time mean ± sd [ms]', 'wall median [ms]',
              'length mean ± sd', 'length / cell-centre opt', 'length / any-angle opt',
              'iterations mean ± sd', 'iterations run', 'success', 'dead ants',
              'colony path returned', 'paper: time [s], length, iterations']
    rows = []
    for label, _, _ in ROWS:
        s = _row_stats(data, label)
        paper = PAPER[family].get(label)
        rows.append([
            label, fmt_ms(s['time']['median']), _pm(s['time'], 1e3, 1),
            fmt_ms(s['wall']['median']), _pm(s['length']),
            _pm(s['ratio_centre'], digits=4), _pm(s['ratio_any'], digits=4),
            _pm(s['iterations']), f'{s["iterations_run"]["mean"]:.1f}',
            f'{100 * s["success"]:.0f} % of {s["n"]}', f'{s["dead"]["mean"]:.1f}',
            f'{100 * s["colony_won"]:.0f} %' if 'ACO' in label else '–',
            '–' if paper is None else f'{paper[0]}, {paper[1]}, {paper[2]}'])
    ref = PAPER[family]['ACO of ref. [13]']
    rows.append(['(paper) ACO of its ref. [13]', '', '', '', '', '', '', '', '', '', '', '',
                 f'{ref[0]}, {ref[1]}, {ref[2]}'])
    lines += md_table(header, rows)
    problems = []
    for label, _, _ in ROWS:
        s = _row_stats(data, label)
        if s['collisions']:
            problems.append(f'{label}: {s["collisions"]} paths fail the strict test')
        if s['errors']:
            problems.append(f'{label}: failures {"; ".join(s["errors"])}')
    lines += ['', 'Every returned path was checked segment by segment with the strict exact '
              'test on the map: ' + ('; '.join(problems) if problems else
                                     'all clear, endpoints right.') + '. "Colony path '
              'returned": share of runs whose returned path came from the ants rather than '
              'from A* (`PlanResult.source`).', '']
    lines += ablation_markdown(data)
    return lines


def _paired(a: list[float], b: list[float]) -> tuple[float, float]:
    diffs = [x - y for x, y in zip(a, b) if math.isfinite(x) and math.isfinite(y)]
    if not diffs:
        return math.nan, math.nan
    se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else 0.0
    return statistics.fmean(diffs), se


def ablation_markdown(data: dict[str, Any]) -> list[str]:
    """Return what switching each improvement off does, paired with A*-ACO (map, seed)."""
    base = data['runs']['A*-ACO']
    base_len = [r.length_cells if r.ok else math.nan for _, _, r in base]
    base_t = [r.time_total_s if r.ok else math.nan for _, _, r in base]
    rows = []
    for label, _, _ in ROWS:
        if not label.startswith('A*-ACO without'):
            continue
        runs = data['runs'][label]
        length = [r.length_cells if r.ok else math.nan for _, _, r in runs]
        times = [r.time_total_s if r.ok else math.nan for _, _, r in runs]
        mean, se = _paired(length, base_len)
        ratio = statistics.median(a / b for a, b in zip(times, base_t)
                                  if math.isfinite(a) and math.isfinite(b))
        if mean > 2 * se and mean > 1e-9:
            verdict = 'helps: paths longer without it'
        elif mean < -2 * se and mean < -1e-9:
            verdict = 'hurts: paths shorter without it'
        else:
            verdict = 'no measurable effect on length'
        if ratio > 1.1:
            verdict += '; slower without it'
        elif ratio < 1 / 1.1:
            verdict += '; faster without it'
        rows.append([label, f'{mean:+.3f} ± {se:.3f}', f'{ratio:.2f}', verdict])
    lines = [f'What each switch does on {data["family"]} (paired with A*-ACO on the same map '
             'and seed; ± is the standard error; an effect counts beyond two standard errors, '
             'time beyond ±10 %):', '']
    lines += md_table(['row', 'Δ length [cells]', 'time / A*-ACO (median)', 'verdict'], rows)
    lines.append('')
    return lines


def targets(data: dict[str, Any]) -> dict[str, float]:
    """Return the issue-2 target figures of one family."""
    aaco = _row_stats(data, 'A*-ACO')
    trad = _row_stats(data, 'traditional ACO')
    smooth = _row_stats(data, 'A* + smoothing')
    lim = data['limits']
    aaco_runs = [(mi, r) for mi, _, r in data['runs']['A*-ACO'] if r.ok]
    mean_len = statistics.fmean(r.length_cells for _, r in aaco_runs)
    mean_centre = statistics.fmean(lim[mi]['centre'] for mi, _ in aaco_runs)
    return {
        'aaco_median_ms': aaco['time']['median'] * 1e3,
        'aaco_wall_median_ms': aaco['wall']['median'] * 1e3,
        'trad_median_ms': trad['time']['median'] * 1e3,
        'speedup': trad['time']['median'] / aaco['time']['median'],
        'ratio_centre_mean': aaco['ratio_centre']['mean'],
        'ratio_of_means': mean_len / mean_centre,
        'ratio_centre_max': aaco['ratio_centre']['max'],
        'smooth_ratio_centre': smooth['ratio_centre']['mean'],
        'centre_over_any': statistics.fmean(x['centre'] / x['any_angle'] for x in lim),
        'smooth_over_any': smooth['ratio_any']['mean'],
    }


def targets_markdown(datas: list[dict[str, Any]]) -> list[str]:
    """Return the issue-2 targets table over the families."""
    header = ['family', 'aaco median [ms] (target ≤ 20)', 'aaco wall median [ms]',
              'traditional median [ms]', 'traditional / aaco (target ≥ 4)',
              'aaco length / cell-centre opt, mean of runs (target ≤ 1.005)',
              'ratio of means', 'worst run', 'A* + smoothing / cell-centre opt',
              'cell-centre opt / any-angle opt', 'A* + smoothing / any-angle opt']
    rows = []
    for data in datas:
        t = targets(data)
        rows.append([data['family'], f'{t["aaco_median_ms"]:.1f}',
                     f'{t["aaco_wall_median_ms"]:.1f}', f'{t["trad_median_ms"]:.1f}',
                     f'{t["speedup"]:.1f}×', f'{t["ratio_centre_mean"]:.4f}',
                     f'{t["ratio_of_means"]:.4f}', f'{t["ratio_centre_max"]:.4f}',
                     f'{t["smooth_ratio_centre"]:.4f}', f'{t["centre_over_any"]:.4f}',
                     f'{t["smooth_over_any"]:.4f}'])
    return ['## Issue-2 targets (same run as the tables)', ''] + md_table(header, rows) + ['']


def representative(data: dict[str, Any]) -> dict[str, Any]:
    """Return map 0, seed 0 runs of traditional ACO and A*-ACO for the figures."""
    pick = {}
    for label in ('traditional ACO', 'A*-ACO'):
        for mi, seed, run in data['runs'][label]:
            if mi == 0 and seed == 0:
                pick[label] = run
    pm = data['maps'][0]
    _, any_path = optimal.any_angle_path(pm.blocked, pm.start, pm.goal)
    return {'map': pm, 'runs': pick, 'limits': data['limits'][0], 'any_angle_path': any_path}


def as_json(data: dict[str, Any]) -> dict[str, Any]:
    """Return the per-run numbers of a family as plain JSON-able data."""
    out = {'family': data['family'], 'limits': data['limits'],
           'seeds': [m.seed for m in data['maps']], 'runs': {}}
    for label, rows in data['runs'].items():
        out['runs'][label] = [
            {'map': mi, 'seed': seed, 'ok': r.ok, 'length': r.length_cells if r.ok else None,
             'time_total_s': r.time_total_s if r.ok else None, 'wall_s': r.wall_s,
             'iterations': r.iterations, 'dead_ants': r.dead_ants}
            for mi, seed, r in rows]
    return out
