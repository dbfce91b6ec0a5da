"""
Cost-aware planning (issue 10) on the Nav2 warehouse at full resolution.

Every figure is measured in this run.  The cost layer is our inflation
gradient from the raw map (``cost_layer``: ``inflation_radius`` 0.55 m,
``cost_scaling_factor`` 3.0, robot radius 0.3 m), built once with the
inflated map and not timed, like the inflation.  Per pair: length-only (the
defaults) and cost-aware (``cost_weight``, ``turn_weight``), both with
``raw_grid`` (the clearance is part of every plan), and ``algorithm='astar'``
with the cost-aware settings (A* + the same smoothing).  Times are medians of
``repeats`` interleaved plans (seeds 0..); the path metrics are those of
seed 0.

Run ``python benchmarks/costaware.py [--quick]``; it writes
``benchmarks/results/costaware.md`` and ``costaware.png`` (``--quick``: 6 pairs,
one repeat, into ``benchmarks/results/quick/``).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any

if __package__ in (None, ''):  # run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from aaco_planner.core import jit  # noqa: E402
from aaco_planner.core.config import PlannerConfig  # noqa: E402
from aaco_planner.core.costs import cost_layer  # noqa: E402
from aaco_planner.core.grid import GridMap  # noqa: E402
from aaco_planner.core.inflation import inflate  # noqa: E402
from aaco_planner.mapfiles import load_map_server_yaml  # noqa: E402
from aaco_planner.core.objective import mean_inflation_cost  # noqa: E402
from aaco_planner.core.planner import Planner  # noqa: E402
from benchmarks import suite_real  # noqa: E402
from benchmarks.common import environment_lines, fmt_ms, md_table, REPO  # noqa: E402
from benchmarks.engine import far_pairs  # noqa: E402

__all__ = ['costaware_markdown', 'PROFILE', 'SWEEP']

MAP = 'Nav2 warehouse'
#: A second map, not tuned on: the same profile, to see how the results carry over.
OTHER_MAP = 'AWS small warehouse'
ROBOT_RADIUS_M = 0.3
INFLATION_RADIUS_M = 0.55
COST_SCALING_FACTOR = 3.0
#: The cost-aware settings measured below for a 0.6 m AGV (the warehouse profile).
#: turn_weight 1 m/rad: an AGV at about 1 m/s turning at about 1 rad/s loses about 1 m of
#: travel per radian.
PROFILE = {'cost_weight': 3.0, 'turn_weight': 1.0}
#: The (cost_weight, turn_weight) values swept on a subset of the pairs.
SWEEP = [(1.0, 0.0), (3.0, 0.0), (3.0, 0.3), (3.0, 1.0), (5.0, 1.0), (10.0, 1.0), (3.0, 2.0)]
#: Targets of issue 10.
TARGET_COST_RATIO = 0.5
TARGET_LENGTH_RATIO = 1.08
TARGET_TIME_RATIO = 1.5
TARGET_J_GAIN = 0.01
RESULTS = REPO / 'benchmarks' / 'results'


def load_warehouse(name: str = MAP) -> tuple[GridMap, GridMap]:
    """Return the raw map (the Nav2 warehouse) and the inflated one carrying the cost layer."""
    path = suite_real.map_file(suite_real.ROS_MAPS[name])  # the bundled copy when missing
    raw = load_map_server_yaml(path).to_grid()
    cost = cost_layer(raw.blocked, raw.resolution_m, ROBOT_RADIUS_M, INFLATION_RADIUS_M,
                      COST_SCALING_FACTOR, raw.cost)
    return raw, inflate(raw.with_cost(cost), ROBOT_RADIUS_M)


def _pairs(grid: GridMap, n_random: int, name: str = MAP) -> list[tuple[str, tuple, tuple]]:
    case = suite_real.ros_cases_for(grid, suite_real.ROS_MAPS[name], name)
    pairs = [(tag, s, g) for tag, s, g in case['pairs']]
    pairs += [(f'R{k}', s, g) for k, (s, g) in enumerate(far_pairs(grid, n_random, 9))]
    return pairs


def _mean_cost(raw: GridMap, result) -> float:
    return mean_inflation_cost(result.waypoints_world, raw, ROBOT_RADIUS_M, INFLATION_RADIUS_M,
                               COST_SCALING_FACTOR)


def _measure(planner: Planner, raw: GridMap, start, goal, weights: dict[str, float],
             repeats: int) -> dict[str, Any]:
    """Plan one pair length-only, cost-aware and A* + the same smoothing, interleaved."""
    times: dict[str, list[float]] = {'length': [], 'cost': [], 'astar': []}
    first: dict[str, Any] = {}
    for rep in range(repeats):
        base = PlannerConfig(seed=rep)
        aware = base.replace(**weights)
        for key, cfg in (('length', base), ('cost', aware),
                         ('astar', aware.replace(algorithm='astar'))):
            t0 = time.perf_counter()
            res = planner.plan(start, goal, cfg)
            times[key].append(time.perf_counter() - t0)
            first.setdefault(key, res)
    short, mine, ref = first['length'], first['cost'], first['astar']
    cost_short = _mean_cost(raw, short)
    cost_mine = _mean_cost(raw, mine)
    return {
        'cost_ratio': cost_mine / cost_short if cost_short > 0 else float('nan'),
        'mean_cost_length_only': cost_short, 'mean_cost': cost_mine,
        'clearance_min_m': mine.clearance_min_m,
        'clearance_min_length_only_m': short.clearance_min_m,
        'length_ratio': mine.length_m / short.length_m,
        'length_m': mine.length_m, 'length_only_m': short.length_m,
        'j': mine.objective, 'j_astar': ref.objective,
        'j_gain': 1.0 - mine.objective / ref.objective,
        'j_parts': (mine.objective_length_m, mine.objective_cost, mine.objective_turn),
        'source': mine.source, 'arrived': mine.ants_arrived / max(mine.ants_total, 1),
        't_length': statistics.median(times['length']),
        't_cost': statistics.median(times['cost']),
        't_astar': statistics.median(times['astar']),
        'time_ratio': statistics.median(times['cost']) / statistics.median(times['length']),
        'stages': (mine.time_field_s, mine.time_colony_s, mine.time_smoothing_s),
        'waypoints_length_only': short.waypoints_world.tolist(),
        'waypoints': mine.waypoints_world.tolist(),
    }


def _sweep(planner: Planner, raw: GridMap, pairs) -> tuple[list[str], list[dict[str, Any]]]:
    rows, data = [], []
    for cw, tw in SWEEP:
        recs = [_measure(planner, raw, s, g, {'cost_weight': cw, 'turn_weight': tw}, 1)
                for _, s, g in pairs]
        med = {k: statistics.median(r[k] for r in recs)
               for k in ('cost_ratio', 'length_ratio', 'j_gain', 'time_ratio')}
        worst_clear = min(r['clearance_min_m'] for r in recs)
        big = sum(r['j_gain'] >= TARGET_J_GAIN for r in recs)
        data.append({'cost_weight': cw, 'turn_weight': tw, **med,
                     'clearance_min_m': worst_clear, 'j_gain_1pc_pairs': big,
                     'max_length_ratio': max(r['length_ratio'] for r in recs)})
        rows.append([f'{cw:g}', f'{tw:g}', f'{med["cost_ratio"]:.2f}',
                     f'{worst_clear:.3f}', f'{med["length_ratio"]:.3f} '
                     f'(max {data[-1]["max_length_ratio"]:.3f})',
                     f'{100 * med["j_gain"]:+.2f} % ({big} of {len(recs)})',
                     f'{med["time_ratio"]:.2f}'])
        print(f'costaware: sweep {cw:g}/{tw:g} done', flush=True)
    header = ['cost_weight', 'turn_weight [m/rad]', 'mean cost / length-only (median)',
              'min clearance [m] (worst)', 'length / length-only (median)',
              'J below A* + same smoothing (median; pairs >= 1 %)',
              'time / length-only (median, 1 run)']
    return md_table(header, rows), data


def _figure(grid: GridMap, rec: dict[str, Any], tag: str, out: Path) -> Path:
    """Draw both paths over the cost layer: the map, and a zoom where length-only is tightest."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    extent = (grid.origin_x_m, grid.origin_x_m + grid.width * grid.resolution_m,
              grid.origin_y_m, grid.origin_y_m + grid.height * grid.resolution_m)
    shown = np.where(grid.blocked, np.nan, grid.cost.astype(np.float64))
    short = np.asarray(rec['waypoints_length_only'])
    mine = np.asarray(rec['waypoints'])
    # Zoom on the length-only vertex with the highest cost (its tightest corner).
    cells = [grid.world_to_cell(x, y) for x, y in short[1:-1]] or [grid.world_to_cell(*short[0])]
    costs = [float(grid.cost[r, c]) for r, c in cells]
    r, c = cells[int(np.argmax(costs))]
    cx, cy = grid.cell_to_world(r, c)
    fig, axes = plt.subplots(1, 2, figsize=(16, 10), gridspec_kw={'width_ratios': [1, 1.4]})
    for ax, zoom in zip(axes, (False, True)):
        ax.imshow(np.where(grid.blocked, 1.0, np.nan), cmap='Greys', vmin=0, vmax=1.2,
                  origin='lower', extent=extent, interpolation='nearest')
        image = ax.imshow(shown, cmap='YlOrRd', vmin=0.0, vmax=1.0, origin='lower',
                          extent=extent, interpolation='nearest')
        ax.plot(short[:, 0], short[:, 1], '.-' if zoom else '-', color='tab:blue', lw=1.6,
                label=f'length-only: {rec["length_only_m"]:.2f} m, mean cost '
                      f'{rec["mean_cost_length_only"]:.3f}, min clearance '
                      f'{rec["clearance_min_length_only_m"]:.3f} m')
        ax.plot(mine[:, 0], mine[:, 1], '.-' if zoom else '-', color='tab:green', lw=1.6,
                label=f'cost-aware: {rec["length_m"]:.2f} m, mean cost '
                      f'{rec["mean_cost"]:.3f}, min clearance {rec["clearance_min_m"]:.3f} m')
        ax.plot(*short[0], 'ko', ms=6)
        ax.plot(*short[-1], 'k*', ms=10)
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        if zoom:
            ax.set_xlim(cx - 2.5, cx + 2.5)
            ax.set_ylim(cy - 2.5, cy + 2.5)
            ax.set_title(f'zoom: 5 m x 5 m round ({cx:.1f}, {cy:.1f}) m')
            fig.colorbar(image, ax=ax, fraction=0.04,
                         label='cost layer (inflated obstacles grey)')
        else:
            ax.set_title(f'{MAP}, pair {tag}: cost_weight {PROFILE["cost_weight"]:g}, '
                         f'turn_weight {PROFILE["turn_weight"]:g} m/rad')
            ax.plot([cx - 2.5, cx + 2.5, cx + 2.5, cx - 2.5, cx - 2.5],
                    [cy - 2.5, cy - 2.5, cy + 2.5, cy + 2.5, cy - 2.5], 'k:', lw=1)
            ax.legend(loc='lower left', fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def costaware_markdown(quick: bool,
                       out_dir: Path | None = None) -> tuple[list[str], dict[str, Any]]:
    """
    Run the sweep and the profile on every pair; return the markdown body and the data.

    The figure goes to ``out_dir`` (default ``benchmarks/results``, ``quick/`` with quick).
    """
    jit.warm_up()
    repeats = 1 if quick else 3
    n_random = 4 if quick else 20
    if suite_real.map_file(suite_real.ROS_MAPS[MAP]) is None:
        return [f'{MAP} map not found: skipped.'], {}
    t0 = time.perf_counter()
    raw, grid = load_warehouse()
    setup_s = time.perf_counter() - t0
    planner = Planner(grid, raw_grid=raw)
    pairs = _pairs(grid, n_random)
    lines = [f'{MAP} ({grid.height} x {grid.width} cells at {grid.resolution_m} m), full '
             f'resolution, robot radius {ROBOT_RADIUS_M} m, cost layer from the raw map '
             f'(`cost_layer`: inflation_radius {INFLATION_RADIUS_M} m, cost_scaling_factor '
             f'{COST_SCALING_FACTOR}; load + cost layer + inflation {setup_s:.2f} s, not in '
             f'the plan times). Length-only is `PlannerConfig(seed=k)`; cost-aware adds the '
             f'weights; "A* + same smoothing" is the cost-aware config with '
             f'`algorithm="astar"`. Mean cost is `mean_inflation_cost` (the inflation formula '
             f'of the distance to the raw map\'s obstacle cells every 0.01 m along the path), '
             f'clearance the distance to the nearest obstacle cell centre. The machine is '
             f'shared and busy: times are noisy.', '']
    sweep_pairs = pairs[:2 + (2 if quick else 6)]
    lines += [f'### Sweep (pairs {", ".join(t for t, _, _ in sweep_pairs)}, seed 0, one run)',
              '']
    sweep_lines, sweep_data = _sweep(planner, raw, sweep_pairs)
    lines += sweep_lines
    lines += ['', f'### Profile cost_weight {PROFILE["cost_weight"]:g}, turn_weight '
                  f'{PROFILE["turn_weight"]:g} m/rad on every pair ({repeats} interleaved '
                  f'repeats)', '']
    table, data = _profile_table(planner, raw, pairs, repeats)
    lines += table
    lines += ['', '### Summary against the targets', ''] + _summary(data)
    if out_dir is None:
        out_dir = RESULTS / 'quick' if quick else RESULTS
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = _figure(grid, data[0], data[0]['pair'], out_dir / 'costaware.png')
    lines += ['', f'![length-only and cost-aware, pair {data[0]["pair"]}]({figure.name})']
    other_lines, other_data = _other_map(n_random, repeats)
    lines += other_lines
    return lines, {'sweep': sweep_data, 'pairs': data, 'other_map': other_data}


def _profile_table(planner: Planner, raw: GridMap, pairs,
                   repeats: int) -> tuple[list[str], list[dict[str, Any]]]:
    """Plan every pair with the profile; return the markdown table and the records."""
    rows, data = [], []
    for tag, start, goal in pairs:
        rec = _measure(planner, raw, start, goal, PROFILE, repeats)
        rec.update(pair=tag, start=start, goal=goal)
        data.append(rec)
        length, cost, turn = rec['j_parts']
        rows.append([
            tag, f'{rec["mean_cost"]:.3f} / {rec["mean_cost_length_only"]:.3f} '
                 f'= {rec["cost_ratio"]:.2f}',
            f'{rec["clearance_min_m"]:.3f} ({rec["clearance_min_length_only_m"]:.3f})',
            f'{rec["length_m"]:.2f} / {rec["length_only_m"]:.2f} = {rec["length_ratio"]:.3f}',
            f'{rec["j"]:.3f} / {rec["j_astar"]:.3f} ({100 * rec["j_gain"]:+.2f} %)',
            f'{length:.2f} + {cost:.3f} + {turn:.2f}', rec['source'],
            f'{fmt_ms(rec["t_cost"])} / {fmt_ms(rec["t_length"])} = {rec["time_ratio"]:.2f}',
            f'{fmt_ms(rec["t_astar"])}',
            ' / '.join(fmt_ms(s) for s in rec['stages']),
        ])
        print(f'costaware: pair {tag} done', flush=True)
    header = ['pair', 'mean cost cost-aware / length-only', 'min clearance [m] (length-only)',
              'length [m] cost-aware / length-only', 'J A*-ACO / A* + same smoothing [m]',
              'J parts: length [m] + cost [m] + turn [rad]', 'returned',
              'time cost-aware / length-only [ms]', 'A* + same smoothing [ms]',
              'field / colony / smoothing [ms]']
    return md_table(header, rows), data


def _other_map(n_random: int, repeats: int) -> tuple[list[str], list[dict[str, Any]]]:
    """Plan the profile on a second warehouse the settings were not chosen on."""
    title = f'### The same profile on another map: {OTHER_MAP} (not tuned on)'
    if suite_real.map_file(suite_real.ROS_MAPS[OTHER_MAP]) is None:
        return ['', title, '', f'{OTHER_MAP} map not found: skipped.'], []
    raw, grid = load_warehouse(OTHER_MAP)
    planner = Planner(grid, raw_grid=raw)
    pairs = _pairs(grid, n_random, OTHER_MAP)
    lines = ['', title, '',
             f'{grid.height} x {grid.width} cells at {grid.resolution_m} m, the same robot, '
             f'cost layer and weights; pairs by the same rules ({repeats} interleaved '
             f'repeats). The targets are set on the Nav2 warehouse; this shows how they '
             f'carry over.', '']
    table, data = _profile_table(planner, raw, pairs, repeats)
    lines += table + ['', '#### Summary', ''] + _summary(data)
    return lines, data


def _summary(data: list[dict[str, Any]]) -> list[str]:
    n = len(data)
    gains = sorted(d['j_gain'] for d in data)
    cost_med = statistics.median(d['cost_ratio'] for d in data)
    length_med = statistics.median(d['length_ratio'] for d in data)
    time_med = statistics.median(d['time_ratio'] for d in data)
    worst_clear = min(d['clearance_min_m'] for d in data)
    higher = sum(g < -1e-12 for g in gains)
    big = sum(g >= TARGET_J_GAIN for g in gains)

    def verdict(ok: bool) -> str:
        return 'met' if ok else '**missed**'

    quart = [gains[0], gains[n // 4], gains[n // 2], gains[(3 * n) // 4], gains[-1]]
    return [
        f'- Mean cost along the path / length-only: median {cost_med:.2f} (max '
        f'{max(d["cost_ratio"] for d in data):.2f}); target <= {TARGET_COST_RATIO}: '
        f'{verdict(cost_med <= TARGET_COST_RATIO)}.',
        f'- Min clearance: worst {worst_clear:.3f} m over {n} pairs; target never below '
        f'robot_radius {ROBOT_RADIUS_M} m: {verdict(worst_clear >= ROBOT_RADIUS_M)}.',
        f'- Length / length-only: median {length_med:.3f} (max '
        f'{max(d["length_ratio"] for d in data):.3f}); target <= {TARGET_LENGTH_RATIO}: '
        f'{verdict(length_med <= TARGET_LENGTH_RATIO)}.',
        f'- J of A*-ACO below A* + the same smoothing: never higher on {n - higher} of {n} '
        f'pairs ({verdict(higher == 0)}); >= 1 % lower on {big} of {n} '
        f'({verdict(big >= n / 2)}); distribution (min, quartiles, max): '
        + ', '.join(f'{100 * g:+.2f} %' for g in quart)
        + f'; the colony\'s path returned on {sum(d["source"] == "colony" for d in data)} '
          f'of {n}.',
        f'- Time / length-only: median {time_med:.2f} (max '
        f'{max(d["time_ratio"] for d in data):.2f}); target <= {TARGET_TIME_RATIO}: '
        f'{verdict(time_med <= TARGET_TIME_RATIO)}.',
    ]


def main(argv: list[str]) -> int:
    """Run the benchmark and write its markdown page and figure."""
    quick = '--quick' in argv
    t0 = time.perf_counter()
    body, _ = costaware_markdown(quick)
    command = 'python benchmarks/costaware.py' + (' --quick' if quick else '')
    text = ['# Cost-aware planning (issue 10)', ''] + environment_lines(command) + [''] + body
    text += ['', f'(whole run {time.perf_counter() - t0:.0f} s)', '']
    out = (RESULTS / 'quick' if quick else RESULTS) / 'costaware.md'
    out.write_text('\n'.join(text))
    print('\n'.join(text))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
