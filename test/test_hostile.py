"""
Hostile clients against the running node (issues 11 and 14): nothing lost, everything bounded.

Each test starts the node in a subprocess on its own ROS domain and attacks
it from the test process the way the issue's outside client did:

* many clients at once and a burst: every request is answered, each answer
  ends at its own goal or names its refusal (``busy`` beyond the queue);
* expensive settings, a budget changed while a plan runs, ``path_resolution``
  1e-6, an 8000 x 8000 map, a 1 x 100000 map: each refused with a reason or
  served within the time and memory budgets, never a ``MemoryError``;
* maps that must not be accepted (empty frame, absurd resolution or origin);
* request fields named as the request names them (``tolerance``);
* goal_pose floods: every goal answered or logged as superseded;
* parameter sets in either order, refusals logged once;
* SIGTERM under load answers every waiting caller; a double SIGINT exits 0.

The default tests assert what does not depend on the machine's speed (every
answer, its status and reason); the seconds and MiB within which are
``timing`` tests (``pytest -m timing``, generous bounds), and the full
16 x 20 clients sweep is ``slow``.  Two targets hold thanks to the compiled
engine: a second client served with the expensive settings, and the
1 x 100000 plan's peak within the memory budget (none is marked xfail).
"""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

from third_party_maps import missing_maps_reason, third_party_maps_dir

pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import Session  # noqa: E402
from reliability_ros import vm_kib  # noqa: E402

pytestmark = pytest.mark.ros

RES = 0.1
#: A colony that never stops by itself: only max_planning_time ends it.
SLOW = {'max_iterations': 10000, 'stagnation_limit': 0, 'ant_count': 200, 'seed': 1}
#: Seconds any answer may take on a loaded 2-core machine beyond what the test expects.
SLACK_S = 20.0


def _wait(future, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert future.done(), f'no answer within {timeout_s} s'
    return future.result()


def _turtlebot3():
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml
    from aaco_planner.ros.conversions import grid_from_occupancy_grid
    from aaco_planner.ros.map_publisher import occupancy_grid_from_map

    path = third_party_maps_dir() / 'ros' / 'turtlebot3'
    reason = missing_maps_reason('ros', 'turtlebot3')
    if reason:
        pytest.skip(reason)
    yaml = next(path.glob('*.yaml'))
    msg = occupancy_grid_from_map(load_map_server_yaml(yaml), 'map')
    return msg, inflate(grid_from_occupancy_grid(msg), 0.3)


def _largest_region(free_mask: np.ndarray) -> np.ndarray:
    """Return the (row, col) cells of the largest 4-connected free region (a plain BFS)."""
    import collections

    seen = np.zeros(free_mask.shape, dtype=bool)
    best: list = []
    height, width = free_mask.shape
    for r0, c0 in np.argwhere(free_mask):
        if seen[r0, c0]:
            continue
        region, todo = [], collections.deque([(int(r0), int(c0))])
        seen[r0, c0] = True
        while todo:
            r, c = todo.popleft()
            region.append((r, c))
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= rr < height and 0 <= cc < width and free_mask[rr, cc] \
                        and not seen[rr, cc]:
                    seen[rr, cc] = True
                    todo.append((rr, cc))
        if len(region) > len(best):
            best = region
    return np.array(best)


def _free_pairs(grid, count: int, seed: int):
    """Return far-apart free (start, goal) world pairs, all in the largest free region."""
    free = _largest_region(~grid.blocked)
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < count:
        a, b = free[rng.integers(len(free), size=2)]
        if np.hypot(*(a - b)) * grid.resolution_m > 1.5:
            pairs.append((grid.cell_to_world(*a), grid.cell_to_world(*b)))
    return pairs


def _many_clients(sess, pairs_per_client, timeout_s: float):
    """Send every client's requests at once (each client in its own thread, in turn)."""
    from nav_msgs.srv import GetPlan

    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy

    ros = sess.ros
    # Every reply reaches every client's reader (DDS filters service replies on the reader
    # side), and here all clients share this process's one spinning thread: 16 readers take
    # 16 x 320 replies.  A starved test process then overflows depth-10 readers, which a
    # fleet of robots, one client per process, does not do; so these readers are deeper.
    qos = QoSProfile(depth=400, reliability=ReliabilityPolicy.RELIABLE)
    clients = [ros.node.create_client(GetPlan, 'make_plan', qos_profile=qos)
               for _ in pairs_per_client]
    for client in clients:
        assert client.wait_for_service(timeout_sec=20.0)
    answers = [[None] * len(pairs) for pairs in pairs_per_client]
    lost = []

    def ask(index: int) -> None:
        for k, (start, goal) in enumerate(pairs_per_client[index]):
            future = ros.make_plan_async(pose(*start), pose(*goal), client=clients[index])
            try:
                answers[index][k] = ros.wait_future(future, timeout_s, client=clients[index])
            except TimeoutError:
                lost.append((index, k))

    threads = [threading.Thread(target=ask, args=(i,), daemon=True)
               for i in range(len(clients))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=timeout_s * 25 + 60.0)
    return answers, lost


def _ends_at(path, goal, tol_m: float) -> bool:
    xy = path_xy(path)
    return len(xy) > 0 and float(np.hypot(*(xy[-1] - np.asarray(goal)))) <= tol_m


@pytest.fixture(scope='module')
def shared_session(tmp_path_factory):
    """One node with the default parameters for the tests that need no node of their own."""
    with Session(tmp_path_factory.mktemp('hostile') / 'planner.log') as sess:
        yield sess


@pytest.mark.parametrize('clients, requests', [
    (4, 5), pytest.param(16, 20, marks=pytest.mark.slow)])
def test_many_clients_are_all_answered_at_their_own_goals(tmp_path, clients, requests):
    msg, grid = _turtlebot3()
    with Session(tmp_path / 'planner.log', {'algorithm': 'astar', 'seed': 1}) as sess:
        sess.ros.publish_and_wait_inflated(msg)
        pairs = [_free_pairs(grid, requests, 10 + i) for i in range(clients)]
        answers, lost = _many_clients(sess, pairs, SLACK_S + 40.0)
        assert not lost, lost
        for i, client_pairs in enumerate(pairs):
            for k, (_, goal) in enumerate(client_pairs):
                # The exact goal is the Path's last pose: each answer is its own request's.
                assert _ends_at(answers[i][k].plan, goal, 1e-6), (i, k)
        log = sess.node.log()
        assert log.count('make_plan: plan found') == clients * requests
        assert 'Traceback' not in log


def test_burst_beyond_the_queue_is_refused_at_once_with_busy(tmp_path):
    params = {**SLOW, 'max_planning_time': 2.0, 'max_queued_plans': 10, 'planner_threads': 2}
    with Session(tmp_path / 'planner.log', params) as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        from nav_msgs.srv import GetPlan
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy

        # As in _many_clients: all 50 readers here take every reply of the burst on this
        # process's one spinning thread; depth-10 readers overflow when it is starved.
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        clients = [ros.node.create_client(GetPlan, 'make_plan', qos_profile=qos)
                   for _ in range(50)]
        for client in clients:
            assert client.wait_for_service(timeout_sec=20.0)
        goals = [(9.55, 0.55 + 0.15 * k) for k in range(50)]
        sent = time.monotonic()
        futures = [ros.make_plan_async(pose(0.55, 5.05), pose(*g), client=c)
                   for g, c in zip(goals, clients)]
        done_at = [None] * 50
        deadline = sent + 6 * 2.0 + SLACK_S
        while time.monotonic() < deadline and not all(f.done() for f in futures):
            for k, future in enumerate(futures):
                if done_at[k] is None and future.done():
                    done_at[k] = time.monotonic() - sent
            time.sleep(0.005)
        assert all(f.done() for f in futures), 'a request of the burst was not answered'
        served = [k for k, f in enumerate(futures) if f.result().plan.poses]
        refused = [k for k, f in enumerate(futures) if not f.result().plan.poses]
        # 2 running + 10 queued are taken; the rest are refused (a few more may fit when a
        # plan ends during the burst).
        assert len(served) >= 12 and len(refused) >= 50 - 12 - 4, (len(served), len(refused))
        for k in served:
            assert _ends_at(futures[k].result().plan, goals[k], 1e-6)
        # Refused at once: before the first plan taken (2 s budget) is answered.
        quick = [done_at[k] for k in refused if done_at[k] is not None]
        first_served = min(done_at[k] for k in served if done_at[k] is not None)
        assert quick and np.median(quick) < first_served, (sorted(quick), first_served)
        log = sess.node.log()
        assert log.count('make_plan: no plan (busy)') == len(refused)
        assert ros.wait_until(lambda: any(d['status'] == 'busy' for d in ros.diagnostics), 5.0)
        busy = [d for d in ros.diagnostics if d['status'] == 'busy']
        assert all(d['_level'] == 1 for d in busy)  # a WARN for that request, not an ERROR


EXPENSIVE = {'ant_count': 1000, 'max_iterations': 10000, 'stagnation_limit': 0,
             'max_planning_time': 2.0, 'planner_threads': 2}


class _PeakRss:
    """The peak resident memory of a process, sampled every 50 ms by a thread until stop()."""

    def __init__(self, pid: int) -> None:
        self._pid = pid
        self._peak_kib = 0
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()

    def _sample(self) -> None:
        while not self._done.wait(0.05):
            try:
                self._peak_kib = max(self._peak_kib, vm_kib(self._pid))
            except (OSError, KeyError):
                return

    def stop(self) -> None:
        """Stop sampling."""
        self._done.set()
        self._thread.join(timeout=2.0)

    @property
    def mib(self) -> float:
        """Return the peak so far [MiB]."""
        return self._peak_kib / 1024


def _expensive_run(tmp_path):
    """Two clients ask at once with the issue's expensive settings on the warehouse map."""
    from aaco_planner.mapfiles import bundled_map_path
    from aaco_planner.mapfiles import load_map_server_yaml
    from aaco_planner.ros.conversions import grid_from_occupancy_grid
    from aaco_planner.ros.map_publisher import occupancy_grid_from_map
    from nav_msgs.srv import GetPlan

    with Session(tmp_path / 'planner.log', EXPENSIVE) as sess:
        ros = sess.ros
        msg = occupancy_grid_from_map(load_map_server_yaml(bundled_map_path('warehouse')),
                                      'map')
        inflated = ros.publish_and_wait_inflated(msg, timeout_s=60.0)
        (s1, g1), (s2, g2) = _free_pairs(grid_from_occupancy_grid(inflated), 2, 5)
        second_client = ros.node.create_client(GetPlan, 'make_plan')
        assert second_client.wait_for_service(timeout_sec=10.0)
        peak = _PeakRss(sess.node.pid)
        sent = time.monotonic()
        futures = [ros.make_plan_async(pose(*s1), pose(*g1)),
                   ros.make_plan_async(pose(*s2), pose(*g2), client=second_client)]
        answered_s = []
        for future in futures:
            _wait(future, 2.5 + SLACK_S)
            answered_s.append(time.monotonic() - sent)
        peak.stop()
    return futures, answered_s, peak.mib, sess.node.log()  # the whole log, the node ended


@pytest.mark.timing
def test_expensive_settings_are_answered_within_the_budget(tmp_path):
    futures, answered_s, peak_mib, log = _expensive_run(tmp_path)
    # The budget covers the whole plan; a stage that overruns it is answered by the
    # watchdog (0.3 s grace).  The 1.5 s more are the answer's trip on a loaded CI.
    assert max(answered_s) < 2.5 + 1.5, answered_s
    assert peak_mib < 1024.0, f'peak RSS {peak_mib:.0f} MiB'
    assert 'MemoryError' not in log and 'Traceback' not in log
    # Both served within the 2 s budget: how far a plan gets in 2 s is the machine's speed.
    assert all(f.result().plan.poses for f in futures), 'a client got no path'


def test_expensive_settings_still_serve_a_second_client(tmp_path):
    _, _, _, log = _expensive_run(tmp_path)
    # Both answered: a path (perhaps the best when the budget ran out), or, on a machine
    # too busy to find one within the budget, the timeout refusal; never anything else.
    answers = [x for x in log.splitlines() if 'make_plan: ' in x]
    assert len(answers) == 2, answers
    assert all(any(what in x for what in ('plan found', 'planning time ran out',
                                          'no plan (timeout)')) for x in answers), answers
    assert 'MemoryError' not in log and 'Traceback' not in log


def test_a_budget_set_while_a_plan_runs_ends_that_plan(tmp_path):
    with Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': 0.0}) as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        params = AsyncParameterClient(ros.node, 'aaco_planner')
        assert params.wait_for_services(10.0)
        future = ros.make_plan_async(pose(0.55, 5.05), pose(9.55, 5.05))
        time.sleep(1.0)
        assert not future.done()  # no budget: 10000 iterations take minutes
        result = _wait(params.set_parameters([Parameter('max_planning_time',
                                                        Parameter.Type.DOUBLE, 1.5)]), 10.0)
        assert result.results[0].successful
        # Measured from the plan's start, the new 1.5 s budget has (nearly) run out already.
        path = ros.wait_future(future, 1.5 + SLACK_S).plan
        assert len(path.poses) > 0
        assert sess.node.wait_for_log('planning time ran out', 5.0)
        assert 'max_planning_time applies to running plans too' in sess.node.log()


def test_tiny_path_resolution_is_capped_not_exhausting_memory(tmp_path):
    params = {'algorithm': 'astar', 'path_resolution': 1e-6}
    with Session(tmp_path / 'planner.log', params) as sess:
        sess.ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        path, diag = sess.ros.make_plan(pose(0.55, 5.05), pose(9.55, 5.05), timeout_s=30.0)
        assert 0 < len(path.poses) <= 100_000
        assert 'max_path_poses' in diag['reason'], diag['reason']
        assert sess.node.wait_for_log('max_path_poses = 100000', 5.0)
        assert 'MemoryError' not in sess.node.log()


def test_8000_x_8000_map_is_refused_with_the_estimate(tmp_path):
    with Session(tmp_path / 'planner.log') as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((50, 50), np.int8), RES))
        mark = sess.log_mark()
        big = occupancy_msg(np.zeros((8000, 8000), np.int8), 0.05)
        ros.publish_map(big)
        assert sess.node.wait_for_log('refused map', 120.0, after=mark), sess.node.log()[mark:]
        line = next(x for x in sess.node.log()[mark:].splitlines() if 'refused map' in x)
        assert 'MiB' in line and 'max_planning_memory_mb' in line
        # The previous map stays in use.
        path, _ = ros.make_plan(pose(0.55, 0.55), pose(4.45, 4.45))
        assert len(path.poses) > 0
        assert vm_kib(sess.node.pid) / 1024 < 1024.0


def _status_watch(sess) -> list:
    """Record the 1 Hz planner status values (dicts) of the node in ``sess``."""
    from diagnostic_msgs.msg import DiagnosticArray

    seen: list = []
    sess.ros.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: seen.extend({kv.key: kv.value for kv in s.values}
                              for s in m.status if s.name == 'aaco_planner: planner'), 10)
    return seen


def _long_corridor_run(tmp_path):
    """Plan 5000 m along a 1 x 100000 map; return (path, diag, answer s, peak MiB, after MiB)."""
    with Session(tmp_path / 'planner.log', {'planner_threads': 1}) as sess:
        ros = sess.ros
        status = _status_watch(sess)
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((1, 100_000), np.int8), 0.05),
                                      timeout_s=60.0)
        time.sleep(1.0)
        before = vm_kib(sess.node.pid) / 1024
        peak = _PeakRss(sess.node.pid)
        started = time.monotonic()
        path, diag = ros.make_plan(pose(0.025, 0.025), pose(4999.9, 0.025),
                                   timeout_s=5.0 + SLACK_S + 30.0)
        elapsed = time.monotonic() - started
        # A plan answered by the watchdog may still run: wait until the worker is idle.
        mark = len(status)
        assert ros.wait_until(lambda: any(v['busy_workers'] == '0' for v in status[mark:]),
                              120.0), status[-1:]
        peak.stop()
        # A short plan replaces the big Path that plan (transient local) keeps for late
        # subscribers; what stays after that is what the plan itself kept.
        ros.make_plan(pose(0.025, 0.025), pose(10.0, 0.025), timeout_s=30.0)
        ros.wait_until(lambda: vm_kib(sess.node.pid) / 1024 < before + 75.0, 5.0)
        after = vm_kib(sess.node.pid) / 1024
        print(f'1 x 100000: answered in {elapsed:.2f} s, {before:.0f} MiB before, peak '
              f'{peak.mib:.0f} MiB, after {after:.0f} MiB')
        assert 'MemoryError' not in sess.node.log()
        return path, diag, elapsed, peak.mib, after - before


def test_1_x_100000_map_is_answered(tmp_path):
    path, diag, _, _, _ = _long_corridor_run(tmp_path)
    assert diag is not None
    # Served (a path, perhaps the best so far when the 5 s default budget ran out) or
    # refused with a reason.
    assert len(path.poses) > 0 or diag['reason'], diag
    assert len(path.poses) <= 100_000


@pytest.mark.timing
def test_1_x_100000_map_is_answered_in_time_and_memory_returns(tmp_path):
    _, _, elapsed, peak_mib, kept = _long_corridor_run(tmp_path)
    assert elapsed < 5.0 + 0.3 + 5.0, elapsed
    # Memory returns after the plan (the issue saw ~300 MB kept): within 75 MiB of the
    # node's size before it (the kernels and the map are already in that; measured here
    # about 50 MiB of allocator arenas and free lists stay).
    assert kept < 75.0, kept
    assert peak_mib < 1024.0, peak_mib


@pytest.mark.parametrize('name, kwargs, words', [
    ('empty_frame', dict(frame_id=''), ['frame_id is empty']),
    ('tiny_resolution', dict(resolution_m=1e-45), ['physical bounds']),
    ('huge_resolution', dict(resolution_m=3e38), ['physical bounds']),
    ('far_origin', dict(origin_xy=(1e308, 0.0)), ['physical bounds']),
])
def test_maps_that_must_not_be_accepted(shared_session, name, kwargs, words):
    sess = shared_session
    ros = sess.ros
    ros.publish_and_wait_inflated(occupancy_msg(np.zeros((50, 50), np.int8), RES))
    mark = sess.log_mark()
    resolution = kwargs.pop('resolution_m', RES)
    ros.publish_map(occupancy_msg(np.zeros((50, 50), np.int8), resolution, **kwargs))
    assert sess.node.wait_for_log('refused map', 10.0, after=mark)
    line = next(x for x in sess.node.log()[mark:].splitlines() if 'refused map' in x)
    for word in words:
        assert word in line, line
    assert len(max(line.split(), key=len)) < 60, line  # no 300-digit numbers
    path, _ = ros.make_plan(pose(0.55, 0.55), pose(4.45, 4.45))
    assert len(path.poses) > 0  # the good map is still in use


def test_too_large_tolerance_names_the_request_field(shared_session):
    sess = shared_session
    sess.ros.publish_and_wait_inflated(occupancy_msg(np.zeros((50, 50), np.int8), RES))
    path, diag = sess.ros.make_plan(pose(0.55, 0.55), pose(4.45, 4.45), tolerance=2000.0)
    assert len(path.poses) == 0
    assert diag['status'] == 'invalid_request'
    assert 'request field tolerance' in diag['reason']
    assert 'goal_tolerance_m' not in diag['reason']


def test_goal_flood_every_goal_answered_or_logged_superseded(tmp_path):
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from ros_helpers import TopicSide

    with Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': 1.0}) as sess:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        topics = TopicSide(ros.node)
        assert topics.wait_matched()
        start = PoseWithCovarianceStamped()
        start.header.frame_id = 'map'
        start.pose.pose = pose(0.55, 5.05).pose
        mark = sess.log_mark()
        topics.start_pub.publish(start)
        assert sess.node.wait_for_log('start pose (0.550, 5.050) m', 10.0, after=mark)
        for k in range(100):
            topics.goal_pub.publish(pose(9.55, 0.55 + 0.09 * k))
            time.sleep(0.01)
        last_goal = (9.55, 0.55 + 0.09 * 99)

        def outcomes() -> int:
            return sess.node.log()[mark:].count('goal_pose: ')  # one line per answer

        assert ros.wait_until(lambda: outcomes() == 100, 1.0 + SLACK_S), outcomes()
        log = sess.node.log()[mark:]
        answered = (log.count('goal_pose: plan found')
                    + log.count('goal_pose: planning time ran out'))
        assert log.count('goal_pose: no plan (superseded)') + answered == 100, log
        assert ros.wait_until(lambda: any(_ends_at(p, last_goal, 1e-6)
                                          for p in topics.plans), 10.0)
        # Only the newest goal's plan is published (superseded ones are not).
        assert all(_ends_at(p, last_goal, 1e-6) for p in topics.plans if p.poses)


@pytest.mark.parametrize('order', ['base_first', 'astar_first'])
def test_non_atomic_set_does_not_depend_on_its_order(shared_session, order):
    sess = shared_session
    params = AsyncParameterClient(sess.ros.node, 'aaco_planner')
    assert params.wait_for_services(10.0)
    before = _wait(params.get_parameters(['tau_base', 'tau_astar']), 10.0).values
    members = [Parameter('tau_base', Parameter.Type.DOUBLE, 20.0),
               Parameter('tau_astar', Parameter.Type.DOUBLE, 30.0)]
    if order == 'astar_first':
        members.reverse()
    result = _wait(params.set_parameters(members), 10.0)
    assert all(r.successful for r in result.results), result
    values = _wait(params.get_parameters(['tau_base', 'tau_astar']), 10.0).values
    assert [v.double_value for v in values] == [20.0, 30.0]
    # The shared node back to its values: the other order starts from them too.
    restore = [Parameter('tau_base', Parameter.Type.DOUBLE, before[0].double_value),
               Parameter('tau_astar', Parameter.Type.DOUBLE, before[1].double_value)]
    assert all(r.successful for r in _wait(params.set_parameters(restore), 10.0).results)


def test_every_refusal_logged_once_and_unchanged_values_not_at_all(shared_session):
    sess = shared_session
    params = AsyncParameterClient(sess.ros.node, 'aaco_planner')
    assert params.wait_for_services(10.0)
    mark = sess.log_mark()
    refused = [
        Parameter('alpha', Parameter.Type.DOUBLE, -5.0),           # rclpy's range
        Parameter('beta', Parameter.Type.STRING, 'high'),           # rclpy's type
        Parameter('map_topic', Parameter.Type.STRING, 'other'),     # rclpy's read-only
        Parameter('stagnation_limit', Parameter.Type.INTEGER, 500),  # the node's rule
    ]
    for parameter in refused:
        result = _wait(params.set_parameters([parameter]), 10.0)
        assert not result.results[0].successful, parameter.name
    from aaco_planner.core.parameters import PARAMETER_BY_NAME

    unchanged = Parameter('rho', Parameter.Type.DOUBLE,
                          PARAMETER_BY_NAME['rho'].default)  # its value already
    changed = Parameter('beta', Parameter.Type.DOUBLE, 6.0)
    result = _wait(params.set_parameters([unchanged, changed]), 10.0)
    assert all(r.successful for r in result.results)
    assert sess.node.wait_for_log('parameters set: beta = 6.0', 5.0, after=mark)
    time.sleep(0.3)
    log = sess.node.log()[mark:]
    for parameter in refused:
        lines = [x for x in log.splitlines()
                 if 'refused parameter change' in x and f'{parameter.name} = ' in x]
        assert len(lines) == 1, (parameter.name, lines)
    assert 'rho' not in log
    assert log.count('parameters set:') == 1


@pytest.mark.parametrize('timed', [False, pytest.param(True, marks=pytest.mark.timing)],
                         ids=['answers', 'within_2.5_s'])
def test_sigterm_under_load_answers_every_waiting_caller(tmp_path, timed):
    params = {**SLOW, 'max_planning_time': 0.0, 'planner_threads': 2, 'max_queued_plans': 6}
    sess = Session(tmp_path / 'planner.log', params)
    try:
        ros = sess.ros
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        from nav_msgs.srv import GetPlan

        clients = [ros.node.create_client(GetPlan, 'make_plan') for _ in range(8)]
        for client in clients:
            assert client.wait_for_service(timeout_sec=20.0)
        futures = [ros.make_plan_async(pose(0.55, 5.05), pose(9.55, 0.55 + k), client=c)
                   for k, c in enumerate(clients)]
        assert ros.wait_until(lambda: ros.count('diagnostics') >= 0, 0.1)
        time.sleep(1.5)  # 2 plans run, 6 wait
        assert not any(f.done() for f in futures)
        sent = time.monotonic()
        sess.node.proc.send_signal(signal.SIGTERM)
        code = sess.node.proc.wait(timeout=10.0)
        exit_s = time.monotonic() - sent
        assert ros.wait_until(lambda: all(f.done() for f in futures), 3.0), \
            [f.done() for f in futures]
    finally:
        sess.close()
    log = sess.node.log()
    assert code == 0, log
    # 1 s is the target; the margin is for a loaded 2-core machine.
    assert exit_s < 1.0 + 1.5 or not timed, exit_s
    assert all(len(f.result().plan.poses) == 0 for f in futures)
    assert log.count('no plan (cancelled)') == 8, log
    for bad in ('Traceback', 'Failed to publish log message', 'Destroyable', 'never retrieved'):
        assert bad not in log, log


def test_double_sigint_exits_0_without_a_traceback(tmp_path):
    sess = Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': 0.0})
    try:
        sess.ros.publish_and_wait_inflated(occupancy_msg(np.zeros((100, 100), np.int8), RES))
        future = sess.ros.make_plan_async(pose(0.55, 5.05), pose(9.55, 5.05))
        time.sleep(1.0)
        sess.node.proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
        sess.node.proc.send_signal(signal.SIGINT)
        code = sess.node.proc.wait(timeout=10.0)
        assert sess.ros.wait_until(future.done, 3.0)
    finally:
        sess.close()
    log = sess.node.log()
    assert code == 0, log
    assert 'Traceback' not in log and 'KeyboardInterrupt' not in log, log
    assert len(future.result().plan.poses) == 0


@pytest.mark.parametrize('timed', [False, pytest.param(True, marks=pytest.mark.timing)],
                         ids=['not_faster', 'median_within_1.5_s'])
def test_planner_status_on_diagnostics_at_1_hz(tmp_path, timed):
    from diagnostic_msgs.msg import DiagnosticArray

    with Session(tmp_path / 'planner.log', {'planner_threads': 2}) as sess:
        seen = []
        sess.ros.node.create_subscription(
            DiagnosticArray, '/diagnostics',
            lambda m: seen.extend((time.monotonic(), {kv.key: kv.value for kv in s.values})
                                  for s in m.status if s.name == 'aaco_planner: planner'), 10)
        assert sess.ros.wait_until(lambda: len(seen) >= 4, 20.0)
        times = [t for t, _ in seen]
        gaps = np.diff(times)
        # A busy machine can delay the 1 Hz timer, never hurry it.
        assert 0.5 < float(np.median(gaps)), gaps
        assert float(np.median(gaps)) < 1.5 or not timed, gaps
        values = seen[-1][1]
        for key in ('queue_length', 'busy_workers', 'workers', 'plans_served',
                    'plans_refused', 'last_plan'):
            assert key in values
        assert values['workers'] == '2'
