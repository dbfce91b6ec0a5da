"""
Greedy (the paper's rule) against optimal shortcutting, and the smoothed deposit.

``python benchmarks/shortcut.py`` writes ``benchmarks/results/shortcut.md``:
A*-ACO with each ``shortcut`` mode, with ``deposit_length`` raw (the paper)
and smoothed (ours), and A* + smoothing with each shortcut mode, on the same
maps and planner seeds as Tables 1 and 2, as ratios to the best strict
cell-centre path.
"""

from __future__ import annotations

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aaco_planner.core import GridMap, PlannerConfig  # noqa: E402
from benchmarks import common  # noqa: E402
from benchmarks import optimal  # noqa: E402
from benchmarks.maps import paper_maps  # noqa: E402

RESULTS = Path(__file__).resolve().parent / 'results'
SEEDS = (0, 1, 2)
ROWS = (
    ('A*-ACO, greedy (default)', {'algorithm': 'aaco', 'shortcut': 'greedy'}),
    ('A*-ACO, optimal', {'algorithm': 'aaco', 'shortcut': 'optimal'}),
    ('A*-ACO, smoothed deposit, greedy',
     {'algorithm': 'aaco', 'shortcut': 'greedy', 'deposit_length': 'smoothed'}),
    ('A*-ACO, smoothed deposit, optimal',
     {'algorithm': 'aaco', 'shortcut': 'optimal', 'deposit_length': 'smoothed'}),
    ('A*-ACO, 16-connected A*, greedy',
     {'algorithm': 'aaco', 'shortcut': 'greedy', 'astar_connectivity': 16}),
    ('A*-ACO, 16-connected A*, optimal',
     {'algorithm': 'aaco', 'shortcut': 'optimal', 'astar_connectivity': 16}),
    ('A* + smoothing, greedy', {'algorithm': 'astar', 'shortcut': 'greedy'}),
    ('A* + smoothing, optimal', {'algorithm': 'astar', 'shortcut': 'optimal'}),
    ('16-connected A* + smoothing, optimal',
     {'algorithm': 'astar', 'shortcut': 'optimal', 'astar_connectivity': 16}),
)


def shortcut_markdown(map_count: int | None = None) -> list[str]:
    """Run the comparison on ``map_count`` maps per family (all by default)."""
    body = []
    for family in ('20x20', '30x30'):
        maps = paper_maps(family, map_count)
        limits = [optimal.cell_centre_optimum(pm.blocked, pm.start, pm.goal) for pm in maps]
        ratios = {label: [] for label, _ in ROWS}
        times = {label: [] for label, _ in ROWS}
        for pm, limit in zip(maps, limits):
            grid = GridMap(pm.blocked)
            for seed in SEEDS:
                for label, overrides in ROWS:  # interleaved: load hits every row alike
                    run = common.timed_plan(grid, pm.start, pm.goal,
                                            PlannerConfig(seed=seed, **overrides))
                    assert run.ok and run.collision_free, (pm.name, label, run.error)
                    ratios[label].append(run.length_cells / limit)
                    times[label].append(run.time_total_s)
        rows = []
        for label, _ in ROWS:
            r, t = common.summary(ratios[label]), common.summary(times[label])
            rows.append((label, f'{r["mean"]:.4f} ± {r["sd"]:.4f}', f'{r["max"]:.4f}',
                         common.fmt_ms(t['median'])))
        body += [f'## {family}: {len(maps)} maps × {len(SEEDS)} seeds', '']
        body += common.md_table(('row', 'length / cell-centre opt (mean ± sd)', 'worst',
                                 'time median [ms]'), rows)
        body.append('')
    body.append('Every returned path was checked segment by segment with the strict test.')
    return body


def main() -> int:
    """Run the comparison and write ``results/shortcut.md``."""
    lines = common.environment_lines('python benchmarks/shortcut.py')
    out = RESULTS / 'shortcut.md'
    out.write_text('\n'.join(['# Greedy against optimal shortcutting, raw against smoothed '
                              'deposit', ''] + lines + ['']
                             + shortcut_markdown()) + '\n')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
