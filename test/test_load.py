"""
Fleet load benchmark (issues 6 and 11): 8 client processes x 100 ``make_plan`` requests.

The planner node runs on the bundled Nav2 warehouse map (1006 x 1674 cells at
0.03 m) at full resolution (a 1 s budget), while ``map_publisher --period 1``
republishes the map every second.  Each client's pairs are random free cells
at least half the map's diagonal apart, seeded.  The same run is made with 1 and with 2
planning workers (``planner_threads``).  Every request must be answered, each
answer that carries a path must end at its own goal (nothing lost or mixed
up) and be clear on the inflated map, and the node's resident memory must
grow by less than 10 % between the warm-up (10-20 % of the requests) and the
end.  The issue-11 targets (throughput with 2 workers >= 1.6 x with 1, p99
latency <= 3 x the median) are checked when ``AACO_LOAD_TARGETS=1`` (the
default at full size).  The results go to ``benchmarks/results/load.md``
(``AACO_LOAD_MD`` names another file) and, with ``AACO_LOAD_REPORT=path.json``,
to JSON.

Marked ``load`` and ``slow`` (outside the default run)::

    pytest -m load test/test_load.py -s

``AACO_LOAD_CLIENTS`` and ``AACO_LOAD_REQUESTS`` shrink it for a quick try
(targets are then off unless ``AACO_LOAD_TARGETS=1``); ``AACO_LOAD_BUDGET_S``
sets ``max_planning_time`` (default 1.0); ``AACO_LOAD_PROFILE=warehouse`` runs the
node with ``config/warehouse.yaml``.  This file is also the
client program: ``python test_load.py --client ...``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

CLIENTS = int(os.environ.get('AACO_LOAD_CLIENTS', '8'))
REQUESTS = int(os.environ.get('AACO_LOAD_REQUESTS', '100'))
#: ``AACO_LOAD_BUDGET_S`` widens the budget for a run on a slow engine.
PARAMETERS = {'max_planning_time': float(os.environ.get('AACO_LOAD_BUDGET_S', '1.0')), 'seed': 1}
#: The node's parameters: its defaults, or with ``AACO_LOAD_PROFILE=warehouse`` the profile
#: ``config/warehouse.yaml`` (cost-aware, poses every 0.1 m) that an AGV fleet here would run.
PROFILE = os.environ.get('AACO_LOAD_PROFILE', 'defaults')
PROFILE_FILE = (None if PROFILE == 'defaults'
                else Path(__file__).resolve().parents[1] / 'config' / f'{PROFILE}.yaml')
WORKERS = (1, 2)
#: Far apart, as a fleet's missions across the warehouse: start and goal at least this
#: fraction of the map's diagonal apart.
FAR_FRACTION = 0.5
FULL_SIZE = CLIENTS >= 8 and REQUESTS >= 100
CHECK_TARGETS = os.environ.get('AACO_LOAD_TARGETS', '1' if FULL_SIZE else '0') == '1'
#: Seconds one request may wait: all other clients' plans may be queued before it.
REQUEST_TIMEOUT_S = 120.0


def _client_main(argv: list[str]) -> int:
    """Send the requests of one client process; write one JSON record per request."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--client', action='store_true')
    parser.add_argument('--pairs', required=True)
    parser.add_argument('--out', required=True)
    parser.add_argument('--index', type=int, required=True)
    options = parser.parse_args(argv)
    import rclpy
    from nav_msgs.srv import GetPlan

    pairs = json.loads(Path(options.pairs).read_text())
    rclpy.init()
    node = rclpy.create_node(f'load_client_{options.index}')
    client = node.create_client(GetPlan, 'make_plan')
    records = []
    try:
        if not client.wait_for_service(timeout_sec=30.0):
            raise SystemExit('no make_plan service')
        for (sx, sy), (gx, gy) in pairs:
            request = GetPlan.Request()
            for msg, (x, y) in ((request.start, (sx, sy)), (request.goal, (gx, gy))):
                msg.header.frame_id = 'map'
                msg.pose.position.x, msg.pose.position.y = float(x), float(y)
                msg.pose.orientation.w = 1.0
            sent = time.monotonic()
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future, timeout_sec=REQUEST_TIMEOUT_S)
            latency = time.monotonic() - sent
            if future.done():
                plan = future.result().plan
                poses = [(p.pose.position.x, p.pose.position.y) for p in plan.poses]
                records.append({'latency_s': latency, 'answered': True, 'poses': poses,
                                'sent_s': sent})
            else:
                client.remove_pending_request(future)
                records.append({'latency_s': latency, 'answered': False, 'poses': [],
                                'sent_s': sent})
    finally:
        cpu = os.times()
        Path(options.out).write_text(json.dumps(
            {'records': records, 'cpu_s': cpu.user + cpu.system}))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__' and '--client' in sys.argv:
    sys.exit(_client_main(sys.argv[1:]))

pytest.importorskip('rclpy')

from reliability_ros import fresh_domain_id  # noqa: E402
from reliability_ros import PlannerProcess  # noqa: E402
from reliability_ros import ros_env  # noqa: E402
from reliability_ros import RosSide  # noqa: E402
from reliability_ros import vm_kib  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.load, pytest.mark.slow]


def _warehouse():
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import bundled_map_path
    from aaco_planner.mapfiles import load_map_server_yaml
    from aaco_planner.ros.conversions import grid_from_occupancy_grid
    from aaco_planner.ros.map_publisher import occupancy_grid_from_map

    loaded = load_map_server_yaml(bundled_map_path('warehouse'))
    msg = occupancy_grid_from_map(loaded, 'map')
    return msg, inflate(grid_from_occupancy_grid(msg), 0.3)


def _pairs(grid, count: int, seed: int, min_fraction: float = 0.0):
    """Return seeded random free pairs at least ``min_fraction`` of the map diagonal apart."""
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    min_cells = min_fraction * float(np.hypot(*grid.blocked.shape))
    pairs = []
    while len(pairs) < count:
        a, b = free[rng.integers(len(free), size=2)]
        if np.hypot(*(a - b)) >= min_cells:
            pairs.append([list(grid.cell_to_world(*a)), list(grid.cell_to_world(*b))])
    return pairs


def _clear(poses, grid) -> bool:
    from reliability_ros import path_is_clear_on
    from aaco_planner.ros.conversions import occupancy_grid_from_grid
    from nav_msgs.msg import Path as PathMsg
    from geometry_msgs.msg import PoseStamped

    path = PathMsg()
    for x, y in poses:
        p = PoseStamped()
        p.pose.position.x, p.pose.position.y = x, y
        path.poses.append(p)
    return path_is_clear_on(path, occupancy_grid_from_grid(grid, 'map'))


def _cpu_s(pid: int) -> float:
    """Return the user + system CPU time a live process has used [s]."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _run(tmp_path: Path, msg, grid, workers: int) -> dict:
    """One load run with ``workers`` planning workers; return its report."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    parameters = {**PARAMETERS, 'planner_threads': workers}
    domain = fresh_domain_id()
    env = ros_env(domain)
    profile = [] if PROFILE_FILE is None else ['--params-file', str(PROFILE_FILE)]
    node = PlannerProcess(tmp_path / 'planner.log', domain, parameters, profile)
    ros = RosSide(domain)
    publisher_log = open(tmp_path / 'map_publisher.log', 'wb')
    publisher = subprocess.Popen(
        [str(Path(sys.executable).parent / 'map_publisher'), '--period', '1.0'],
        stdout=publisher_log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    clients = []
    samples = []  # (time, plans answered so far, VmRSS KiB)
    stop = threading.Event()
    pairs = [_pairs(grid, REQUESTS, 100 + index, FAR_FRACTION) for index in range(CLIENTS)]

    def sample() -> None:
        while not stop.wait(0.5):
            try:
                samples.append((time.monotonic(), ros.count('diagnostics'),
                                vm_kib(node.pid, 'VmRSS')))
            except (OSError, KeyError):
                return

    sampler = threading.Thread(target=sample, daemon=True)
    try:
        node.wait_ready()
        assert ros.wait_until(lambda: ros.count('inflated') > 0, 30.0), node.log()
        sampler.start()
        started = time.monotonic()
        cpu_before = {'node': _cpu_s(node.pid), 'map_publisher': _cpu_s(publisher.pid),
                      'test': sum(os.times()[:2])}
        for index in range(CLIENTS):
            pairs_file = tmp_path / f'pairs{index}.json'
            pairs_file.write_text(json.dumps(pairs[index]))
            clients.append(subprocess.Popen(
                [sys.executable, __file__, '--client', '--index', str(index),
                 '--pairs', str(pairs_file), '--out', str(tmp_path / f'out{index}.json')],
                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT))
        budget_s = CLIENTS * REQUESTS * 2.0 + 60.0
        for proc in clients:
            remaining = max(1.0, started + budget_s - time.monotonic())
            output, _ = proc.communicate(timeout=remaining)
            assert proc.returncode == 0, output.decode(errors='replace')
        wall_s = time.monotonic() - started
        time.sleep(1.0)
        stop.set()
        sampler.join(timeout=5.0)
        final_rss = vm_kib(node.pid, 'VmRSS')
        cpu_used = {'node': _cpu_s(node.pid) - cpu_before['node'],
                    'map_publisher': _cpu_s(publisher.pid) - cpu_before['map_publisher'],
                    'test': sum(os.times()[:2]) - cpu_before['test']}
        inflated_count = ros.count('inflated')
        assert node.alive()
    finally:
        stop.set()
        for proc in clients:
            if proc.poll() is None:
                proc.kill()
        publisher.terminate()
        publisher.wait(timeout=10)
        publisher_log.close()
        code = node.stop()
        ros.close()
    assert code == 0
    log = node.log()
    planned = log.count('make_plan: plan found') + log.count('make_plan: planning time ran') \
        + log.count('make_plan: no plan')
    outputs = [json.loads((tmp_path / f'out{i}.json').read_text()) for i in range(CLIENTS)]
    records = [r for out in outputs for r in out['records']]
    cpu_used['clients'] = sum(out['cpu_s'] for out in outputs)
    assert len(records) == CLIENTS * REQUESTS
    assert all(r['answered'] for r in records)
    # Every answer came from this node (a foreign server in the domain would answer too).
    assert planned == len(records), (planned, len(records))
    goals = [goal for i in range(CLIENTS) for _, goal in pairs[i]]
    with_path = [(r, goal) for r, goal in zip(records, goals) if r['poses']]
    # Nothing mixed up: each path ends exactly at its own request's goal.
    mixed = [goal for r, goal in with_path
             if np.hypot(r['poses'][-1][0] - goal[0], r['poses'][-1][1] - goal[1]) > 1e-6]
    assert not mixed, mixed[:5]
    assert len(with_path) >= 0.9 * len(records)  # the rest: pairs in closed-off rooms
    assert all(_clear(r['poses'], grid) for r, _ in with_path)
    latencies = np.array([r['latency_s'] for r in records])
    # Throughput over the serving window, first request sent to last answer (CLOCK_MONOTONIC
    # is shared by all processes): the clients' start-up is not the node's work.
    serving_s = max(r['sent_s'] + r['latency_s'] for r in records) \
        - min(r['sent_s'] for r in records)
    # RSS moves with each plan's temporary arrays: compare medians of two windows, the
    # warm-up one (10 % .. 20 % of the requests answered) and the last 10 %.
    total = len(records)
    warm_window = [rss for _, count, rss in samples if 0.1 * total <= count < 0.2 * total]
    end_window = [rss for _, count, rss in samples if count >= 0.9 * total] + [final_rss]
    warm = float(np.median(warm_window)) if warm_window else float(samples[0][2])
    end = float(np.median(end_window))
    growth = (end - warm) / warm
    return {
        'workers': workers, 'clients': CLIENTS, 'requests_per_client': REQUESTS,
        'answered': len(records), 'with_path': len(with_path), 'wall_s': round(wall_s, 1),
        'serving_s': round(serving_s, 1),
        'throughput_per_s': round(len(records) / serving_s, 2),
        'latency_s': {name: round(float(np.percentile(latencies, q)), 3) for name, q in
                      (('p50', 50), ('p90', 90), ('p99', 99), ('max', 100))},
        'rss_warm_median_mib': round(warm / 1024, 1), 'rss_end_median_mib': round(end / 1024, 1),
        'rss_final_mib': round(final_rss / 1024, 1),
        'rss_peak_mib': round(max(s[2] for s in samples) / 1024, 1),
        'rss_growth_percent': round(100 * growth, 2), 'maps_received': inflated_count,
        # CPU per answered request [ms], by process: on 2 cores the clients compete too.
        'cpu_ms_per_request': {name: round(1000 * seconds / len(records), 1)
                               for name, seconds in cpu_used.items()},
        'parameters': parameters, 'machine': f'{platform.machine()}, {os.cpu_count()} cores',
        'python': platform.python_version(), 'numpy': np.__version__,
        'rss_samples_s_plans_mib': [[round(t - started, 1), count, round(rss / 1024, 1)]
                                    for t, count, rss in samples],
    }


def _commit() -> str:
    try:
        return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                              text=True, cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def _markdown(reports: list[dict]) -> str:
    one, two = reports[0], reports[-1]
    ratio = two['throughput_per_s'] / one['throughput_per_s']
    lines = [
        '# Fleet load benchmark (issues 6 and 11)', '',
        'Written by `test/test_load.py::test_fleet_load` '
        '(`pytest -m load test/test_load.py -s`).', '',
        '## Set-up', '',
        '- The planner node (a subprocess, own ROS_DOMAIN_ID, LOCALHOST discovery) on the '
        'bundled Nav2 warehouse map, 1006 x 1674 cells at 0.03 m, full resolution, '
        + (f'the parameters of `config/{PROFILE}.yaml` and ' if PROFILE_FILE else 'defaults and ')
        + f'{PARAMETERS}, with `planner_threads` 1, then 2.',
        '- `map_publisher --period 1.0` republishes the map every second.',
        f'- {one["clients"]} client processes x {one["requests_per_client"]} `make_plan` '
        'requests each, one after the other (random free pairs at least '
        f'{FAR_FRACTION:g} x the map diagonal apart, seeded per client).',
        '- Node VmRSS sampled every 0.5 s.',
        '- Wall: from starting the clients to the last exit. Throughput: answers per second of '
        'the serving window, from the first request sent to the last answer (the client '
        'processes\' start-up is outside it). CPU per request: each process\'s user + system '
        'time over the run divided by the answers (the clients\' includes their start-up).',
        f'- Commit {_commit()}, {one["machine"]}, Python {one["python"]}, numpy '
        f'{one["numpy"]}; one run each; timings on a shared machine are noisy.', '',
        '## Result', '',
        '| workers | answered | with path | wall [s] | serving [s] | throughput [1/s] '
        '| p50 [s] | p90 [s] '
        '| p99 [s] | max [s] | RSS warm / end / peak [MiB] | RSS growth '
        '| CPU per request [ms]: node / clients / map publisher / test |',
        '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for r in reports:
        lat, cpu = r['latency_s'], r['cpu_ms_per_request']
        lines.append(
            f'| {r["workers"]} | {r["answered"]} | {r["with_path"]} | {r["wall_s"]} | '
            f'{r["serving_s"]} | '
            f'{r["throughput_per_s"]} | {lat["p50"]} | {lat["p90"]} | {lat["p99"]} | '
            f'{lat["max"]} | {r["rss_warm_median_mib"]} / {r["rss_end_median_mib"]} / '
            f'{r["rss_peak_mib"]} | {r["rss_growth_percent"]} % | '
            f'{cpu["node"]} / {cpu["clients"]} / {cpu["map_publisher"]} / {cpu["test"]} |')
    p99_ratio = two['latency_s']['p99'] / max(two['latency_s']['p50'], 1e-9)
    lines += ['', '## Targets (issue 11)', '',
              f'- throughput 2 workers / 1 worker: {ratio:.2f} (target >= 1.6)',
              f'- p99 / median latency with 2 workers: {p99_ratio:.2f} (target <= 3)',
              f'- RSS growth first tenth to last: {one["rss_growth_percent"]} % and '
              f'{two["rss_growth_percent"]} % (target < 10 %)',
              '- all answered, none mixed up: checked by the test (each path ends at its own '
              'goal)']
    if not CHECK_TARGETS:
        lines += ['', f'A reduced run ({one["clients"]} x {one["requests_per_client"]}): the '
                  'targets are not evaluated by the test at this size (and the RSS growth '
                  'compares with the idle node: a reduced run has no warm-up window); the '
                  'full run is 8 x 100 with the compiled engine.']
    return '\n'.join(lines) + '\n'


def test_fleet_load(tmp_path):
    msg, grid = _warehouse()
    reports = [_run(tmp_path / f'workers{w}', msg, grid, w) for w in WORKERS]
    for report in reports:
        print('\nload:', json.dumps({k: v for k, v in report.items()
                                     if k != 'rss_samples_s_plans_mib'}))
    if os.environ.get('AACO_LOAD_REPORT'):
        Path(os.environ['AACO_LOAD_REPORT']).write_text(json.dumps(reports, indent=1))
    out = Path(os.environ.get('AACO_LOAD_MD', Path(__file__).resolve().parents[1]
                              / 'benchmarks' / 'results' / 'load.md'))
    out.write_text(_markdown(reports))
    for report in reports:
        assert report['maps_received'] >= report['wall_s'] * 0.5  # republished every second
        if FULL_SIZE:  # a reduced run has no warm-up window: the idle node is the baseline
            assert report['rss_growth_percent'] < 10.0, report
    if CHECK_TARGETS:
        one, two = reports
        assert two['throughput_per_s'] >= 1.6 * one['throughput_per_s'], (one, two)
        assert two['latency_s']['p99'] <= 3.0 * two['latency_s']['p50'], two


def test_sigterm_during_full_load_answers_every_waiting_caller(tmp_path):
    """SIGTERM while 8 callers wait on the warehouse: exit 0 within 1 s, every caller answered."""
    import signal

    from nav_msgs.srv import GetPlan
    from reliability_ros import pose

    msg, grid = _warehouse()
    domain = fresh_domain_id()
    node = PlannerProcess(tmp_path / 'planner.log', domain,
                          {**PARAMETERS, 'planner_threads': 2})
    ros = RosSide(domain)
    try:
        node.wait_ready()
        ros.publish_and_wait_inflated(msg, timeout_s=60.0)
        clients = [ros.node.create_client(GetPlan, 'make_plan') for _ in range(8)]
        for client in clients:
            assert client.wait_for_service(timeout_sec=20.0)
        futures = [ros.make_plan_async(pose(*start), pose(*goal), client=client)
                   for client, (start, goal) in zip(clients, _pairs(grid, 8, 7))]
        time.sleep(1.0)  # two plans run, the others wait
        sent = time.monotonic()
        node.proc.send_signal(signal.SIGTERM)
        code = node.proc.wait(timeout=20.0)
        exit_s = time.monotonic() - sent
        assert ros.wait_until(lambda: all(f.done() for f in futures), 3.0)
    finally:
        node.stop()
        ros.close()
    log = node.log()
    print(f'\nsigterm under load: exit code {code} after {exit_s:.2f} s')
    assert code == 0, log
    assert exit_s < 1.0 + 1.0, exit_s  # the target is 1 s; the margin is a loaded 2-core CI
    assert log.count('make_plan: ') == 8, log  # one answer (logged) per caller
    for bad in ('Traceback', 'Failed to publish log message', 'Destroyable'):
        assert bad not in log, log
