"""
Sweep the enhanced heuristic's w_start, w_goal, epsilon, gamma and the stagnation limit.

One value at a time around the current defaults, on the 20x20 and 30x30
families, all configurations interleaved per map and seed; then the
combination of the per-parameter choices against the current defaults on the
same maps and seeds.  The choice rule: the lowest
mean length / cell-centre optimum; values within 0.001 of it count as ties,
and the faster (median plan time) of the ties wins.
"""

from __future__ import annotations

from typing import Any

from benchmarks import maps as bmaps
from benchmarks.common import md_table, summary, timed_plan
from benchmarks.suite_paper import map_limits
from aaco_planner.core import GridMap, PlannerConfig

__all__ = ['SWEEP', 'run_sweep', 'sweep_markdown']

SWEEP: dict[str, list[float]] = {
    'w_start': [0.0, 0.1, 0.3, 0.5, 1.0],
    'w_goal': [0.5, 1.0, 2.0],
    'heuristic_epsilon': [0.1, 1.0, 5.0],
    'gamma': [0.5, 1.0, 1.5, 2.0],
    'stagnation_limit': [3, 5, 10, 20, 0],
}
QUICK_SWEEP: dict[str, list[float]] = {
    'w_start': [0.0, 0.3, 1.0],
    'w_goal': [1.0, 2.0],
    'heuristic_epsilon': [1.0, 5.0],
    'gamma': [1.0, 2.0],
    'stagnation_limit': [5, 10],
}
TIE = 0.001


def _evaluate_all(cases, configs: list[dict[str, Any]], seeds: int) -> list[dict[str, Any]]:
    """Run every configuration on every case and seed, interleaved (same load for all)."""
    acc = [{'ratio': [], 'time': [], 'iters': [], 'failures': 0} for _ in configs]
    for grid, pm, lim in cases:
        for seed in range(seeds):
            for k, overrides in enumerate(configs):
                run = timed_plan(grid, pm.start, pm.goal,
                                 PlannerConfig.preset('aaco', **overrides, seed=seed))
                if not run.ok:
                    acc[k]['failures'] += 1
                    continue
                acc[k]['ratio'].append(run.length_cells / lim['centre'])
                acc[k]['time'].append(run.time_total_s)
                acc[k]['iters'].append(run.iterations_run)
    return [{'ratio': summary(a['ratio']), 'time': summary(a['time']),
             'iters_run': summary(a['iters']), 'failures': a['failures']} for a in acc]


def _choose(results: list[tuple[float, dict[str, Any]]]) -> float:
    best = min(r['ratio']['mean'] for _, r in results)
    ties = [(r['time']['median'], v) for v, r in results if r['ratio']['mean'] <= best + TIE]
    return min(ties)[1]


def run_sweep(quick: bool) -> dict[str, Any]:
    """Run the sweep; return everything :func:`sweep_markdown` needs."""
    count = 3 if quick else 10
    seeds = 1 if quick else 2
    cases = []
    for family in ('20x20', '30x30'):
        for pm in bmaps.paper_maps(family, count):
            cases.append((GridMap(pm.blocked, 1.0, 0.0, 0.0), pm, map_limits(pm)))
    grid_values = QUICK_SWEEP if quick else SWEEP
    defaults = PlannerConfig.preset('aaco')
    keys = []
    for name, values in grid_values.items():
        for value in values:
            keys.append((name, int(value) if name == 'stagnation_limit' else float(value)))
    results = _evaluate_all(cases, [{name: value} for name, value in keys], seeds)
    per_param: dict[str, list] = {}
    for (name, value), res in zip(keys, results):
        per_param.setdefault(name, []).append((value, res))
    chosen = {name: _choose(res) for name, res in per_param.items()}
    current, combined = _evaluate_all(cases, [{}, chosen], seeds)
    return {'per_param': per_param, 'chosen': chosen, 'current': current,
            'combined': combined, 'defaults': defaults, 'cases': len(cases), 'seeds': seeds,
            'count': count}


def sweep_markdown(data: dict[str, Any]) -> list[str]:
    """Return the sweep's markdown."""
    d = data['defaults']
    lines = [
        '## Sweep of the enhanced heuristic and the stagnation stop',
        '',
        f'A*-ACO (`aaco` preset, the paper\'s other parameters) on the first {data["count"]} '
        f'maps of each family ({data["cases"]} maps) × {data["seeds"]} seeds; one parameter '
        'varied at a time, the others at the current defaults (w_start '
        f'{d.w_start:g}, w_goal {d.w_goal:g}, epsilon {d.heuristic_epsilon:g}, gamma '
        f'{d.gamma:g}, stagnation_limit {d.stagnation_limit}). Ratio = returned length / best '
        'strict cell-centre path of the map. Rule: lowest mean ratio, ties (within '
        f'{TIE}) broken by median plan time. Note eta^beta = (...)^(-gamma·beta): gamma '
        'rescales beta, and only w_start / w_goal and epsilon / w_goal matter up to that.',
        '',
    ]
    header = ['parameter', 'value', 'ratio mean ± sd', 'worst ratio', 'time median [ms]',
              'iterations run (mean)', 'failures', 'chosen']
    rows = []
    for name, results in data['per_param'].items():
        for value, r in results:
            rows.append([name, value, f'{r["ratio"]["mean"]:.4f} ± {r["ratio"]["sd"]:.4f}',
                         f'{r["ratio"]["max"]:.4f}', f'{r["time"]["median"] * 1e3:.1f}',
                         f'{r["iters_run"]["mean"]:.1f}', r['failures'],
                         '**yes**' if value == data['chosen'][name] else ''])
    lines += md_table(header, rows)
    cur, com = data['current'], data['combined']
    chosen = ', '.join(f'{k} = {v:g}' for k, v in data['chosen'].items())
    lines += [
        '',
        f'**Recommendation** (per-parameter choices, measured together): {chosen}.',
        '',
    ]
    lines += md_table(
        ['configuration', 'ratio mean ± sd', 'worst ratio', 'time median [ms]',
         'iterations run (mean)'],
        [['current defaults', f'{cur["ratio"]["mean"]:.4f} ± {cur["ratio"]["sd"]:.4f}',
          f'{cur["ratio"]["max"]:.4f}', f'{cur["time"]["median"] * 1e3:.1f}',
          f'{cur["iters_run"]["mean"]:.1f}'],
         ['recommended', f'{com["ratio"]["mean"]:.4f} ± {com["ratio"]["sd"]:.4f}',
          f'{com["ratio"]["max"]:.4f}', f'{com["time"]["median"] * 1e3:.1f}',
          f'{com["iters_run"]["mean"]:.1f}']])
    lines.append('')
    return lines
