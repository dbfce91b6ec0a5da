"""
Regenerate every benchmark result in one command.

``python benchmarks/run_all.py`` (full, under 30 min here) or ``--quick``
(under 2 min: fewer maps, seeds, scenarios and sizes).  ``--only`` runs some
sections: tables, shortcut, sweep, movingai, ros, peers, scale.

Results go to ``benchmark_output/full`` or ``benchmark_output/quick`` (not
tracked by git), or to ``--out DIR``; ``--write-results`` writes over the
tracked ``benchmarks/results/`` (``quick/`` with ``--quick``) instead.

The third-party maps (Moving AI, Nav2, AWS, turtlebot3) are looked up in
``$AACO_MAPS_DIR`` or ``../shared/maps`` beside the checkout; a missing map is
skipped, said on the console and listed in ``runtime.md`` and the section's
results.  Nav2's warehouse map falls back to the copy bundled with the package.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import common  # noqa: E402
from benchmarks import optimal  # noqa: E402
from benchmarks import scale as bscale  # noqa: E402
from benchmarks import suite_paper  # noqa: E402
from benchmarks import suite_real  # noqa: E402
from benchmarks import sweep as bsweep  # noqa: E402
from benchmarks.maps import paper_maps  # noqa: E402

SECTIONS = ('tables', 'shortcut', 'sweep', 'movingai', 'ros', 'peers', 'scale', 'engine',
            'replan', 'costaware')


def _write(path: Path, title: str, header: list[str], body: list[str]) -> None:
    path.write_text('\n'.join([f'# {title}', ''] + header + [''] + body) + '\n')
    print(f'wrote {path}', flush=True)


def _cross_check_los(lines: list[str]) -> None:
    """Compare our strict test with the core's segments_clear on random segments."""
    rng = np.random.default_rng(11)
    total = mismatch = 0
    for size, density in ((20, 0.125), (30, 0.25), (64, 0.3)):
        blocked = rng.random((size, size)) < density
        a = rng.integers(0, size, size=(3000, 2))
        b = rng.integers(0, size, size=(3000, 2))
        ours = optimal.strict_clear(blocked, a, b)
        core = common.segments_clear(blocked, a, b)
        total += len(a)
        mismatch += int((ours != core).sum())
    lines += [f'Cross-check: our strict segment test (`benchmarks/optimal.py`) and '
              f'`aaco_planner.core.line_of_sight.segments_clear` disagree on {mismatch} of '
              f'{total} random segments (20×20, 30×30 and 64×64 random maps).', '']
    if mismatch:
        print(f'WARNING: line-of-sight cross-check: {mismatch} mismatches', flush=True)


def output_folder(quick: bool, out: Path | None, write_results: bool) -> Path:
    """
    Return where this run writes: ``out``, the tracked results if asked, else benchmark_output.

    Only ``write_results`` writes over files git tracks (``benchmarks/results``).
    """
    here = Path(__file__).resolve().parent
    if write_results:
        return here / 'results' / ('quick' if quick else '')
    return out or (here.parent / 'benchmark_output' / ('quick' if quick else 'full'))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='the < 2 min version')
    parser.add_argument('--only', default=','.join(SECTIONS),
                        help=f'comma-separated sections of {", ".join(SECTIONS)}')
    parser.add_argument('--out', type=Path, default=None,
                        help='output folder (default benchmark_output/full or /quick)')
    parser.add_argument('--write-results', action='store_true',
                        help='write over the tracked benchmarks/results/ (what the README '
                             'quotes) instead of benchmark_output/')
    args = parser.parse_args(argv)
    sections = [s for s in args.only.split(',') if s]
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        parser.error(f'unknown sections: {", ".join(unknown)}')
    if args.out is not None and args.write_results:
        parser.error('--out and --write-results name two different folders: give one')
    out = output_folder(args.quick, args.out, args.write_results)
    out.mkdir(parents=True, exist_ok=True)
    print(f'writing results to {out}', flush=True)
    if suite_real.maps_dir().is_dir():
        print(f'third-party maps: {suite_real.maps_dir()}', flush=True)
    else:
        print(f'third-party maps: {suite_real.maps_dir()} does not exist; sections that need '
              f'them run on what there is ({suite_real.MAPS_HELP})', flush=True)
    command = 'python benchmarks/run_all.py' + (' --quick' if args.quick else '') + \
        ('' if args.only == ','.join(SECTIONS) else f' --only {args.only}')
    header = common.environment_lines(command)
    quick = args.quick
    seeds = 1 if quick else 3
    t_start = time.perf_counter()
    timings = []

    if 'tables' in sections:
        t0 = time.perf_counter()
        datas = [suite_paper.run_family('20x20', 3 if quick else None, seeds),
                 suite_paper.run_family('30x30', 3 if quick else None, seeds)]
        body = []
        _cross_check_los(body)
        for no, data in enumerate(datas, 1):
            body += suite_paper.family_markdown(data, no)
        body += suite_paper.targets_markdown(datas)
        _write(out / 'tables.md', 'Tables 1 and 2: paper-size random maps', header, body)
        (out / 'tables_runs.json').write_text(
            json.dumps([suite_paper.as_json(d) for d in datas], indent=0) + '\n')
        try:
            from benchmarks import figures
            for data in datas:
                print('wrote', figures.path_and_convergence(
                    suite_paper.representative(data), data['family'], out), flush=True)
        except ImportError as exc:
            print(f'figures skipped: {exc}', flush=True)
        timings.append(('tables', time.perf_counter() - t0))

    if 'shortcut' in sections:
        t0 = time.perf_counter()
        from benchmarks import shortcut as bshortcut
        _write(out / 'shortcut.md',
               'Greedy against optimal shortcutting, raw against smoothed deposit', header,
               bshortcut.shortcut_markdown(3 if quick else None))
        timings.append(('shortcut', time.perf_counter() - t0))

    if 'sweep' in sections:
        t0 = time.perf_counter()
        data = bsweep.run_sweep(quick)
        _write(out / 'sweep.md', 'Sweep: heuristic weights, epsilon, gamma, stagnation',
               header, bsweep.sweep_markdown(data))
        timings.append(('sweep', time.perf_counter() - t0))

    movingai = ros = None
    if 'movingai' in sections or 'peers' in sections:
        t0 = time.perf_counter()
        movingai = suite_real.run_movingai(quick, seeds)
        if 'movingai' in sections:
            _write(out / 'movingai.md', 'Moving AI scenarios', header,
                   suite_real.movingai_markdown(movingai, seeds)
                   + suite_real.skipped_markdown())
        timings.append(('movingai', time.perf_counter() - t0))

    if 'ros' in sections or 'peers' in sections:
        t0 = time.perf_counter()
        ros_cases = suite_real.ros_cases(quick)
        if 'ros' in sections:
            ros = suite_real.run_ros(ros_cases, seeds)
            _write(out / 'ros_maps.md', 'ROS maps', header,
                   suite_real.ros_markdown(ros, ros_cases, seeds)
                   + suite_real.skipped_markdown())
        timings.append(('ros', time.perf_counter() - t0))

    if 'peers' in sections:
        t0 = time.perf_counter()
        groups = {}
        for family in ('20x20', '30x30'):
            groups[f'{family} random'] = [
                (pm.blocked, pm.start, pm.goal,
                 optimal.octile_length(pm.blocked, pm.start, pm.goal))
                for pm in paper_maps(family, 3 if quick else 10)]
        for m in movingai:
            groups[f'Moving AI {m["name"]}'] = [
                (m['grid'].blocked, c['start'], c['goal'], c['scenario'].optimal_length)
                for c in m['cases']]
        for case in ros_cases:
            groups[f'{case["name"]} (inflated)'] = [
                (case['grid'].blocked, s, g, optimal.octile_length(case['grid'].blocked, s, g))
                for _, s, g in case['pairs']]
        data = suite_real.run_peers(groups, 1 if quick else 3)
        _write(out / 'peers.md', 'Peers', header,
               suite_real.peers_markdown(data, 1 if quick else 3))
        timings.append(('peers', time.perf_counter() - t0))

    if 'scale' in sections:
        t0 = time.perf_counter()
        repeats = 1 if quick else 3
        data = bscale.run_scale(quick, repeats)
        _write(out / 'scale.md', 'Scale', header, bscale.scale_markdown(data, repeats))
        (out / 'scale.json').write_text(json.dumps(data, indent=1) + '\n')
        try:
            from benchmarks import figures
            print('wrote', figures.scale_curve(data, out), flush=True)
        except ImportError as exc:
            print(f'figures skipped: {exc}', flush=True)
        timings.append(('scale', time.perf_counter() - t0))

    # The compiled engine's targets (issues 9, 12, 10): one module each.
    for name, title in (('engine', 'The full-resolution engine'),
                        ('replan', 'Replanning to the same goal'),
                        ('costaware', 'Cost-aware planning')):
        if name not in sections:
            continue
        t0 = time.perf_counter()
        module = __import__(f'benchmarks.{name}', fromlist=['_'])
        run = getattr(module, f'{name}_markdown')
        body, data = run(quick, out) if name == 'costaware' else run(quick)
        _write(out / f'{name}.md', title, header, body)
        (out / f'{name}.json').write_text(json.dumps(data, indent=1, default=str) + '\n')
        timings.append((name, time.perf_counter() - t0))

    total = time.perf_counter() - t_start
    lines = [f'- {name}: {seconds:.1f} s' for name, seconds in timings]
    lines.append(f'- total: {total:.1f} s')
    if suite_real.SKIPPED:
        lines += [f'- skipped (map not found): {note}' for note in suite_real.SKIPPED]
        lines.append(f'- to run them: {suite_real.MAPS_HELP}')
    _write(out / 'runtime.md', 'Runtime of this benchmark run', header, lines)
    print('\n'.join(lines), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
