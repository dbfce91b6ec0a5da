"""
Faults (issue 6, item 5): a map arriving mid-plan, SIGTERM, restarts, the time budget.

* A new map arriving while a plan runs is received at once (``inflated_map``
  comes before the plan's answer); the running plan finishes on its snapshot
  (map and parameters) and the next plan uses the new map.
* SIGTERM during a plan (with or without a time budget), or while the node
  starts, ends it promptly with exit 0 and no traceback.
* The node restarted while clients keep asking: they recover.
* ``max_planning_time`` is honoured under load (concurrent requests while
  the map is republished): status ``timeout`` with its reason, each answer
  within the budget plus a margin per request queued before it.

The figures (seconds within which) are ``timing`` tests, left out by default:
a busy machine stretches them.  The start-up sweep runs at 3 moments by
default and at 18 with ``-m slow``.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from reliability_ros import fresh_domain_id  # noqa: E402
from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_is_clear_on  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import PlannerProcess  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import RosSide  # noqa: E402
from reliability_ros import Session  # noqa: E402

pytestmark = pytest.mark.ros

RES = 0.1
N = 100  # a 10 m x 10 m map
START = (0.55, 5.05)
GOAL = (9.55, 5.05)
#: A colony that never stops by itself: only max_planning_time ends it.
SLOW = {'max_iterations': 10000, 'stagnation_limit': 0, 'ant_count': 200, 'seed': 1}


def open_map() -> np.ndarray:
    return np.zeros((N, N), dtype=np.int8)


def walled_map() -> np.ndarray:
    """Return a map with a wall across x = 5 m, open only above y = 9 m."""
    values = open_map()
    values[:90, 50] = 100
    return values


def _wait(future, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert future.done(), 'no answer'
    return future.result()


def test_new_map_during_plan(tmp_path):
    budget = 3.0
    with Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': budget}) as sess:
        ros = sess.ros
        open_inflated = ros.publish_and_wait_inflated(occupancy_msg(open_map(), RES))
        params = AsyncParameterClient(ros.node, 'aaco_planner')
        assert params.wait_for_services(10.0)
        diagnostics_before = ros.count('diagnostics')
        first = ros.make_plan_async(pose(*START), pose(*GOAL))
        time.sleep(0.8)  # the first plan runs now (it takes the whole budget)
        assert not first.done()
        walled_inflated = ros.publish_and_wait_inflated(occupancy_msg(walled_map(), RES),
                                                        timeout_s=budget)
        # The map was taken while the plan was still running: reception is not blocked.
        assert not first.done()
        # A parameter change during the plan applies to the next plan only.
        changed = _wait(params.set_parameters([Parameter('algorithm', Parameter.Type.STRING,
                                                         'astar')]), budget)
        assert changed.results[0].successful
        assert not first.done()
        path = ros.wait_future(first, budget + 10.0).plan
        assert ros.wait_until(lambda: ros.count('diagnostics') > diagnostics_before, 2.0)
        diag = ros.diagnostics[diagnostics_before]
        assert diag['algorithm'] == 'aaco' and diag['status'] == 'timeout'
        xy = path_xy(path)
        # Planned on the open map: straight through where the new wall stands.
        assert len(xy) > 0 and np.allclose(xy[:, 1], START[1], atol=1e-6)
        assert path_is_clear_on(path, open_inflated)
        assert not path_is_clear_on(path, walled_inflated)
        second, diag2 = ros.make_plan(pose(*START), pose(*GOAL), timeout_s=budget + 10.0)
        assert diag2['algorithm'] == 'astar' and diag2['status'] == 'success'
        assert path_is_clear_on(second, walled_inflated)
        assert path_xy(second)[:, 1].max() > 9.0  # through the gap at the top
        assert 'Traceback' not in sess.node.log()


def _sigterm_during_plan(tmp_path, params: dict,
                         exit_wait_s: float) -> tuple[int | None, float, str]:
    """Start a plan, SIGTERM the node after 1 s; return (exit code or None, seconds, log)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    sess = Session(tmp_path / 'planner.log', params)
    try:
        sess.ros.publish_and_wait_inflated(occupancy_msg(open_map(), RES))
        sess.ros.make_plan_async(pose(*START), pose(*GOAL))
        time.sleep(1.0)
        sent = time.monotonic()
        sess.node.proc.send_signal(signal.SIGTERM)
        try:
            code = sess.node.proc.wait(timeout=exit_wait_s)
        except subprocess.TimeoutExpired:
            code = None
        elapsed = time.monotonic() - sent
    finally:
        sess.close()  # waits for a still running plan, or kills
    return code, elapsed, sess.node.log()


def test_sigterm_during_budgeted_plan_exits_cleanly(tmp_path):
    budget = 3.0
    code, _, log = _sigterm_during_plan(
        tmp_path, {**SLOW, 'max_planning_time': budget}, budget + 10.0)
    assert code == 0, log
    assert 'Traceback' not in log


@pytest.mark.timing
def test_sigterm_during_budgeted_plan_exits_within_the_budget(tmp_path):
    budget = 3.0
    code, elapsed, log = _sigterm_during_plan(
        tmp_path, {**SLOW, 'max_planning_time': budget}, budget + 10.0)
    assert code == 0, log
    assert elapsed < budget + 5.0


def _sigterm_during_unbounded_plan(tmp_path) -> tuple[int | None, float, str]:
    # 10000 iterations of 1000 ants take minutes, far beyond the 20 s wait, on any
    # machine: only a stopped plan lets the node exit within it.
    return _sigterm_during_plan(tmp_path, {**SLOW, 'ant_count': 1000}, 20.0)


def test_sigterm_during_unbounded_plan_exits_promptly(tmp_path):
    """A plan without a time budget is stopped by SIGTERM: exit 0, long before it would end."""
    code, _, log = _sigterm_during_unbounded_plan(tmp_path)
    assert code == 0, log
    assert 'Traceback' not in log


@pytest.mark.timing
def test_sigterm_during_unbounded_plan_exits_within_5_s(tmp_path):
    code, elapsed, log = _sigterm_during_unbounded_plan(tmp_path)
    assert code == 0, log
    assert elapsed < 5.0


@pytest.mark.parametrize('tries', [1, pytest.param(3, marks=pytest.mark.slow)])
def test_sigterm_during_plan_leaves_no_error_output(tmp_path, tries):
    # The line does not come every time (a race with the shutdown): three tries with -m slow.
    for attempt in range(tries):
        code, _, log = _sigterm_during_unbounded_plan(tmp_path / str(attempt))
        assert code == 0
        assert 'never retrieved' not in log and 'Destroyable' not in log, log


def test_sigterm_idle_exits_cleanly(tmp_path):
    with Session(tmp_path / 'planner.log') as sess:
        sess.ros.publish_and_wait_inflated(occupancy_msg(open_map(), RES))
        code = sess.node.stop(signal.SIGTERM, timeout_s=10.0)
    assert code == 0
    assert 'Traceback' not in sess.node.log()


def _time_to_ready(tmp_path) -> float:
    started = time.monotonic()
    proc = PlannerProcess(tmp_path / 'calibrate.log', fresh_domain_id())
    try:
        assert proc.wait_for_log('aaco_planner ready', 20.0)
        return time.monotonic() - started
    finally:
        proc.stop()


@pytest.mark.parametrize('moments', [3, pytest.param(18, marks=pytest.mark.slow)])
def test_sigterm_during_startup_is_clean(tmp_path, moments):
    """SIGTERM at a sweep of moments around start-up: never a traceback, never exit 1."""
    ready_s = _time_to_ready(tmp_path)
    outcomes = []
    for i, delay in enumerate(np.linspace(max(0.0, ready_s - 0.3), ready_s + 0.05, moments)):
        proc = PlannerProcess(tmp_path / f'start{i}.log', fresh_domain_id())
        time.sleep(delay)
        code = proc.stop(signal.SIGTERM, timeout_s=10.0)
        log = proc.log()
        outcomes.append((round(float(delay), 3), code, 'Traceback' in log))
    # -SIGTERM is the default action before rclpy has installed its handler: harmless.
    bad = [o for o in outcomes if o[2] or o[1] not in (0, -signal.SIGTERM)]
    assert not bad, outcomes


def test_restart_while_clients_keep_asking(tmp_path):
    """Two clients ask in a loop; the node is stopped and started again; both recover."""
    domain = fresh_domain_id()
    ros = RosSide(domain)
    node = PlannerProcess(tmp_path / 'first.log', domain, {'seed': 2})
    stop = threading.Event()
    records = {0: [], 1: []}  # (time, 'ok' | 'timeout' | 'empty')
    errors = []
    from nav_msgs.srv import GetPlan

    clients = [ros.client, ros.node.create_client(GetPlan, 'make_plan')]

    def ask(index: int) -> None:
        client = clients[index]
        goal = (4.5, 1.5 + 2.0 * index)
        while not stop.is_set():
            try:
                if not client.wait_for_service(timeout_sec=0.5):
                    records[index].append((time.monotonic(), 'no_service'))
                    continue
                future = ros.make_plan_async(pose(0.5, 0.5), pose(*goal), client=client)
                response = ros.wait_future(future, 2.0, client=client)
                records[index].append(
                    (time.monotonic(), 'ok' if response.plan.poses else 'empty'))
            except TimeoutError:
                records[index].append((time.monotonic(), 'timeout'))
            except Exception as exc:  # noqa: B902 - any other error fails the test
                errors.append(repr(exc))
                return
            time.sleep(0.05)

    threads = [threading.Thread(target=ask, args=(i,), daemon=True) for i in (0, 1)]
    try:
        node.wait_ready()
        ros.publish_and_wait_inflated(occupancy_msg(np.zeros((50, 50), np.int8), RES))
        for thread in threads:
            thread.start()

        def oks_since(t0: float) -> bool:
            return all(any(t > t0 and what == 'ok' for t, what in records[i]) for i in (0, 1))

        assert ros.wait_until(lambda: oks_since(0.0), 20.0), records
        signalled = time.monotonic()
        assert node.stop(signal.SIGTERM) == 0
        down = time.monotonic()
        time.sleep(1.0)  # clients keep asking a node that is gone
        node = PlannerProcess(tmp_path / 'second.log', domain, {'seed': 2})
        node.wait_ready()
        ready = time.monotonic()
        # The new node gets the latched map and both clients are served again.
        assert ros.wait_until(lambda: oks_since(down + 1.0), 20.0), records
        assert not errors, errors
        # Empty answers only from the first node's plans cancelled by SIGTERM, and
        # ("no map yet") in the moment the new node waits for the latched map; never
        # while the first node runs undisturbed.
        empty = [t for i in (0, 1) for t, what in records[i] if what == 'empty']
        assert all(signalled < t < ready + 3.0 for t in empty), (empty, signalled, ready)
    finally:
        stop.set()
        for thread in threads:
            thread.join(timeout=5.0)
        node.stop()
        ros.close()
    assert 'Traceback' not in node.log()


BUDGET_UNDER_LOAD_S = 0.5


def _budget_under_load(tmp_path):
    """Three clients ask at once while a big map is republished twice a second."""
    budget = BUDGET_UNDER_LOAD_S
    big = np.zeros((200, 200), dtype=np.int8)
    big[50:150, 100] = 100
    # No replan cache: every request here must run its colony into the budget.
    with Session(tmp_path / 'planner.log', {**SLOW, 'max_planning_time': budget,
                                            'replan_cache_mb': 0.0}) as sess:
        ros = sess.ros
        inflated = ros.publish_and_wait_inflated(occupancy_msg(big, RES))
        from nav_msgs.srv import GetPlan

        clients = [ros.client] + [ros.node.create_client(GetPlan, 'make_plan') for _ in (1, 2)]
        for client in clients:
            assert client.wait_for_service(timeout_sec=10.0)
        stop = threading.Event()

        def republish() -> None:
            while not stop.wait(0.5):
                ros.publish_map(occupancy_msg(big, RES))

        latencies, paths, failures = [], [], []

        def ask(client) -> None:
            for k in range(4):
                sent = time.monotonic()
                try:
                    future = ros.make_plan_async(pose(0.55, 10.05), pose(19.55, 10.05 + k),
                                                 client=client)
                    response = ros.wait_future(future, 20.0, client=client)
                except TimeoutError as exc:
                    failures.append(str(exc))
                    continue
                latencies.append(time.monotonic() - sent)
                paths.append(response.plan)

        publisher = threading.Thread(target=republish, daemon=True)
        askers = [threading.Thread(target=ask, args=(c,), daemon=True) for c in clients]
        diagnostics_before = ros.count('diagnostics')
        publisher.start()
        for thread in askers:
            thread.start()
        for thread in askers:
            thread.join(timeout=60.0)
        stop.set()
        publisher.join(timeout=5.0)
        assert not failures, failures
        assert len(paths) == 12 and all(len(p.poses) > 0 for p in paths)
        assert all(path_is_clear_on(p, inflated) for p in paths)
        assert ros.wait_until(lambda: ros.count('diagnostics') >= diagnostics_before + 12, 5.0)
        diags = ros.diagnostics[diagnostics_before:]
        assert 'Traceback' not in sess.node.log()
        return diags, latencies, len(clients)


def test_time_budget_honoured_under_load(tmp_path):
    """Every plan of three clients at once, while the map is republished, ends by the budget."""
    diags, _, _ = _budget_under_load(tmp_path)
    assert all(d['status'] == 'timeout' for d in diags), [d['status'] for d in diags]
    assert all('max_planning_time' in d['reason'] for d in diags)


@pytest.mark.timing
def test_time_budget_honoured_under_load_within_its_margins(tmp_path):
    budget, margin = BUDGET_UNDER_LOAD_S, 0.35
    diags, latencies, client_count = _budget_under_load(tmp_path)
    times = [float(d['planning_time_s']) for d in diags]
    # The budget bounds the whole plan (issue 14); today's final smoothing does not poll,
    # so on a loaded machine the total may exceed the budget by its time, and nothing else.
    split = [(float(d['time_astar_s']), float(d['time_colony_s']),
              float(d['time_smoothing_s'])) for d in diags]
    for total, (t_astar, t_colony, t_smooth) in zip(times, split):
        assert t_colony <= max(budget - t_astar, 0.0) + margin, (t_astar, t_colony)
        assert total <= budget + t_smooth + margin, (total, t_astar, t_smooth)
    # The plans run on the workers (2 cores here): an answer may wait for the others.
    assert max(latencies) <= client_count * max(times) + 1.0, (latencies, times)
