"""
Fleet load test (issue 6, item 6): 8 client processes x 100 ``make_plan`` requests.

The planner node runs on the bundled Nav2 warehouse map (1006 x 1674 cells at
0.03 m) with a fast profile (``downsample_factor`` 5, a 1 s budget), while
``map_publisher --period 1`` republishes the map every second.  Every request
must be answered, the answers that carry a path must be clear on the inflated
map, and the node's resident memory must grow by less than 10 % between the
warm-up (the first 10 % of the requests) and the end.  Latency percentiles
are printed and, with ``AACO_LOAD_REPORT=path.json``, written as JSON.

Marked ``load`` and ``slow`` (outside the default run)::

    pytest -m load test/test_load.py -s

``AACO_LOAD_CLIENTS`` and ``AACO_LOAD_REQUESTS`` shrink it for a quick try.
This file is also the client program: ``python test_load.py --client ...``.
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
PARAMETERS = {'downsample_factor': 5, 'max_planning_time': 1.0, 'seed': 1}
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
                records.append({'latency_s': latency, 'answered': True, 'poses': poses})
            else:
                client.remove_pending_request(future)
                records.append({'latency_s': latency, 'answered': False, 'poses': []})
    finally:
        Path(options.out).write_text(json.dumps(records))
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
    from aaco_planner.core.maps import bundled_map_path
    from aaco_planner.core.maps import load_map_server_yaml
    from aaco_planner.ros.conversions import grid_from_occupancy_grid
    from aaco_planner.ros.map_publisher import occupancy_grid_from_map

    loaded = load_map_server_yaml(bundled_map_path('warehouse'))
    msg = occupancy_grid_from_map(loaded, 'map')
    return msg, inflate(grid_from_occupancy_grid(msg), 0.3)


def _pairs(grid, count: int, seed: int):
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    cells = free[rng.integers(len(free), size=(count, 2))]
    return [[list(grid.cell_to_world(*a)), list(grid.cell_to_world(*b))] for a, b in cells]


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


def test_fleet_load(tmp_path):
    msg, grid = _warehouse()
    domain = fresh_domain_id()
    env = ros_env(domain)
    node = PlannerProcess(tmp_path / 'planner.log', domain, PARAMETERS)
    ros = RosSide(domain)
    publisher_log = open(tmp_path / 'map_publisher.log', 'wb')
    publisher = subprocess.Popen(
        [str(Path(sys.executable).parent / 'map_publisher'), '--period', '1.0'],
        stdout=publisher_log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    clients = []
    samples = []  # (time, plans answered so far, VmRSS KiB)
    stop = threading.Event()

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
        for index in range(CLIENTS):
            pairs_file = tmp_path / f'pairs{index}.json'
            pairs_file.write_text(json.dumps(_pairs(grid, REQUESTS, 100 + index)))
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
    planned = node.log().count('make_plan: ')
    records = [r for i in range(CLIENTS)
               for r in json.loads((tmp_path / f'out{i}.json').read_text())]
    assert len(records) == CLIENTS * REQUESTS
    assert all(r['answered'] for r in records)
    # Every answer came from this node (a foreign server in the domain would answer too).
    assert planned == len(records), (planned, len(records))
    with_path = [r for r in records if r['poses']]
    assert len(with_path) >= 0.9 * len(records)  # the rest: pairs in closed-off rooms
    assert all(_clear(r['poses'], grid) for r in with_path)
    latencies = np.array([r['latency_s'] for r in records])
    # RSS moves with each plan's temporary arrays: compare medians of two windows, the
    # warm-up one (10 % .. 20 % of the requests answered) and the last 10 %.
    total = len(records)
    warm_window = [rss for _, count, rss in samples if 0.1 * total <= count < 0.2 * total]
    end_window = [rss for _, count, rss in samples if count >= 0.9 * total] + [final_rss]
    warm, end = float(np.median(warm_window)), float(np.median(end_window))
    growth = (end - warm) / warm
    report = {
        'clients': CLIENTS, 'requests_per_client': REQUESTS, 'answered': len(records),
        'with_path': len(with_path), 'wall_s': round(wall_s, 1),
        'throughput_per_s': round(len(records) / wall_s, 2),
        'latency_s': {name: round(float(np.percentile(latencies, q)), 3) for name, q in
                      (('p50', 50), ('p90', 90), ('p99', 99), ('max', 100))},
        'rss_warm_median_mib': round(warm / 1024, 1), 'rss_end_median_mib': round(end / 1024, 1),
        'rss_final_mib': round(final_rss / 1024, 1),
        'rss_peak_mib': round(max(s[2] for s in samples) / 1024, 1),
        'rss_growth_percent': round(100 * growth, 2), 'maps_received': inflated_count,
        'parameters': PARAMETERS, 'machine': f'{platform.machine()}, {os.cpu_count()} cores',
        'python': platform.python_version(), 'numpy': np.__version__,
    }
    print('\nload:', json.dumps(report))
    if os.environ.get('AACO_LOAD_REPORT'):
        series = [[round(t - started, 1), count, round(rss / 1024, 1)]
                  for t, count, rss in samples]
        Path(os.environ['AACO_LOAD_REPORT']).write_text(
            json.dumps({**report, 'rss_samples_s_plans_mib': series}, indent=1))
    assert inflated_count >= wall_s * 0.5  # the map really was republished every second
    assert growth < 0.10, report
