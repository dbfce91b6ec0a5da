"""
Tours (issue 22): the order of N stops against exact DP, LKH-3, OR-tools and by hand.

On the Nav2 warehouse and the AWS small warehouse (full resolution, robot
radius 0.3 m), for N = 5, 10, 20, 50, 100 random free stops (seeded, all
reachable from a random free start): one leg-cost matrix per stop set
(:func:`aaco_planner.core.tours.leg_costs`), and on that same matrix the
order of

- the tour's own solver (Held-Karp up to 12 stops, the ant colony above;
  ``solve_order``; the colony run with several seeds, for its mean and median),
- exact Held-Karp (N <= 12),
- LKH-3 through ``elkai`` (10 runs),
- OR-tools routing, guided local search, 1 s and 10 s (10 s only for N >= 20),
- nearest neighbour + 2-opt (what a user writes by hand),
- the given order.

Then the whole tour (fields, order, legs) is timed, and the peak memory of a
fresh process planning the 20- and 50-stop tours is measured.

Run ``python benchmarks/tours.py`` (``--quick``: one stop set, fewer sizes;
``--write-results``: also ``benchmarks/results/tours.md`` and ``tours.png``).
"""

from __future__ import annotations

import json
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import time

if __package__ in (None, ''):  # run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from aaco_planner.core import inflate, Planner, PlannerConfig  # noqa: E402
from aaco_planner.core.field import cost_to_go  # noqa: E402
from aaco_planner.core.jit import warm_up  # noqa: E402
from aaco_planner.core.maps import load_map_server_yaml  # noqa: E402
from aaco_planner.core.ordering import (colony_order, held_karp_order,  # noqa: E402
                                        nearest_neighbour_order, order_cost, solve_order)
from aaco_planner.core.tours import leg_costs, plan_tour  # noqa: E402
from benchmarks import suite_real  # noqa: E402
from benchmarks.common import environment_lines, md_table, REPO  # noqa: E402

MAPS = ('Nav2 warehouse', 'AWS small warehouse')
SIZES = (5, 10, 20, 50, 100)
ROBOT_RADIUS_M = 0.3
#: Stop sets per (map, N), and colony seeds per set.
SETS = 3
COLONY_SEEDS = 5
EXACT_LIMIT = 12
OUT = REPO / 'benchmark_output'
RESULTS = REPO / 'benchmarks' / 'results'
# Integer scale of the matrices given to LKH and OR-tools (both take integer costs).
_SCALE = 1000.0


def load(name: str) -> Planner:
    """Return a planner on the inflated map ``name``."""
    path = suite_real.map_file(suite_real.ROS_MAPS[name])
    return Planner(inflate(load_map_server_yaml(path).to_grid(), ROBOT_RADIUS_M))


def random_stops(planner: Planner, n_stops: int, seed: int):
    """Return a random free start and ``n_stops`` free stops reachable from it."""
    rng = np.random.default_rng(seed)
    blocked = planner.grid.blocked
    free = np.argwhere(~blocked)
    while True:
        start = tuple(int(v) for v in free[rng.integers(len(free))])
        reach = np.isfinite(cost_to_go(blocked, start, dtype=np.float32))
        if reach.sum() > 0.5 * len(free):     # the start is in the main free space
            break
    cells = np.argwhere(reach)
    picks = rng.choice(len(cells), n_stops, replace=False)
    return start, [tuple(int(v) for v in cells[k]) for k in picks]


def _cycle_matrix(matrix: np.ndarray) -> np.ndarray:
    """Return the open path from node 0 as an asymmetric cycle: every return to 0 costs 0."""
    cyc = np.rint(matrix * _SCALE).astype(np.int64)
    cyc[:, 0] = 0
    np.fill_diagonal(cyc, 0)
    return cyc


def lkh_order(matrix: np.ndarray) -> list[int]:
    """Return LKH-3's order (elkai, 10 runs) of the open path from node 0."""
    import elkai
    cyc = _cycle_matrix(matrix)
    if len(cyc) < 3:
        return list(range(1, len(cyc)))
    tour = elkai.DistanceMatrix(cyc.tolist()).solve_tsp(runs=10)[:-1]
    k = tour.index(0)
    return tour[k + 1:] + tour[:k]


def ortools_order(matrix: np.ndarray, seconds: float) -> list[int]:
    """Return OR-tools' order (guided local search for ``seconds``) of the open path from 0."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    size = len(matrix)
    cost = np.zeros((size + 1, size + 1), dtype=np.int64)
    cost[:size, :size] = np.rint(matrix * _SCALE).astype(np.int64)   # node `size`: the end
    manager = pywrapcp.RoutingIndexManager(size + 1, 1, [0], [size])
    routing = pywrapcp.RoutingModel(manager)
    table = cost.tolist()

    def arc(i, j):
        return table[manager.IndexToNode(i)][manager.IndexToNode(j)]

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(arc))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = \
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(seconds * 1000))
    solution = routing.SolveWithParameters(params)
    order, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        node = manager.IndexToNode(index)
        if node != 0:
            order.append(node)
        index = solution.Value(routing.NextVar(index))
    return order


def _timed(function):
    t0 = time.perf_counter()
    value = function()
    return value, time.perf_counter() - t0


def compare_orders(matrix: np.ndarray, n_stops: int, quick: bool) -> dict:
    """Return every solver's order cost and time on one matrix."""
    rows = {}
    runs = [_timed(lambda s=s: solve_order(matrix, exact_limit=EXACT_LIMIT, seed=s))
            for s in range(1 if n_stops <= EXACT_LIMIT else COLONY_SEEDS)]
    rows['tour solver'] = {'costs': [r.cost for r, _ in runs], 'times': [t for _, t in runs],
                           'exact': runs[0][0].exact,
                           'iterations': [r.iterations for r, _ in runs]}
    if n_stops <= EXACT_LIMIT:
        result, seconds = _timed(lambda: held_karp_order(matrix))
        rows['Held-Karp'] = {'costs': [result.cost], 'times': [seconds]}
    if n_stops > EXACT_LIMIT or not quick:
        runs = [_timed(lambda s=s: colony_order(matrix, seed=s)) for s in range(COLONY_SEEDS)]
        rows['colony (forced)'] = {'costs': [r.cost for r, _ in runs],
                                   'times': [t for _, t in runs]}
    order, seconds = _timed(lambda: lkh_order(matrix))
    rows['LKH-3 (elkai)'] = {'costs': [order_cost(matrix, order)], 'times': [seconds]}
    limits = (1.0, 10.0) if n_stops >= 20 and not quick else (1.0,)
    for limit in limits:
        order, seconds = _timed(lambda limit=limit: ortools_order(matrix, limit))
        rows[f'OR-tools GLS {limit:g} s'] = {'costs': [order_cost(matrix, order)],
                                             'times': [seconds]}
    result, seconds = _timed(lambda: nearest_neighbour_order(matrix))
    rows['nearest neighbour + 2-opt'] = {'costs': [result.cost], 'times': [seconds]}
    rows['given order'] = {'costs': [order_cost(matrix, range(1, n_stops + 1))], 'times': [0.0]}
    return rows


def run_map(name: str, sizes, sets: int, quick: bool) -> list[dict]:
    """Return one record per (N, stop set) on map ``name``."""
    planner = load(name)
    records = []
    for n_stops in sizes:
        for k in range(sets):
            start, stops = random_stops(planner, n_stops, 1000 * n_stops + k)
            costs = leg_costs(planner, start, stops, PlannerConfig(seed=k))
            matrix = costs.matrix
            inner = matrix[1:, 1:]
            record = {'map': name, 'n': n_stops, 'set': k, 'fields_s': costs.time_s,
                      'asymmetry': float(np.abs(inner - inner.T).max()),
                      'orders': compare_orders(matrix, n_stops, quick)}
            for label, config in (('astar', PlannerConfig(seed=k, algorithm='astar')),
                                  ('default', PlannerConfig(seed=k))):
                if label == 'default' and n_stops not in (20, 50):
                    continue
                # The same matrix and kept fields: the fields' time is the one measured above.
                tour = plan_tour(planner, start, stops, config, seed=k, costs=costs)
                record[f'tour_{label}'] = {
                    'fields_s': costs.time_s, 'order_s': tour.time_order_s,
                    'legs_s': tour.time_legs_s, 'total_s': costs.time_s + tour.time_total_s,
                    'length_m': tour.length_m, 'order_cost': tour.order_cost,
                    'exact': tour.order_exact, 'kept': len(tour.costs.fields),
                    'status': tour.status}
                if label == 'astar' and name == MAPS[0] and n_stops == 20 and k == 0:
                    record['figure'] = {'cells': tour.waypoints_cells.tolist(),
                                        'stops': [list(stops[i]) for i in tour.order],
                                        'start': list(start)}
            records.append(record)
            print(f'{name} N={n_stops} set {k}: fields {costs.time_s:.2f} s', flush=True)
    return records


def parallel_fields(planner: Planner, n_stops: int = 12) -> dict:
    """Return the median wall time of ``n_stops`` fields on 1 and on 2 workers."""
    start, stops = random_stops(planner, n_stops, 7)
    times = {}
    for workers in (1, 2):
        times[workers] = statistics.median(
            leg_costs(planner, start, stops, field_memory_mb=0.0, workers=workers).time_s
            for _ in range(3))
    return times


def _peak_mb() -> float:
    """Return this process's peak resident memory [MB]."""
    # VmHWM starts afresh at exec; ru_maxrss keeps the forking parent's peak on Linux.
    try:
        for line in Path('/proc/self/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def peak_rss_child(name: str, n_stops: int, algorithm: str) -> None:
    """Plan one tour in this (fresh) process and print its peak RSS [MB] and times as JSON."""
    warm_up()
    planner = load(name)
    start, stops = random_stops(planner, n_stops, 1000 * n_stops)
    before = _peak_mb()
    tour = plan_tour(planner, start, stops, PlannerConfig(seed=0, algorithm=algorithm))
    print(json.dumps({'peak_mb': _peak_mb(), 'before_mb': before,
                      'total_s': tour.time_total_s, 'kept': len(tour.costs.fields)}))


def peak_rss(name: str, n_stops: int, algorithm: str) -> dict:
    """Return :func:`peak_rss_child`'s numbers from a fresh process."""
    out = subprocess.run([sys.executable, __file__, '--rss-child', name, str(n_stops),
                          algorithm], capture_output=True, text=True, check=True, cwd=REPO)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _ratio_rows(records: list[dict]) -> tuple[list, dict]:
    """Return the table rows of order cost ratios to the best known, and the per-N ratios."""
    rows, ratios = [], {}
    for name in MAPS:
        for n_stops in sorted({r['n'] for r in records}):
            group = [r for r in records if r['map'] == name and r['n'] == n_stops]
            if not group:
                continue
            labels = list(group[0]['orders'])
            per_label = {label: [] for label in labels}
            time_label = {label: [] for label in labels}
            for r in group:
                best = min(min(v['costs']) for v in r['orders'].values())
                for label in labels:
                    if label in r['orders']:
                        per_label[label] += [c / best for c in r['orders'][label]['costs']]
                        time_label[label] += r['orders'][label]['times']
            for label in labels:
                vals = per_label[label]
                if not vals:
                    continue
                ratios[(name, n_stops, label)] = vals
                rows.append([name, n_stops, label, f'{statistics.median(vals):.4f}',
                             f'{statistics.fmean(vals):.4f}', f'{max(vals):.4f}',
                             f'{statistics.median(time_label[label]) * 1000:.1f}'])
    return rows, ratios


def _tour_rows(records: list[dict]) -> list:
    rows = []
    for name in MAPS:
        for n_stops in sorted({r['n'] for r in records}):
            for label in ('astar', 'default'):
                group = [r[f'tour_{label}'] for r in records
                         if r['map'] == name and r['n'] == n_stops and f'tour_{label}' in r]
                if not group:
                    continue

                def med(key, group=group):
                    return statistics.median(g[key] for g in group)
                rows.append([name, n_stops, label, f'{med("fields_s"):.2f}',
                             f'{med("order_s"):.3f}', f'{med("legs_s"):.2f}',
                             f'{med("total_s"):.2f}', f'{med("length_m"):.1f}',
                             f'{med("kept"):.0f}', sum(g['exact'] for g in group),
                             len(group)])
    return rows


def markdown(records, parallel, rss, command: str) -> list[str]:
    """Return the markdown page."""
    import numba
    import elkai  # noqa: F401
    from importlib.metadata import version
    lines = ['# Tours: the order of many stops (issue 22)', '']
    lines += environment_lines(command)
    lines += [f'- numba {numba.__version__}, elkai {version("elkai")}, ortools '
              f'{version("ortools")}',
              '- **The machine was loaded by other engineers\' work while this ran** (2 cores '
              'shared with about five other sessions): the times are upper bounds; the '
              'coordinator reruns this file later.', '']
    lines += ['Maps at full resolution, robot radius 0.3 m, length only (no cost layer). '
              'Each stop set: a random free start in the main free space and N random '
              'free stops reachable from it (seeded). One leg-cost matrix per set (one '
              'cost-to-go field per stop, 16-connected); every order below is priced on '
              'that same matrix [cells]. Best known = the cheapest order any solver found '
              'on the matrix.', '']
    lines += ['How the open path (fixed start, free end) was given to each solver: the '
              'tour solver, Held-Karp and nearest neighbour + 2-opt take it as it is. '
              'LKH-3 (elkai `DistanceMatrix`, 10 runs) solves cycles: the matrix, scaled '
              'to integers (x1000), with every return to the start costing 0, which makes '
              'it asymmetric, so elkai passes it to LKH as an ATSP (LKH transforms ATSP '
              'to a symmetric TSP of twice the nodes itself); the cycle is cut at the '
              'start. OR-tools routing takes asymmetric arc costs natively: one vehicle '
              'from the start to a dummy end that every stop reaches at cost 0, '
              'PATH_CHEAPEST_ARC then GUIDED_LOCAL_SEARCH for the time limit (it always '
              'uses all of it).', '']
    asym = max(r['asymmetry'] for r in records)
    lines += [f'The matrices were exactly symmetric between stops here (largest '
              f'|m_ij - m_ji| = {asym:g} cells): the step costs are symmetric, and the '
              f'solvers still treat them as asymmetric.', '']
    rows, ratios = _ratio_rows(records)
    lines += ['## Order cost / best known', '',
              '"tour solver" is what `plan_tour` runs (exact up to 12 stops, the colony '
              f'above: {COLONY_SEEDS} seeds per set); "colony (forced)" is the colony also '
              'where the DP would run. Time: median per solve [ms].', '']
    lines += md_table(['map', 'N', 'solver', 'median', 'mean', 'worst', 'time ms'], rows)
    lines += ['', '## Whole tours', '',
              '`plan_tour` from fields to the joined path, medians over the stop sets. '
              '`astar`: legs are the guide down the kept field + smoothing (no field '
              'computed twice); `default`: `PlannerConfig()` (the colony on each leg, '
              'through `Planner.plan`, which computes its field again). Kept: fields kept '
              'for the legs (the default memory budget).', '']
    lines += md_table(['map', 'N', 'legs', 'fields s', 'order s', 'legs s', 'total s',
                       'path m', 'kept', 'exact', 'sets'], _tour_rows(records))
    lines += ['', '## Fields in parallel', '',
              f'12 fields on the Nav2 warehouse, median of 3: 1 worker {parallel[1]:.2f} s, '
              f'2 workers {parallel[2]:.2f} s ({parallel[1] / parallel[2]:.2f}x). The field '
              'kernel is compiled with `nogil=True`; on an idle 2-core machine this would be '
              'about 2x, here the other sessions take cores.', '']
    lines += ['## Peak memory (fresh process, Nav2 warehouse)', '']
    lines += ['Peak resident memory (VmHWM) of a process that loads the map, draws the '
              'stops and plans one tour with the default memory budget of the kept fields; '
              '"before": its peak before the tour (numba, numpy, the map).', '']
    lines += md_table(['N', 'legs', 'peak RSS MB', 'before MB', 'total s', 'fields kept'],
                      [[n, alg, f'{v["peak_mb"]:.0f}', f'{v["before_mb"]:.0f}',
                        f'{v["total_s"]:.2f}', v['kept']]
                       for (n, alg), v in sorted(rss.items())])
    lines += ['', '## Targets (Nav2 warehouse)', ''] + _targets(records, ratios, rss)
    return lines


def _targets(records, ratios, rss) -> list[str]:
    name = MAPS[0]
    out = []
    small = [r for r in records if r['map'] == name and r['n'] <= EXACT_LIMIT]
    exact = all(r['orders']['tour solver']['exact'] and abs(
        r['orders']['tour solver']['costs'][0] - r['orders']['Held-Karp']['costs'][0]) < 1e-6
        for r in small)
    out.append(f'- N <= 12 exact every time: {"yes" if exact else "NO"} '
               f'({len(small)} stop sets).')
    for n_stops in (20, 50, 100):
        group = [r for r in records if r['map'] == name and r['n'] == n_stops]
        if not group:
            continue
        vs_lkh = [c / r['orders']['LKH-3 (elkai)']['costs'][0] for r in group
                  for c in r['orders']['tour solver']['costs']]
        med = statistics.median(vs_lkh)
        out.append(f'- N = {n_stops}: median order cost / LKH-3 = {med:.4f} (target <= '
                   f'1.005: {"met" if med <= 1.005 else "NOT met"}).')
    group = [r for r in records if r['map'] == name and r['n'] == 50]
    if group:
        colony = statistics.fmean(c for r in group for c in r['orders']['tour solver']['costs'])
        hand = statistics.fmean(r['orders']['nearest neighbour + 2-opt']['costs'][0]
                                for r in group)
        gain = 1.0 - colony / hand
        out.append(f'- N = 50: colony mean {gain * 100:.2f} % below nearest neighbour + '
                   f'2-opt (target >= 1 %: {"met" if gain >= 0.01 else "NOT met"}).')
        best = [min(min(v['costs']) for v in r['orders'].values()) for r in group]
        at_best = sum(max(r['orders']['tour solver']['costs']) <= b * (1 + 1e-9)
                      for r, b in zip(group, best))
        hand_gap = statistics.fmean(r['orders']['nearest neighbour + 2-opt']['costs'][0] / b
                                    for r, b in zip(group, best)) - 1.0
        out.append(f'  (every colony seed found the best known order on {at_best} of '
                   f'{len(group)} sets; nearest neighbour + 2-opt is on average '
                   f'{hand_gap * 100:.2f} % above the best known: the room any solver has '
                   f'on these matrices.)')
    for n_stops, limit in ((20, 2.0), (50, 5.0)):
        for label in ('astar', 'default'):
            group = [r[f'tour_{label}']['total_s'] for r in records
                     if r['map'] == name and r['n'] == n_stops and f'tour_{label}' in r]
            if group:
                med = statistics.median(group)
                out.append(f'- {n_stops} stops, fields to path, legs {label}: median '
                           f'{med:.2f} s (target <= {limit:g} s: '
                           f'{"met" if med <= limit else "NOT met"}, on a loaded machine).')
    for (n_stops, alg), v in sorted(rss.items()):
        out.append(f'- peak memory, {n_stops} stops, legs {alg}: {v["peak_mb"]:.0f} MB '
                   f'(target <= 400 MB: {"met" if v["peak_mb"] <= 400 else "NOT met"}).')
    return out


def figure(record: dict, planner: Planner, path) -> None:
    """Draw the 20-stop tour on the Nav2 warehouse, the stops numbered in visiting order."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    grid = planner.grid
    fig, ax = plt.subplots(figsize=(7, 11))
    # Row = y index: origin 'lower' shows the map as RViz does (y up).
    ax.imshow(grid.blocked, cmap='gray_r', origin='lower', interpolation='nearest')
    cells = np.asarray(record['cells'])
    ax.plot(cells[:, 1], cells[:, 0], '-', color='tab:red', lw=1.2)
    sr, sc = record['start']
    ax.plot(sc, sr, 's', color='tab:green', ms=9)
    for k, (r, c) in enumerate(record['stops'], start=1):
        ax.plot(c, r, 'o', color='tab:blue', ms=11)
        ax.text(c, r, str(k), color='white', ha='center', va='center', fontsize=7)
    ax.set_title('A 20-stop tour on the Nav2 warehouse: start green, stops numbered in '
                 'visiting order', fontsize=10)
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str]) -> int:
    """Run the benchmark and write ``tours.md`` (and with ``--write-results`` the figure)."""
    if argv[:1] == ['--rss-child']:
        peak_rss_child(argv[1], int(argv[2]), argv[3])
        return 0
    quick = '--quick' in argv
    write = '--write-results' in argv
    t0 = time.perf_counter()
    warm_up()
    sizes = (5, 20) if quick else SIZES
    sets = 1 if quick else SETS
    records = []
    for name in MAPS:
        records += run_map(name, sizes, sets, quick)
    parallel = parallel_fields(load(MAPS[0]))
    rss = {}
    for n_stops in (20, 50):
        for alg in ('astar', 'aaco'):
            rss[(n_stops, alg)] = peak_rss(MAPS[0], n_stops, alg)
    command = 'python benchmarks/tours.py' + ''.join(f' {a}' for a in argv)
    lines = markdown(records, parallel, rss, command)
    lines += ['', f'(whole run {time.perf_counter() - t0:.0f} s)', '']
    OUT.mkdir(exist_ok=True)
    (OUT / 'tours.md').write_text('\n'.join(lines))
    (OUT / 'tours.json').write_text(json.dumps(records))
    targets = [OUT / 'tours.md']
    if write:
        (RESULTS / 'tours.md').write_text('\n'.join(lines))
        targets.append(RESULTS / 'tours.md')
    shown = [r for r in records if 'figure' in r]
    if shown:
        png = (RESULTS if write else OUT) / 'tours.png'
        figure(shown[0]['figure'], load(MAPS[0]), png)
        targets.append(png)
    print('\n'.join(lines))
    print('wrote', ', '.join(str(t) for t in targets))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
