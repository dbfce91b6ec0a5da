"""
Real maps: the Moving AI scenarios and the ROS map_server maps; peers on all case groups.

ROS start/goal rule (stated in the results): after inflation by the robot
radius, take the largest 4-connected free component (4-connected components
are exactly the components of 8-connected moves without corner cutting), its
bounding box, and the component cells nearest to the points at 10 % and 90 %
of that box (pair A: top-left to bottom-right in (row, col); pair B:
bottom-left to top-right).
"""

from __future__ import annotations

import math
from pathlib import Path
import statistics
import sys
import time
from typing import Any

import numpy as np

from benchmarks import optimal
from benchmarks import peers as bpeers
from benchmarks.common import fmt_ms, md_table, REPO, summary, timed_plan
from aaco_planner.core import GridMap, PlannerConfig
from aaco_planner.core.inflation import inflate
from aaco_planner.mapfiles import bundled_map_path, load_map_server_yaml, \
    load_movingai_map, load_movingai_scenarios

# The one lookup of the third-party maps, shared with the tests.
sys.path.append(str(REPO / 'test'))
from third_party_maps import MAPS_HELP, third_party_maps_dir  # noqa: E402

__all__ = ['MAPS_DIR', 'MOVINGAI', 'ROS_MAPS', 'ROBOT_RADIUS_M', 'SKIPPED', 'map_file',
           'run_movingai', 'movingai_markdown', 'run_ros', 'ros_markdown', 'run_peers',
           'peers_markdown', 'ros_cases']

#: The third-party maps: $AACO_MAPS_DIR or ../shared/maps beside the checkout (the
#: same lookup as the tests, test/third_party_maps.py).
MAPS_DIR = third_party_maps_dir()
#: What this run could not find: one line per missing map, for the results and the console.
SKIPPED: list[str] = []
#: Maps that ship with the package, used when the third-party copy is missing.
_BUNDLED = {'ros/nav2_bringup/warehouse.yaml': 'warehouse'}
#: Moving AI maps and the number of scenarios taken (evenly spaced over the file's
#: even-1 list, which is sorted by bucket): (full, quick).
MOVINGAI = {
    'random-32-32-20': (30, 2),
    'room-32-32-4': (30, 2),
    'maze-32-32-2': (30, 2),
    'den312d': (30, 1),
    'warehouse-10-20-10-2-1': (20, 1),
}
ROS_MAPS = {
    'Nav2 warehouse': 'ros/nav2_bringup/warehouse.yaml',
    'AWS small warehouse': 'ros/aws_small_warehouse/map.yaml',
    'turtlebot3 world': 'ros/turtlebot3/map.yaml',
}
ROBOT_RADIUS_M = 0.3
#: Largest number of free cells for which the strict cell-centre graph is built.
CENTRE_GRAPH_MAX_FREE = 3000
#: Largest number of convex corners for the any-angle optimum on ROS maps.
ANY_ANGLE_MAX_CORNERS = 600


def maps_dir() -> Path:
    """Return the third-party maps folder (see :data:`MAPS_DIR`)."""
    return MAPS_DIR


def map_file(relative: str, *companions: str) -> Path | None:
    """
    Return the map file ``MAPS_DIR / relative``, or None (noted in :data:`SKIPPED`) if missing.

    ``companions`` are further files the case needs (a ``.scen``); Nav2's
    warehouse map falls back to the copy bundled with the package.
    """
    path = MAPS_DIR / relative
    missing = [p for p in [path, *(MAPS_DIR / c for c in companions)] if not p.is_file()]
    if not missing:
        return path
    if relative in _BUNDLED and not companions:
        return bundled_map_path(_BUNDLED[relative])
    note = f'{relative} not found in {MAPS_DIR}' + (' (with its .scen)' if companions else '')
    if note not in SKIPPED:
        SKIPPED.append(note)
        print(f'skipped {note}', flush=True)
    return None


def skipped_markdown() -> list[str]:
    """Return the note on the maps this run skipped (empty when none)."""
    if not SKIPPED:
        return []
    return ['', f'**Skipped, maps not found** ({MAPS_HELP}):', ''] + \
        [f'* {note}' for note in SKIPPED] + ['']


def _pick(items: list, count: int) -> list:
    if count >= len(items):
        return list(items)
    idx = np.linspace(0, len(items) - 1, count).round().astype(int)
    return [items[i] for i in idx]


def run_movingai(quick: bool, seeds: int) -> list[dict[str, Any]]:
    """Run A*, A* + smoothing and A*-ACO on evenly spaced scenarios of each map."""
    out = []
    for name, (full, short) in MOVINGAI.items():
        path = map_file(f'movingai/{name}.map', f'movingai/{name}-even-1.scen')
        if path is None:
            continue
        grid = load_movingai_map(path)
        scen = load_movingai_scenarios(path.with_name(f'{name}-even-1.scen'))
        chosen = _pick(scen, short if quick else full)
        free = int((~grid.blocked).sum())
        t0 = time.perf_counter()
        graph = optimal.CellCentreGraph(grid.blocked) if free <= CENTRE_GRAPH_MAX_FREE else None
        graph_s = time.perf_counter() - t0
        cases = []
        for s in chosen:
            start, goal = (s.start_y, s.start_x), (s.goal_y, s.goal_x)
            t0 = time.perf_counter()
            any_angle = optimal.any_angle_optimum(grid.blocked, start, goal, s.optimal_length)
            any_s = time.perf_counter() - t0
            centre = graph.length(start, goal) if graph is not None else math.nan
            astar = timed_plan(grid, start, goal,
                               PlannerConfig.preset('paper', algorithm='astar', smoothing='none'))
            smooth = timed_plan(grid, start, goal,
                                PlannerConfig.preset('paper', algorithm='astar'))
            aaco = [timed_plan(grid, start, goal, PlannerConfig.preset('paper', seed=k))
                    for k in range(seeds)]
            cases.append({'scenario': s, 'start': start, 'goal': goal, 'any_angle': any_angle,
                          'any_angle_s': any_s, 'centre': centre, 'astar': astar,
                          'smooth': smooth, 'aaco': aaco})
        out.append({'name': name, 'grid': grid, 'cases': cases, 'free': free,
                    'graph_s': graph_s, 'scenario_count': len(scen)})
    return out


def movingai_markdown(data: list[dict[str, Any]], seeds: int) -> list[str]:
    """Return the Moving AI table."""
    lines = [
        '## Moving AI scenarios', '',
        'Maps and scenario files from `movingai/` of the third-party maps folder '
        '(`$AACO_MAPS_DIR`, default `../shared/maps`; Sturtevant 2012; MAPF set, '
        'Stern et al. 2019), resolution 1 cell, no inflation. Scenarios evenly spaced over '
        f'each `*-even-1.scen` (sorted by bucket, so short to long). A*-ACO: {seeds} seeds '
        'per scenario. Ratios are means over scenarios (and seeds); "opt" is the file\'s '
        '8-connected optimum, "centre" the best strict cell-centre path (only on maps with '
        f'≤ {CENTRE_GRAPH_MAX_FREE} free cells), "any" the exact any-angle optimum.', '']
    header = ['map (H×W)', 'scenarios used / in file', 'A* = .scen optimum',
              'A* + smoothing / any', 'A*-ACO / opt', 'A*-ACO / centre', 'A*-ACO / any',
              'A*-ACO worst / any', 'A*-ACO time median [ms]', 'A* + smoothing time median [ms]',
              'any-angle limit time (mean) [s]']
    rows = []
    for m in data:
        cases = m['cases']
        match = sum(1 for c in cases if c['astar'].ok
                    and abs(c['astar'].raw_length_cells - c['scenario'].optimal_length) < 1e-6)
        aaco_opt, aaco_centre, aaco_any, times = [], [], [], []
        for c in cases:
            for r in c['aaco']:
                if r.ok:
                    aaco_opt.append(r.length_cells / c['scenario'].optimal_length)
                    aaco_any.append(r.length_cells / c['any_angle'])
                    if math.isfinite(c['centre']):
                        aaco_centre.append(r.length_cells / c['centre'])
                    times.append(r.time_total_s)
        smooth_any = [c['smooth'].length_cells / c['any_angle'] for c in cases if c['smooth'].ok]
        centre = summary(aaco_centre)
        rows.append([
            f'{m["name"]} ({m["grid"].height}×{m["grid"].width})',
            f'{len(cases)} / {m["scenario_count"]}', f'{match} / {len(cases)}',
            f'{summary(smooth_any)["mean"]:.4f}', f'{summary(aaco_opt)["mean"]:.4f}',
            '–' if centre['n'] == 0 else f'{centre["mean"]:.4f}',
            f'{summary(aaco_any)["mean"]:.4f}', f'{summary(aaco_any)["max"]:.4f}',
            fmt_ms(summary(times)['median']),
            fmt_ms(summary(c['smooth'].time_total_s for c in cases)['median']),
            f'{statistics.fmean(c["any_angle_s"] for c in cases):.2f}'])
    lines += md_table(header, rows)
    bad = [(m['name'], c['scenario']) for m in data for c in m['cases']
           for r in [c['smooth'], *c['aaco']] if r.ok and not r.collision_free]
    lines += ['', 'Strict check of every returned path: '
              + (f'{len(bad)} paths fail' if bad else 'all clear.'), '']
    return lines


def ros_cases_for(grid: GridMap, rel: str, name: str = '', inflate_s: float = float('nan'),
                  quick: bool = False) -> dict[str, Any]:
    """Pick the start/goal pairs of an inflated map (module docstring rule)."""
    try:
        from skimage.measure import label
    except ImportError:
        label = None
    free = ~grid.blocked
    if label is not None:
        lab = label(free, connectivity=1)
        counts = np.bincount(lab.ravel())
        counts[0] = 0
        comp = lab == counts.argmax()
    else:  # pragma: no cover - skimage is in the bench extra
        comp = free
    rr, cc = np.nonzero(comp)
    r0, r1, c0, c1 = rr.min(), rr.max(), cc.min(), cc.max()

    def near(fr, fc):
        tr, tc = r0 + fr * (r1 - r0), c0 + fc * (c1 - c0)
        i = int(np.argmin((rr - tr) ** 2 + (cc - tc) ** 2))
        return int(rr[i]), int(cc[i])

    pairs = [('A', near(0.1, 0.1), near(0.9, 0.9)), ('B', near(0.9, 0.1), near(0.1, 0.9))]
    if quick:
        pairs = pairs[:1]
    return {'name': name or rel, 'path': rel, 'grid': grid, 'inflate_s': inflate_s,
            'pairs': pairs, 'component': int(comp.sum()), 'free': int(free.sum())}


def ros_cases(quick: bool, only: str | None = None) -> list[dict[str, Any]]:
    """Load, inflate and pick the start/goal pairs of the ROS maps."""
    out = []
    for name, rel in ROS_MAPS.items():
        if only is not None and name != only:
            continue
        path = map_file(rel)
        if path is None:
            continue
        grid0 = load_map_server_yaml(path).to_grid()
        t0 = time.perf_counter()
        grid = inflate(grid0, ROBOT_RADIUS_M)
        inflate_s = time.perf_counter() - t0
        out.append(ros_cases_for(grid, rel, name, inflate_s, quick))
    return out


#: Rows of the ROS table: label, config overrides on the paper preset.
ROS_ROWS = [
    ('A* alone', {'algorithm': 'astar', 'smoothing': 'none'}),
    ('A* + smoothing', {'algorithm': 'astar'}),
    ('A*-ACO', {}),
    ('A*-ACO, downsample 3', {'downsample_factor': 3}),
    ('A*-ACO, downsample 5', {'downsample_factor': 5}),
    ('A*-ACO, downsample 3, 16-connected A*, optimal',
     {'downsample_factor': 3, 'astar_connectivity': 16, 'shortcut': 'optimal'}),
    ('A*-ACO, corridor 20 cells', {'corridor_radius_cells': 20}),
]


def run_ros(cases: list[dict[str, Any]], seeds: int) -> list[dict[str, Any]]:
    """Run the ROS rows on every pair."""
    out = []
    for case in cases:
        grid = case['grid']
        corners = len(optimal.convex_corners(grid.blocked))
        for tag, start, goal in case['pairs']:
            octile = optimal.octile_length(grid.blocked, start, goal)
            any_angle = math.nan
            if corners <= ANY_ANGLE_MAX_CORNERS:
                any_angle = optimal.any_angle_optimum(grid.blocked, start, goal, octile)
            rows = {label: [] for label, _ in ROS_ROWS}
            for k in range(seeds):      # A* rows are deterministic: repeated for timing
                for label, overrides in ROS_ROWS:
                    rows[label].append(timed_plan(
                        grid, start, goal, PlannerConfig.preset('paper', **overrides, seed=k)))
            out.append({'case': case, 'tag': tag, 'start': start, 'goal': goal,
                        'octile': octile, 'any_angle': any_angle, 'rows': rows,
                        'corners': corners})
    return out


def ros_markdown(data: list[dict[str, Any]], cases: list[dict[str, Any]],
                 seeds: int) -> list[str]:
    """Return the ROS maps tables."""
    lines = [
        '## ROS maps', '',
        f'Robot radius {ROBOT_RADIUS_M} m (exact disk inflation, '
        '`aaco_planner.core.inflation.inflate`), unknown cells blocked, occupied threshold 65. '
        'Start/goal rule: the largest 4-connected free component after inflation, its '
        'bounding box, the component cells nearest to 10 %/90 % of the box (pair A: '
        '(10 %, 10 %) → (90 %, 90 %) in (row, col); pair B: (90 %, 10 %) → (10 %, 90 %)). '
        f'Every row runs {seeds} times (A*-ACO rows with seeds 0..{seeds - 1}), interleaved; '
        'times are medians. Traditional ACO is not run here (its ants wander up to '
        'H·W steps on maps of 10⁶ cells). The any-angle limit is computed only where the '
        f'inflated map has ≤ {ANY_ANGLE_MAX_CORNERS} convex corners.', '']
    lines += md_table(
        ['map', 'file', 'cells (H×W), resolution', 'inflation time [ms]',
         'free cells (largest component)', 'pairs: start → goal (row, col) = (x, y) m'],
        [[c['name'], f'`{c["path"]}`',
          f'{c["grid"].height}×{c["grid"].width}, {c["grid"].resolution_m:g} m',
          fmt_ms(c['inflate_s']), f'{c["free"]} ({c["component"]})',
          '; '.join(f'{t}: {s} → {g} = ({_xy(c["grid"], s)}) → ({_xy(c["grid"], g)})'
                    for t, s, g in c['pairs'])] for c in cases])
    lines.append('')
    header = ['map / pair', 'algorithm', 'time median [ms]', 'wall median [ms]',
              'A* / colony / smoothing [ms]', 'length [cells]', 'length [m]',
              'length / octile opt', 'length / any-angle opt', 'iterations', 'strict check']
    rows = []
    for d in data:
        grid = d['case']['grid']
        for label, runs in d['rows'].items():
            ok = [r for r in runs if r.ok]
            if not ok:
                rows.append([f'{d["case"]["name"]} {d["tag"]}', label, 'failed: '
                             + '; '.join(r.error for r in runs)] + [''] * 8)
                continue
            t = summary(r.time_total_s for r in ok)
            length = summary(r.length_cells for r in ok)
            split = '/'.join(fmt_ms(summary(getattr(r, f) for r in ok)['median'])
                             for f in ('time_astar_s', 'time_colony_s', 'time_smoothing_s'))
            rows.append([
                f'{d["case"]["name"]} {d["tag"]}', label, fmt_ms(t['median']),
                fmt_ms(summary(r.wall_s for r in ok)['median']), split,
                f'{length["mean"]:.2f}', f'{length["mean"] * grid.resolution_m:.3f}',
                f'{length["mean"] / d["octile"]:.4f}',
                '–' if not math.isfinite(d['any_angle'])
                else f'{length["mean"] / d["any_angle"]:.4f}',
                f'{summary(r.iterations for r in ok)["mean"]:.1f}',
                'clear' if all(r.collision_free for r in ok) else 'FAILS'])
    lines += md_table(header, rows)
    lines.append('')
    return lines


def _xy(grid: GridMap, cell: tuple[int, int]) -> str:
    x, y = grid.cell_to_world(*cell)
    return f'{x:.2f}, {y:.2f}'


def run_peers(groups: dict[str, list[tuple[np.ndarray, tuple, tuple, float]]],
              repeats: int) -> dict[str, Any]:
    """Run every available peer on every case of every group; cases carry the octile optimum."""
    peers = bpeers.available_peers()
    out = {'peers': peers, 'missing': bpeers.missing_peers(), 'groups': {}}
    for group, cases in groups.items():
        res = {}
        for peer in peers:
            stats = []
            for blocked, start, goal, octile in cases:
                if blocked.size > peer.max_cells:
                    stats.append(None)
                    continue
                times = []
                path = None
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    path = peer.run(blocked, start, goal)
                    times.append(time.perf_counter() - t0)
                if path is None:
                    stats.append(('none', statistics.median(times)))
                    continue
                measure = bpeers.polyline_stats if peer.any_angle else bpeers.path_stats
                stats.append((measure(blocked, path, start, goal),
                              statistics.median(times), octile))
            res[peer.name] = stats
        out['groups'][group] = res
    return out


def peers_markdown(data: dict[str, Any], repeats: int) -> list[str]:
    """Return the peers table."""
    lines = ['## Peers in the same run', '',
             f'Each peer\'s time is the median of {repeats} calls per case (its own '
             'preprocessing included: building its cost array or grid object). Lengths are '
             'measured by us (1 per straight step, √2 per diagonal). A corner cut is a '
             'diagonal step with a blocked side cell: the step squeezes between two cells '
             'and fails our no-corner-cutting rule. For Theta* (waypoints, not unit steps) '
             '"other bad steps" counts segments that fail the strict exact test.', '']
    lines += md_table(['peer', 'diagonal rule'],
                      [[p.name, p.diagonal_rule] for p in data['peers']])
    for msg in data['missing']:
        lines.append(f'\n*{msg}*')
    lines.append('')
    header = ['case group', 'peer', 'paths found', 'length / octile opt (mean)',
              'paths that cut corners', 'corner-cut steps', 'other bad steps',
              'time median [ms]']
    rows = []
    for group, res in data['groups'].items():
        for name, stats in res.items():
            run = [s for s in stats if s is not None]
            if not run:
                rows.append([group, name, 'skipped (map larger than the peer\'s limit)']
                            + [''] * 5)
                continue
            found = [s for s in run if s[0] != 'none']
            ratio = summary(s[0].length_cells / s[2] for s in found)
            cut_paths = sum(1 for s in found if s[0].corner_cuts)
            cut_steps = sum(s[0].corner_cuts for s in found)
            rows.append([group, name, f'{len(found)} / {len(run)}', f'{ratio["mean"]:.4f}',
                         cut_paths, cut_steps,
                         sum(s[0].bad_steps + (not s[0].endpoints_ok) for s in found),
                         fmt_ms(summary(s[1] for s in run)['median'])])
    lines += md_table(header, rows)
    lines.append('')
    return lines
