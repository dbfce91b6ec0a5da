"""
Sweep the enhanced heuristic's w_start, w_goal, epsilon, gamma and the stagnation limit.

One value at a time around the current defaults, on the 20x20 and 30x30
families, every configuration (the defaults included) interleaved per map and
seed, so each value is compared with the defaults *paired*: the same map and
seed.  Then the combination of the per-parameter choices, again paired.

Choice rule per parameter: a value is *worse* than the defaults when its mean
paired length difference exceeds two standard errors, *better* when it is
below minus two standard errors.  If some value is better, the best mean wins;
otherwise the fastest value that is not worse wins if its median paired time
ratio to the defaults is below 0.9 (a repeat of the defaults themselves
varies by a few per cent); otherwise the default stays.
"""

from __future__ import annotations

import math
import statistics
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
    'gamma': [0.5, 1.0, 2.0, 3.0, 4.0],
    'stagnation_limit': [3, 5, 10, 20, 0],
}
QUICK_SWEEP: dict[str, list[float]] = {
    'w_start': [0.0, 0.3, 1.0],
    'w_goal': [1.0, 2.0],
    'heuristic_epsilon': [1.0, 5.0],
    'gamma': [1.0, 3.0],
    'stagnation_limit': [5, 10],
}


def _evaluate_all(cases, configs: list[dict[str, Any]], seeds: int) -> list[dict[str, Any]]:
    """Run every configuration on every case and seed, interleaved (same load for all)."""
    acc = [{'ratio': [], 'time': [], 'iters': [], 'failures': 0} for _ in configs]
    for grid, pm, lim in cases:
        for seed in range(seeds):
            for k, overrides in enumerate(configs):
                run = timed_plan(grid, pm.start, pm.goal,
                                 PlannerConfig.preset('paper', **overrides, seed=seed))
                if not run.ok:
                    acc[k]['failures'] += 1
                    acc[k]['ratio'].append(math.nan)
                    acc[k]['time'].append(math.nan)
                    continue
                acc[k]['ratio'].append(run.length_cells / lim['centre'])
                acc[k]['time'].append(run.time_total_s)
                acc[k]['iters'].append(run.iterations_run)
    return acc


def _paired(sample: list[float], base: list[float]) -> dict[str, float]:
    diffs = [a - b for a, b in zip(sample, base) if math.isfinite(a) and math.isfinite(b)]
    mean = statistics.fmean(diffs)
    se = statistics.stdev(diffs) / math.sqrt(len(diffs)) if len(diffs) > 1 else 0.0
    return {'mean': mean, 'se': se, 'worse': mean > 2 * se and mean > 1e-12,
            'better': mean < -2 * se and mean < -1e-12}


def _finish(acc: dict[str, Any], base: dict[str, Any]) -> dict[str, Any]:
    return {'ratio': summary(acc['ratio']), 'time': summary(acc['time']),
            'iters_run': summary(acc['iters']), 'failures': acc['failures'],
            'diff': _paired(acc['ratio'], base['ratio']),
            'time_ratio': summary(a / b for a, b in zip(acc['time'], base['time'])
                                  if math.isfinite(a) and math.isfinite(b))['median']}


#: A value must be this much faster (median paired time ratio) to replace the default.
FASTER = 0.9


def _choose(results: list[tuple[float, dict[str, Any]]], default: float) -> float:
    better = [(r['diff']['mean'], v) for v, r in results if r['diff']['better']]
    if better:
        return min(better)[1]
    ok = [(r['time_ratio'], v) for v, r in results if not r['diff']['worse']]
    fastest = min(ok)
    return fastest[1] if fastest[0] < FASTER else default


def run_sweep(quick: bool) -> dict[str, Any]:
    """Run the sweep; return everything :func:`sweep_markdown` needs."""
    count = 3 if quick else 10
    seeds = 1 if quick else 3
    cases = []
    for family in ('20x20', '30x30'):
        for pm in bmaps.paper_maps(family, count):
            cases.append((GridMap(pm.blocked, 1.0, 0.0, 0.0), pm, map_limits(pm)))
    grid_values = QUICK_SWEEP if quick else SWEEP
    defaults = PlannerConfig.preset('paper')
    keys = []
    for name, values in grid_values.items():
        # The current default is always among the values (sorted, 0 = off last).
        values = sorted(set(values) | {getattr(defaults, name)},
                        key=lambda v: (v == 0 and name == 'stagnation_limit', v))
        for value in values:
            keys.append((name, int(value) if name == 'stagnation_limit' else float(value)))
    accs = _evaluate_all(cases, [{}] + [{name: value} for name, value in keys], seeds)
    base = accs[0]
    per_param: dict[str, list] = {}
    for (name, value), acc in zip(keys, accs[1:]):
        per_param.setdefault(name, []).append((value, _finish(acc, base)))
    chosen = {name: _choose(res, getattr(defaults, name)) for name, res in per_param.items()}
    base2, comb = _evaluate_all(cases, [{}, chosen], seeds)
    return {'per_param': per_param, 'chosen': chosen, 'current': _finish(base2, base2),
            'combined': _finish(comb, base2), 'defaults': defaults, 'cases': len(cases),
            'seeds': seeds, 'count': count}


def _diff(r: dict[str, Any]) -> str:
    d = r['diff']
    tag = ' (worse)' if d['worse'] else ' (better)' if d['better'] else ''
    return f'{d["mean"]:+.4f} ± {d["se"]:.4f}{tag}'


def sweep_markdown(data: dict[str, Any]) -> list[str]:
    """Return the sweep's markdown."""
    d = data['defaults']
    lines = [
        '## Sweep of the enhanced heuristic and the stagnation stop',
        '',
        f'A*-ACO (`paper` preset, the paper\'s other parameters) on the first {data["count"]} '
        f'maps of each family ({data["cases"]} maps) × {data["seeds"]} seeds; one parameter '
        'varied at a time, the others at the current defaults (w_start '
        f'{d.w_start:g}, w_goal {d.w_goal:g}, epsilon {d.heuristic_epsilon:g}, gamma '
        f'{d.gamma:g}, stagnation_limit {d.stagnation_limit}), all configurations interleaved '
        'per map and seed. Ratio = returned length / best strict cell-centre path of the map. '
        '"Δ vs defaults" is the mean paired difference of that ratio (same map, same seed) ± '
        'its standard error; worse/better when beyond two standard errors. "time / defaults" '
        'is the median paired ratio of plan times. Rule: a better value wins (best mean); '
        f'otherwise the fastest value that is not worse, if its time ratio is below {FASTER} '
        '(the defaults repeated vary by a few per cent); otherwise the default stays. '
        'Note eta^beta = '
        '(...)^(-gamma·beta): gamma rescales beta, and only w_start / w_goal and epsilon / '
        'w_goal matter up to that.',
        '',
    ]
    header = ['parameter', 'value', 'ratio mean ± sd', 'Δ vs defaults', 'worst ratio',
              'time median [ms]', 'time / defaults', 'iterations run (mean)', 'failures',
              'chosen']
    rows = []
    for name, results in data['per_param'].items():
        for value, r in results:
            rows.append([name, value, f'{r["ratio"]["mean"]:.4f} ± {r["ratio"]["sd"]:.4f}',
                         _diff(r), f'{r["ratio"]["max"]:.4f}',
                         f'{r["time"]["median"] * 1e3:.1f}', f'{r["time_ratio"]:.2f}',
                         f'{r["iters_run"]["mean"]:.1f}', r['failures'],
                         '**yes**' if value == data['chosen'][name] else ''])
    lines += md_table(header, rows)
    cur, com = data['current'], data['combined']
    chosen = ', '.join(f'{k} = {v:g}' for k, v in data['chosen'].items())
    lines += [
        '',
        f'**Recommendation** (per-parameter choices, then measured together against the '
        f'defaults, paired): {chosen}.',
        '',
    ]
    lines += md_table(
        ['configuration', 'ratio mean ± sd', 'Δ vs defaults', 'worst ratio',
         'time median [ms]', 'time / defaults', 'iterations run (mean)'],
        [['current defaults', f'{cur["ratio"]["mean"]:.4f} ± {cur["ratio"]["sd"]:.4f}', '–',
          f'{cur["ratio"]["max"]:.4f}', f'{cur["time"]["median"] * 1e3:.1f}', '1',
          f'{cur["iters_run"]["mean"]:.1f}'],
         ['recommended', f'{com["ratio"]["mean"]:.4f} ± {com["ratio"]["sd"]:.4f}', _diff(com),
          f'{com["ratio"]["max"]:.4f}', f'{com["time"]["median"] * 1e3:.1f}',
          f'{com["time_ratio"]:.2f}', f'{com["iters_run"]["mean"]:.1f}']])
    lines.append('')
    return lines
