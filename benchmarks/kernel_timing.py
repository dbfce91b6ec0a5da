"""
Time plans on the Nav2 warehouse pairs, here or in two checkouts alternately.

The pairs are the Nav2 warehouse's in ``test/data/same_results.json`` (pairs A
and B and the six far pairs), planned on the bundled map
``aaco_planner/maps/warehouse.yaml`` inflated for a 0.3 m robot, with the
defaults (length only, seed 0) and with the cost-aware profile
(``benchmarks/same_results.py``'s map preparation and weights).  Each pair is
planned ``--repeats`` times after a warm-up plan; the median is reported::

    python benchmarks/kernel_timing.py                 # this checkout, a table
    python benchmarks/kernel_timing.py --json          # medians as JSON
    python benchmarks/kernel_timing.py --compare OTHER --rounds 3

``--compare`` runs this script in this checkout and in ``OTHER`` (another
worktree, say of the commit before a change) in turn, ``--rounds`` times, each
in a fresh process, and prints per pair the median over rounds of each side and
their ratio (this / other), for the wall clock and the process's CPU time.
Alternating spreads a busy machine's noise over both sides.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

ROBOT_RADIUS_M = 0.3
MAP_NAME = 'Nav2 warehouse'
PROFILES = {
    # name: (prep, (inflation_radius_m, cost_scaling_factor), overrides)
    'default': ('plain', (0.0, 3.0), {}),
    'cost-aware': ('cost', (0.55, 3.0), {'cost_weight': 3.0, 'turn_weight': 1.0}),
}


def _pairs() -> list[tuple[str, tuple[int, int], tuple[int, int]]]:
    record = json.loads((REPO / 'test' / 'data' / 'same_results.json').read_text())
    pairs = {}
    for case in record['cases']:
        if case['map'] == MAP_NAME and case['prep'] == 'plain':
            pairs.setdefault(case['pair'], (tuple(case['start']), tuple(case['goal'])))
    return [(tag, start, goal) for tag, (start, goal) in pairs.items()]


def measure(repeats: int) -> dict[str, dict[str, dict[str, float]]]:
    """
    Return ``{clock: {profile: {pair: median plan seconds}}}`` for this checkout.

    The clocks are ``wall`` (``time.perf_counter``) and ``cpu``
    (``time.process_time``, which a machine busy with other work disturbs less).
    """
    from aaco_planner.core import jit, Planner, PlannerConfig
    from aaco_planner.core.inflation import planning_grid
    try:
        from aaco_planner.mapfiles import load_map_server_yaml
    except ImportError:  # a checkout from before the map loaders left the core
        from aaco_planner.core.maps import load_map_server_yaml
    import aaco_planner.core.planner  # noqa: F401 - registers every kernel's warm-up

    jit.warm_up()
    raw = load_map_server_yaml(REPO / 'aaco_planner' / 'maps' / 'warehouse.yaml').to_grid()
    medians: dict[str, dict[str, dict[str, float]]] = {'wall': {}, 'cpu': {}}
    for profile, (_, (inflation_m, scaling), overrides) in PROFILES.items():
        planner = Planner(planning_grid(raw, ROBOT_RADIUS_M, inflation_m, scaling))
        config = PlannerConfig.preset('default', seed=0, **overrides)
        medians['wall'][profile], medians['cpu'][profile] = {}, {}
        for tag, start, goal in _pairs():
            planner.plan(start, goal, config)  # the first plan of a pair fills caches
            wall, cpu = [], []
            for _ in range(repeats):
                wall_begun, cpu_begun = time.perf_counter(), time.process_time()
                planner.plan(start, goal, config)
                wall.append(time.perf_counter() - wall_begun)
                cpu.append(time.process_time() - cpu_begun)
            medians['wall'][profile][tag] = statistics.median(wall)
            medians['cpu'][profile][tag] = statistics.median(cpu)
    return medians


def _run_in(checkout: Path, repeats: int) -> dict[str, dict[str, float]]:
    env = {**os.environ, 'PYTHONPATH': str(checkout)}
    out = subprocess.run([sys.executable, str(checkout / 'benchmarks' / 'kernel_timing.py'),
                          '--json', '--repeats', str(repeats)],
                         cwd=checkout, env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare(other: Path, rounds: int, repeats: int) -> None:
    """Run both checkouts alternately and print the medians over rounds and their ratio."""
    here: list[dict] = []
    there: list[dict] = []
    for round_index in range(rounds):
        first_here = round_index % 2 == 0
        for side in ((REPO, here), (other, there)) if first_here else ((other, there),
                                                                       (REPO, here)):
            side[1].append(_run_in(side[0], repeats))
        print(f'round {round_index + 1}/{rounds} done', file=sys.stderr, flush=True)
    for clock in ('cpu', 'wall'):
        print(f'{clock} time: {"profile":<11} {"pair":<4} {"this ms":>8} {"other ms":>8} '
              f'{"ratio":>6}')
        ratios = []
        for profile in here[0][clock]:
            for tag in here[0][clock][profile]:
                mine = statistics.median(r[clock][profile][tag] for r in here) * 1e3
                theirs = statistics.median(r[clock][profile][tag] for r in there) * 1e3
                ratios.append(mine / theirs)
                print(f'{clock} time: {profile:<11} {tag:<4} {mine:8.1f} {theirs:8.1f} '
                      f'{mine / theirs:6.3f}')
        print(f'{clock} time: median ratio {statistics.median(ratios):.3f} over '
              f'{len(ratios)} pairs, {rounds} rounds of {repeats} plans')


def main(argv: list[str] | None = None) -> int:
    """Time this checkout, or compare it with another one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeats', type=int, default=5, help='plans per pair (median)')
    parser.add_argument('--json', action='store_true', help='print the medians as JSON')
    parser.add_argument('--compare', metavar='OTHER', type=Path,
                        help='another checkout to run alternately with this one')
    parser.add_argument('--rounds', type=int, default=3, help='alternations with --compare')
    args = parser.parse_args(argv)
    if args.compare is not None:
        compare(args.compare.resolve(), args.rounds, args.repeats)
        return 0
    medians = measure(args.repeats)
    if args.json:
        print(json.dumps(medians))
        return 0
    for profile, by_pair in medians['wall'].items():
        for tag, seconds in by_pair.items():
            print(f'{profile:<11} {tag:<4} {seconds * 1e3:8.1f} ms wall '
                  f'{medians["cpu"][profile][tag] * 1e3:8.1f} ms cpu')
    return 0


if __name__ == '__main__':
    sys.exit(main())
