"""
Hardening against a hostile client (issue 20): each numbered finding, tested through the node.

The ROS tests start the node in a subprocess on their own ROS domain and talk
to it only through its interfaces (they run against older versions too):

1. a map parameter the node cannot apply to its map never leads to plans on
   the old grid: the plans report the grid they ran on, or are refused with
   ``map_settings_not_applied``;
2. a budget lowered during a long plan returns the best path found so far;
4. traditional ACO that finds no path says so with ``no_ant_arrived``;
5. SIGINT/SIGTERM during start-up end the node with 0, at once, quietly.
"""

from __future__ import annotations

import json
from pathlib import Path
import time

import numpy as np
import pytest

from aaco_planner import cli

RES = 0.05


def _serpentine_rows(size: int = 41) -> list[str]:
    """Return a Moving AI maze of rows joined by one gap at alternate ends."""
    rows = []
    for row in range(size):
        if row % 2 == 1:
            gap = size - 2 if (row // 2) % 2 == 0 else 1
            rows.append(''.join('.' if col == gap else '@' for col in range(size)))
        else:
            rows.append('.' * size)
    return rows


# ---------------------------------------------------------------------------
# Finding 4: a colony that finds no path on a connected map has its own code


def test_traditional_aco_without_an_arriving_ant_is_not_no_path(tmp_path, capsys):
    rows = _serpentine_rows()
    path = tmp_path / 'maze.map'
    path.write_text(f'type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n'
                    + '\n'.join(rows) + '\n')
    args = [str(path), '--start', '0', '0', '--goal', '40', '40', '--robot-radius', '0',
            '--seed', '1', '--json']
    # The maze is connected: the guided planner finds the way ...
    assert cli.main(args) == 0
    capsys.readouterr()
    # ... while 4 ants of traditional ACO get lost in it.
    code = cli.main(args + ['--algorithm', 'aco', '--set', 'ant_count=2',
                            '--set', 'max_iterations=2', '--set', 'stagnation_limit=1'])
    out = json.loads(capsys.readouterr().out)
    assert out['code'] == 'no_ant_arrived', out
    assert 'no ant reached the goal' in out['reason']
    assert code == cli.EXIT_NO_PATH == 3


def test_no_ant_arrived_is_a_listed_code():
    from aaco_planner.core.errors import NoAntArrivedError
    from aaco_planner.core.errors import NoPathError

    assert NoAntArrivedError.code == 'no_ant_arrived'
    assert issubclass(NoAntArrivedError, NoPathError)  # aaco_plan's exit code 3
    pytest.importorskip('rclpy')
    from aaco_planner.ros.interface import CODES

    assert 'no_ant_arrived' in CODES and 'no_path' in CODES
    docs = (Path(__file__).resolve().parents[1] / 'docs' / 'ros.md').read_text()
    assert '| `no_ant_arrived` |' in docs


# ---------------------------------------------------------------------------
# Finding 1: the grid a plan reports is the grid it ran on


def _block_map() -> np.ndarray:
    """Return a 20 x 20 m map at 5 cm with a 10 x 5 m block in the middle (0 free, 100 wall)."""
    values = np.zeros((400, 400), np.int8)
    values[150:250, 100:300] = 100
    return values


def _estimate_mb(values: np.ndarray, radius_m: float) -> float:
    from aaco_planner.core.budget import estimate_plan_memory_mb
    from aaco_planner.core.grid import GridMap
    from aaco_planner.core.inflation import inflate

    grid = inflate(GridMap(values >= 65, RES), radius_m)
    return estimate_plan_memory_mb(grid.height, grid.width, int((~grid.blocked).sum()))


def _clearance_m(path, values: np.ndarray) -> float:
    """Return the least distance of the Path's poses from an obstacle cell's centre [m]."""
    from reliability_ros import path_xy

    rows, cols = np.nonzero(values >= 65)
    centres = np.column_stack([(cols + 0.5) * RES, (rows + 0.5) * RES])
    points = path_xy(path)
    return float(min(np.min(np.hypot(*(centres - p).T)) for p in points))


def _set(ros, name: str, value) -> bool:
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    params = AsyncParameterClient(ros.node, 'aaco_planner')
    assert params.wait_for_services(10.0)
    future = params.set_parameters([Parameter(name, value=value)])
    deadline = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert future.done(), f'setting {name} got no answer'
    return future.result().results[0].successful


@pytest.mark.ros
def test_a_radius_the_node_cannot_apply_is_never_planned_on_the_old_grid(tmp_path):
    pytest.importorskip('rclpy')
    from reliability_ros import occupancy_msg
    from reliability_ros import pose
    from reliability_ros import Session

    values = _block_map()
    old_mb, raw_mb = _estimate_mb(values, 0.3), _estimate_mb(values, 0.0)
    new_mb = _estimate_mb(values, 0.5)
    assert new_mb < old_mb < raw_mb
    # The case: the plans on the 0.3 m grid fit the budget, the map before inflation
    # does not; the 0.5 m grid fits it best of all.
    budget_mb = (old_mb + raw_mb) / 2.0
    start, goal = pose(2.0, 10.0), pose(18.0, 10.0)  # around the block: the path hugs a corner
    with Session(tmp_path / 'planner.log', {'algorithm': 'astar', 'robot_radius': 0.3}) as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(values, RES))
        assert _set(ros, 'max_planning_memory_mb', budget_mb)
        path, diag = ros.make_plan(start, goal)
        assert diag['status'] == 'success' and 0.25 < _clearance_m(path, values) < 0.4

        # Raised radius: the plans run on the 0.5 m grid and say so, or are refused.
        assert _set(ros, 'robot_radius', 0.5)
        path, diag = ros.make_plan(start, goal)
        if diag['status'] in ('success', 'timeout'):
            assert _clearance_m(path, values) >= 0.45, \
                f'a success on a grid that is not the reported 0.5 m one:\n{sess.node.log()}'
            assert diag.get('grid_robot_radius') == '0.5', diag
        else:
            assert not path.poses and diag['status'] == 'map_settings_not_applied', diag

        # Lowered radius over the budget: more free cells than it allows: refused, by name,
        # never answered on the 0.5 m grid.
        assert _set(ros, 'max_planning_memory_mb', (new_mb + old_mb) / 2.0)
        assert _set(ros, 'robot_radius', 0.0)
        path, diag = ros.make_plan(start, goal)
        assert not path.poses, 'planned on a grid other than robot_radius = 0'
        assert diag['status'] == 'map_settings_not_applied', diag
        assert 'robot_radius = 0.0' in diag['reason'] and 'max_planning_memory_mb' in \
            diag['reason'], diag['reason']
        # Back to a radius that fits: planned again, on that grid.
        assert _set(ros, 'robot_radius', 0.5)
        path, diag = ros.make_plan(start, goal)
        assert diag['status'] == 'success' and diag.get('grid_robot_radius') == '0.5', diag
        assert _clearance_m(path, values) >= 0.45


# ---------------------------------------------------------------------------
# Finding 2: a budget lowered during a plan returns the best path so far

#: A colony that never stops by itself: only max_planning_time ends it.
SLOW = {'max_iterations': 10000, 'stagnation_limit': 0, 'ant_count': 200, 'seed': 1}


@pytest.mark.ros
@pytest.mark.parametrize('lowered_at_s', [1.0, 2.0])
def test_a_budget_lowered_below_the_time_spent_returns_the_best_path_so_far(
        tmp_path, lowered_at_s):
    pytest.importorskip('rclpy')
    from reliability_ros import occupancy_msg
    from reliability_ros import pose
    from reliability_ros import Session

    with Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': 0.0}) as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), 0.1))
        before = ros.count('diagnostics')
        future = ros.make_plan_async(pose(0.55, 5.05), pose(9.55, 5.05))
        time.sleep(lowered_at_s)
        assert not future.done()  # no budget: 10000 iterations of 200 ants take minutes
        # 0.5 s ran out long ago: the colony stops at its next look with the guide or better.
        assert _set(ros, 'max_planning_time', 0.5)
        path = ros.wait_future(future, 20.0).plan
        assert ros.wait_until(lambda: ros.count('diagnostics') > before, 5.0)
        with ros.lock:
            diag = ros.diagnostics[before]
        assert len(path.poses) > 0, f'an empty answer: {diag}'
        assert diag['status'] == 'timeout' and 'did not stop' not in diag['reason'], diag


def test_the_watchdog_grace_counts_from_the_moment_the_budget_was_lowered():
    pytest.importorskip('aaco_planner.server.scheduler')
    from aaco_planner.server.scheduler import MAKE_PLAN
    from aaco_planner.server.scheduler import Request
    from aaco_planner.server.scheduler import Scheduler

    now, budget = [100.0], [0.0]
    failures = []

    def fail(request, code, reason, since):
        failures.append(code)
        return type('Outcome', (), {'code': code})()

    scheduler = Scheduler(lambda r, s: None, lambda r, o: None, fail, workers=1, max_queued=1,
                          budget_s=lambda: budget[0], grace_s=0.3, clock=lambda: now[0])
    request = Request(MAKE_PLAN)
    request.started = 100.0
    for _ in range(15):  # 1.5 s of looks without a budget
        now[0] += 0.1
        scheduler.check_overrun(request)
    budget[0] = 0.5  # ran out 1 s ago
    now[0] += 0.05
    scheduler.check_overrun(request)
    now[0] += 0.2
    scheduler.check_overrun(request)
    assert failures == [] and not request.done.is_set()  # the plan has its grace
    now[0] += 0.1
    scheduler.check_overrun(request)
    assert failures == ['timeout'] and request.done.is_set()


# ---------------------------------------------------------------------------
# Finding 5: SIGINT and SIGTERM at any moment of the start-up


def _catches_sigterm(pid: int) -> bool:
    """Tell whether process ``pid`` has a handler for SIGTERM (``SigCgt`` of /proc)."""
    import signal

    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as handle:
            for line in handle:
                if line.startswith('SigCgt:'):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


def _signal_during_start_up(tmp_path, sig, at_s: float, cold: bool) -> tuple[int, float, str]:
    """
    Start the node, signal it ``at_s`` after the start; return (exit code, exit delay, log).

    ``at_s`` None: as soon as the program has its handler (the interpreter's own start-up,
    before the package's first line runs, is not the program's).
    """
    import os
    import subprocess

    pytest.importorskip('rclpy')
    from reliability_ros import planner_command
    from reliability_ros import ros_env

    from aaco_planner.ros.domains import fresh_domain_id
    from aaco_planner.ros.domains import release_domain_id

    domain_id = fresh_domain_id(lease=True)
    env = ros_env(domain_id)
    if cold:
        env['NUMBA_CACHE_DIR'] = str(tmp_path / 'numba-cache')  # nothing compiled yet
    log_path = tmp_path / 'planner.log'
    try:
        with open(log_path, 'wb') as log:
            proc = subprocess.Popen(planner_command(), stdout=log, stderr=subprocess.STDOUT,
                                    env=env, start_new_session=True)
            started = time.monotonic()
            if at_s is None:
                while not _catches_sigterm(proc.pid) and proc.poll() is None \
                        and time.monotonic() - started < 10.0:
                    time.sleep(0.002)
                assert _catches_sigterm(proc.pid), 'the program never took SIGTERM'
            else:
                time.sleep(max(0.0, started + at_s - time.monotonic()))
            assert proc.poll() is None, 'the node ended before the signal'
            proc.send_signal(sig)
            signalled = time.monotonic()
            try:
                code = proc.wait(timeout=20.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)
                proc.wait()
                code = None
            delay_s = time.monotonic() - signalled
    finally:
        release_domain_id(domain_id)
    return code, delay_s, log_path.read_text(errors='replace')


def _assert_quiet_exit(code, delay_s, log, limit_s: float = 1.5) -> None:
    assert code == 0, f'exit code {code}:\n{log}'
    assert delay_s < limit_s, f'{delay_s:.2f} s after the signal:\n{log}'
    assert 'Traceback' not in log and 'KeyboardInterrupt' not in log, log
    assert 'ready' not in log, f'logged as ready after the signal:\n{log}'


@pytest.mark.ros
@pytest.mark.parametrize('sig_name', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('at_s', [None, 0.5])
def test_a_signal_early_in_the_start_up_ends_the_node_at_once(tmp_path, sig_name, at_s):
    import signal

    _assert_quiet_exit(*_signal_during_start_up(tmp_path, getattr(signal, sig_name), at_s,
                                                cold=True))


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('sig_name', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('at_s', [None, 1.0, 2.0, 5.0])
def test_a_signal_during_the_kernels_compile_ends_the_node_at_once(tmp_path, sig_name, at_s):
    import signal

    _assert_quiet_exit(*_signal_during_start_up(tmp_path, getattr(signal, sig_name), at_s,
                                                cold=True))


# ---------------------------------------------------------------------------
# Also seen: readable numbers in reasons, namespaced diagnostics


def test_a_goal_at_1e300_is_named_in_a_few_digits():
    from aaco_planner.core.config import PlannerConfig
    from aaco_planner.core.errors import GoalOutsideMapError
    from aaco_planner.core.grid import GridMap
    from aaco_planner.core.request import plan_request
    from aaco_planner.core.request import prepare_map

    prepared = prepare_map(GridMap(np.zeros((10, 10), bool), 0.1), robot_radius_m=0.0)
    with pytest.raises(GoalOutsideMapError) as info:
        plan_request(prepared, (0.55, 0.55), (1e300, -2.5), PlannerConfig())
    assert str(info.value) == ('goal (1e+300, -2.500) m is outside the map '
                               '(x 0.000..1.000 m, y 0.000..1.000 m)')


@pytest.mark.ros
def test_diagnostics_names_carry_the_namespace(tmp_path):
    pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticArray
    from reliability_ros import PlannerProcess
    from reliability_ros import RosSide

    from aaco_planner.ros.domains import fresh_domain_id
    from aaco_planner.ros.domains import release_domain_id

    domain_id = fresh_domain_id(lease=True)
    node = PlannerProcess(tmp_path / 'planner.log', domain_id, {'algorithm': 'astar'},
                          ['-r', '__ns:=/robot1'])
    ros = RosSide(domain_id)
    names = set()
    ros.node.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda msg: names.update(s.name for s in msg.status), 10)
    try:
        node.wait_ready()
        assert ros.wait_until(lambda: names, 10.0), 'no /diagnostics from the node'
        assert names == {'robot1/aaco_planner: planner'}, names
    finally:
        node.stop()
        ros.close()
        release_domain_id(domain_id)


# ---------------------------------------------------------------------------
# Finding 3: a burst of stock (default-QoS, depth 10) clients loses no answer

_BURST_CLIENT = r'''
import sys, time, json
import rclpy
from nav_msgs.srv import GetPlan
pairs, go, out = json.loads(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rclpy.init()
node = rclpy.create_node('burst_client_' + out.rsplit('-', 1)[-1].split('.')[0])
client = node.create_client(GetPlan, 'make_plan')  # rclpy's default QoS: depth 10
assert client.wait_for_service(timeout_sec=60.0)
while time.time() < go:
    time.sleep(0.005)
futures = []
for (sx, sy), (gx, gy) in pairs:
    request = GetPlan.Request()
    for msg, (x, y) in ((request.start, (sx, sy)), (request.goal, (gx, gy))):
        msg.header.frame_id = 'map'
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        msg.pose.orientation.w = 1.0
    futures.append(client.call_async(request))
deadline = time.monotonic() + 120.0
while not all(f.done() for f in futures) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
open(out, 'w').write(json.dumps([f.done() for f in futures]))
'''


@pytest.mark.ros
@pytest.mark.slow
def test_a_burst_of_default_qos_clients_loses_no_answer(tmp_path):
    import json
    import subprocess
    import sys

    pytest.importorskip('rclpy')
    from reliability_ros import ros_env
    from reliability_ros import Session
    from test_load import _pairs
    from test_load import _warehouse

    msg, grid = _warehouse()
    script = tmp_path / 'client.py'
    script.write_text(_BURST_CLIENT)
    clients, calls = 20, 10
    with Session(tmp_path / 'planner.log') as sess:
        sess.ros.publish_and_wait_inflated(msg, timeout_s=60.0)
        go = time.time() + 15.0  # every client up and matched first
        procs, outs = [], []
        for index in range(clients):
            out = tmp_path / f'answers-{index}.json'
            pairs = _pairs(grid, calls, seed=index, min_fraction=0.3)
            procs.append(subprocess.Popen(
                [sys.executable, str(script), json.dumps(pairs), str(go), str(out)],
                env=ros_env(sess.domain_id), stdout=subprocess.DEVNULL,
                stderr=subprocess.STDOUT))
            outs.append(out)
        for proc in procs:
            proc.wait(timeout=240.0)
        answered = [json.loads(out.read_text()) if out.exists() else [False] * calls
                    for out in outs]
    lost = sum(not done for client in answered for done in client)
    assert lost == 0, f'{lost} of {clients * calls} answers never arrived: {answered}'


@pytest.mark.ros
def test_a_huge_map_is_refused_before_it_is_converted(tmp_path):
    # Also seen: an all-free 8000 x 8000 map (estimate 6,470 MiB) took the node from 208 MB
    # to a peak of 1,660 MB before being refused; the message alone is 61 MiB.
    pytest.importorskip('rclpy')
    from reliability_ros import occupancy_msg
    from reliability_ros import Session
    from reliability_ros import vm_kib

    with Session(tmp_path / 'planner.log') as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((50, 50), np.int8), 0.1))
        peak_before_mb = vm_kib(sess.node.pid, 'VmHWM') / 1024
        mark = sess.log_mark()
        ros.publish_map(occupancy_msg(np.zeros((8000, 8000), np.int8), 0.05))
        assert sess.node.wait_for_log('refused map', 120.0, after=mark), sess.node.log()[mark:]
        grown_mb = vm_kib(sess.node.pid, 'VmHWM') / 1024 - peak_before_mb
        assert grown_mb < 500.0, f'the peak grew by {grown_mb:.0f} MB before the refusal'


@pytest.mark.ros
def test_a_second_node_with_the_same_name_is_warned_about(tmp_path):
    pytest.importorskip('rclpy')
    from reliability_ros import PlannerProcess
    from reliability_ros import Session

    with Session(tmp_path / 'first.log', {'algorithm': 'astar'}) as sess:
        second = PlannerProcess(tmp_path / 'second.log', sess.domain_id, {'algorithm': 'astar'})
        try:
            second.wait_ready(60.0)
            assert sess.node.wait_for_log('2 nodes named /aaco_planner are running', 10.0), \
                sess.node.log()
        finally:
            second.stop()
