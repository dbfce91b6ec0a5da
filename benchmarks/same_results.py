"""
Record, or compare against, the planner's waypoints on the benchmark pairs.

A refactoring must not change a result: the same seed on the same map gives
the same waypoints.  This script plans a fixed set of cases (both real
warehouses at full resolution with the benchmark pairs, length-only and the
cost-aware profile; the paper's maps with the defaults, the paper preset and
traditional ACO) and writes the waypoints, or checks them against a file
written earlier::

    python benchmarks/same_results.py --write test/data/same_results.json
    python benchmarks/same_results.py --check test/data/same_results.json

The pairs are chosen by the benchmarks' own rules (``suite_real`` pairs A and
B, ``engine.far_pairs`` seed 9) when writing and stored in the file, so the
check needs neither scikit-image nor the rules.  ``test/test_same_results.py``
runs the check.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any, Iterator

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from aaco_planner.core import GridMap, Planner, PlannerConfig  # noqa: E402
from aaco_planner.core.errors import PlanningError  # noqa: E402
from aaco_planner.core.inflation import planning_grid  # noqa: E402

# The one lookup of the third-party maps, shared with the tests.
sys.path.append(str(REPO / 'test'))
from third_party_maps import third_party_maps_dir  # noqa: E402

ROBOT_RADIUS_M = 0.3
#: The maps, relative to the third-party maps folder (the Nav2 one is also bundled).
REAL_MAPS = {
    'Nav2 warehouse': 'ros/nav2_bringup/warehouse.yaml',
    'AWS small warehouse': 'ros/aws_small_warehouse/map.yaml',
}
#: Map preparation of the cost-aware cases (config/warehouse.yaml's profile).
COST_PROFILE = {'inflation_radius_m': 0.55, 'cost_scaling_factor': 3.0}
#: (label, preset, overrides, seed) planned on every real-map pair.
REAL_CONFIGS = [
    ('default seed 0', 'default', {}, 0),
    ('default seed 1', 'default', {}, 1),
    ('astar', 'default', {'algorithm': 'astar'}, 0),
]
COST_CONFIGS = [
    ('cost-aware seed 0', 'default', {'cost_weight': 3.0, 'turn_weight': 1.0}, 0),
]
PAPER_CONFIGS = [
    ('default seed 0', 'default', {}, 0),
    ('default seed 1', 'default', {}, 1),
    ('paper seed 0', 'paper', {}, 0),
    ('traditional seed 0', 'traditional', {}, 0),
]


def _maps_dir() -> Path:
    return third_party_maps_dir()


def _load_raw(relative: str) -> GridMap | None:
    from aaco_planner.mapfiles import load_map_server_yaml
    path = _maps_dir() / relative
    if not path.exists():
        return None
    return load_map_server_yaml(path).to_grid()


def _grids(raw: GridMap) -> tuple[GridMap, GridMap]:
    plain = planning_grid(raw, ROBOT_RADIUS_M, 0.0, 3.0)
    costed = planning_grid(raw, ROBOT_RADIUS_M, COST_PROFILE['inflation_radius_m'],
                           COST_PROFILE['cost_scaling_factor'])
    return plain, costed


def _pick_pairs(grid: GridMap, name: str) -> list[list[Any]]:
    from benchmarks import suite_real
    from benchmarks.engine import far_pairs
    case = suite_real.ros_cases_for(grid, REAL_MAPS[name], name)
    pairs = [[tag, list(s), list(g)] for tag, s, g in case['pairs']]
    pairs += [[f'R{k}', list(s), list(g)] for k, (s, g) in enumerate(far_pairs(grid, 6, 9))]
    return pairs


#: What a case records of its plan, and what the check compares.
_COMPARED = ('code', 'waypoints', 'raw_cells', 'source', 'length_m')


def _outcome(planner: Planner, start, goal, preset: str, overrides: dict,
             seed: int) -> dict[str, Any]:
    config = PlannerConfig.preset(preset, seed=seed, **overrides)
    try:
        result = planner.plan(tuple(start), tuple(goal), config)
    except PlanningError as exc:
        return {'code': exc.code}
    return {'code': result.status,
            'waypoints': np.asarray(result.waypoints_cells, dtype=int).tolist(),
            'raw_cells': int(len(result.raw_cells)), 'source': result.source,
            'length_m': round(float(result.length_m), 9)}


def _paper_cases() -> Iterator[tuple[str, GridMap, list, list]]:
    from benchmarks.maps import paper_maps
    for family in ('20x20', '30x30'):
        for pm in paper_maps(family, 4):
            yield pm.name, GridMap(pm.blocked, 1.0), list(pm.start), list(pm.goal)


def record() -> dict[str, Any]:
    """Plan every case; return the pairs, the configurations and the outcomes."""
    cases = []
    for name, relative in REAL_MAPS.items():
        raw = _load_raw(relative)
        if raw is None:
            raise SystemExit(f'missing map {relative}: set AACO_MAPS_DIR')
        plain, costed = _grids(raw)
        pairs = _pick_pairs(plain, name)
        for grid, configs, prep in ((plain, REAL_CONFIGS, 'plain'),
                                    (costed, COST_CONFIGS, 'cost')):
            planner = Planner(grid)
            for tag, start, goal in pairs:
                for label, preset, overrides, seed in configs:
                    cases.append({'map': name, 'prep': prep, 'pair': tag, 'start': start,
                                  'goal': goal, 'label': label, 'preset': preset,
                                  'overrides': overrides, 'seed': seed,
                                  **_outcome(planner, start, goal, preset, overrides, seed)})
    for name, grid, start, goal in _paper_cases():
        planner = Planner(grid)
        for label, preset, overrides, seed in PAPER_CONFIGS:
            cases.append({'map': name, 'prep': 'paper', 'pair': 'corner', 'start': start,
                          'goal': goal, 'label': label, 'preset': preset,
                          'overrides': overrides, 'seed': seed,
                          **_outcome(planner, start, goal, preset, overrides, seed)})
    return {'robot_radius_m': ROBOT_RADIUS_M, 'cost_profile': COST_PROFILE, 'cases': cases}


def check(recorded: dict[str, Any], which: str = 'all') -> list[str]:
    """
    Plan the recorded cases again; return a line per case that differs.

    ``which`` is ``'all'``, ``'paper'`` (the paper maps only) or ``'quick'``
    (the paper maps and pair A of each real map).
    """
    from benchmarks.maps import paper_maps
    paper = {pm.name: GridMap(pm.blocked, 1.0)
             for family in ('20x20', '30x30') for pm in paper_maps(family, 4)}
    grids: dict[tuple[str, str], GridMap] = {}
    planners: dict[tuple[str, str], Planner] = {}
    differences = []
    for case in recorded['cases']:
        if which == 'paper' and case['prep'] != 'paper':
            continue
        if which == 'quick' and case['prep'] != 'paper' and case['pair'] != 'A':
            continue
        key = (case['map'], case['prep'])
        if key not in planners:
            if case['prep'] == 'paper':
                grids[key] = paper[case['map']]
            else:
                raw = _load_raw(REAL_MAPS[case['map']])
                if raw is None:
                    differences.append(f'{case["map"]}: map missing')
                    continue
                plain, costed = _grids(raw)
                grids[(case['map'], 'plain')], grids[(case['map'], 'cost')] = plain, costed
            planners[key] = Planner(grids[key])
        got = _outcome(planners[key], case['start'], case['goal'], case['preset'],
                       case['overrides'], case['seed'])
        want = {k: case[k] for k in _COMPARED if k in case}
        if got != want:
            differences.append(
                f'{case["map"]} {case["prep"]} pair {case["pair"]} {case["label"]}: '
                f'{want.get("code")} {len(want.get("waypoints", []))} waypoints '
                f'{want.get("length_m")} m, now {got.get("code")} '
                f'{len(got.get("waypoints", []))} waypoints {got.get("length_m")} m')
    return differences


def main(argv: list[str] | None = None) -> int:
    """Write or check the record; exit 1 when a result differs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--write', metavar='FILE')
    group.add_argument('--check', metavar='FILE')
    parser.add_argument('--which', choices=('all', 'quick', 'paper'), default='all')
    args = parser.parse_args(argv)
    if args.write:
        data = record()
        Path(args.write).write_text(json.dumps(data, indent=None, separators=(',', ':'))
                                    + '\n')
        print(f'wrote {len(data["cases"])} cases to {args.write}')
        return 0
    differences = check(json.loads(Path(args.check).read_text()), args.which)
    for line in differences:
        print(line)
    print(f'{len(differences)} cases differ')
    return 1 if differences else 0


if __name__ == '__main__':
    sys.exit(main())
