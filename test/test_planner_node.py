"""
The planner node over real DDS: nodes in subprocesses, an isolated ROS_DOMAIN_ID.

One module-scoped node serves most tests; start-up and shutdown tests start
their own.  The map (0.1 m cells, x -1..5 m, y -2..2 m) has a wall with a gap
at the top, a 1.5 x 2 m block and a closed box.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from ros_helpers import fresh_domain_id  # noqa: E402
from ros_helpers import occupancy_msg  # noqa: E402
from ros_helpers import path_segments_clear  # noqa: E402
from ros_helpers import path_xy  # noqa: E402
from ros_helpers import planner_command  # noqa: E402
from ros_helpers import PlannerProcess  # noqa: E402
from ros_helpers import pose  # noqa: E402
from ros_helpers import Session  # noqa: E402
from ros_helpers import TopicSide  # noqa: E402
from ros_helpers import wait_future  # noqa: E402

pytestmark = pytest.mark.ros

RESOLUTION = 0.1
ORIGIN = (-1.0, -2.0)
RADIUS = 0.2
FREE_A = (-0.6, -1.8)
FREE_B = (4.5, 1.5)
IN_BLOCK = (0.75, -0.45)
IN_BOX = (3.55, -1.35)
PARAMS = {'seed': 1, 'ant_count': 10, 'max_iterations': 10, 'stagnation_limit': 5,
          'robot_radius': RADIUS}


def _values() -> np.ndarray:
    v = np.zeros((40, 60), dtype=np.int8)
    v[0:30, 30] = 100                       # wall, gap at the top (rows 30..39)
    v[5:25, 10:25] = 100                    # block
    v[2, 40:52] = v[11, 40:52] = 100        # closed box
    v[2:12, 40] = v[2:12, 51] = 100
    v[38, 2] = -1                           # one unknown cell
    return v


def _map():
    return occupancy_msg(_values(), RESOLUTION, ORIGIN)


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    log = tmp_path_factory.mktemp('planner_node') / 'planner.log'
    with Session(log, PARAMS) as sess:
        sess.inflated = sess.ros.publish_and_wait_inflated(_map())
        sess.topics = TopicSide(sess.ros.node)
        yield sess


@pytest.fixture(scope='module')
def params(session):
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(session.ros.node, 'aaco_planner')
    assert client.wait_for_services(20.0)
    return client


def test_the_installed_console_script_is_what_runs():
    command = planner_command()
    if not command[0].endswith('planner_node'):
        pytest.skip('planner_node console script not installed (pip install -e .); '
                    'the tests run python -m aaco_planner.ros.planner_node')
    assert len(command) == 1


def test_map_yields_the_inflated_map(session):
    from aaco_planner.core.inflation import inflate
    from aaco_planner.ros.conversions import grid_from_occupancy_grid

    msg = session.inflated
    assert msg.header.frame_id == 'map'
    assert (msg.info.width, msg.info.height) == (60, 40)
    assert math.isclose(msg.info.resolution, RESOLUTION, rel_tol=1e-6)
    assert (msg.info.origin.position.x, msg.info.origin.position.y) == ORIGIN
    received = grid_from_occupancy_grid(msg).blocked
    expected = inflate(grid_from_occupancy_grid(_map()), RADIUS).blocked
    np.testing.assert_array_equal(received, expected)
    assert received.sum() > (_values() != 0).sum()


def test_make_plan_path_ends_match_and_every_segment_is_clear(session):
    goal = pose(*FREE_B, yaw=0.8)
    path, diag = session.ros.make_plan(pose(*FREE_A), goal)
    assert diag is not None and diag['status'] == 'success', diag
    assert path.header.frame_id == 'map'
    xy = path_xy(path)
    np.testing.assert_allclose(xy[0], FREE_A, atol=1e-9)
    np.testing.assert_allclose(xy[-1], FREE_B, atol=1e-9)
    assert path_segments_clear(path, session.inflated) == []
    steps = np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(steps <= RESOLUTION + 1e-6)   # path_resolution 0 = map resolution
    q = path.poses[-1].pose.orientation
    assert math.isclose(2 * math.atan2(q.z, q.w), 0.8, abs_tol=1e-6)
    # The wall forces the path through the gap above y = 1 m.
    assert xy[:, 1].max() > 1.0 + RADIUS
    length = float(steps.sum())
    assert math.isclose(float(diag['length_m']), length, rel_tol=1e-4)
    assert float(diag['planning_time_s']) > 0
    for key in ('iterations', 'dead_ants', 'reason'):
        assert key in diag
    # J and its parts and the clearance, under the keys aaco_plan --json uses too.
    from aaco_planner.core.result import OBJECTIVE_KEYS
    numbers = {key: float(diag[key]) for key in OBJECTIVE_KEYS}
    assert all(math.isfinite(v) for v in numbers.values()), numbers
    assert numbers['objective'] == pytest.approx(numbers['objective_length_m'], abs=1e-6)
    assert numbers['objective_cost'] == 0.0  # no cost layer on this map
    assert RADIUS <= numbers['clearance_min_m'] <= numbers['clearance_mean_m']


def test_start_equal_to_goal_is_refused_with_its_reason(session):
    path, diag = session.ros.make_plan(pose(*FREE_B), pose(*FREE_B, yaw=1.0))
    assert len(path.poses) == 0 and diag['status'] == 'start_equals_goal'


def test_goal_pose_yields_a_plan_from_the_latest_start_pose(session):
    topics = session.topics
    assert topics.wait_matched()
    start = pose(*FREE_A)
    topics.publish_start(start)
    time.sleep(0.3)   # the start pose and the goal go through different callback groups
    before = len(topics.plans)
    topics.goal_pub.publish(pose(*FREE_B))
    assert session.ros.wait_until(lambda: len(topics.plans) > before, 30.0)
    path = topics.plans[-1]
    xy = path_xy(path)
    assert len(xy) > 2
    np.testing.assert_allclose(xy[0], FREE_A, atol=1e-9)
    np.testing.assert_allclose(xy[-1], FREE_B, atol=1e-9)
    assert path_segments_clear(path, session.inflated) == []


def test_make_plan_without_start_frame_uses_the_latest_start_pose(session):
    from geometry_msgs.msg import PoseStamped

    session.topics.publish_start(pose(*FREE_A))
    time.sleep(0.3)
    path, diag = session.ros.make_plan(PoseStamped(), pose(*FREE_B))
    assert diag['status'] == 'success', diag
    np.testing.assert_allclose(path_xy(path)[0], FREE_A, atol=1e-9)


@pytest.mark.parametrize('start, goal, tolerance, code, words', [
    (pose(*FREE_A), pose(*FREE_B, frame_id='odom'), 0.0, 'wrong_frame', ['odom', 'map']),
    (pose(*FREE_A), pose(50.0, 1.0), 0.0, 'goal_outside_map', ['outside']),
    (pose(-9.0, 0.0), pose(*FREE_B), 0.0, 'start_outside_map', ['outside']),
    (pose(*FREE_A), pose(math.nan, 1.0), 0.0, 'invalid_request', ['finite']),
    (pose(*FREE_A), pose(*IN_BLOCK), 0.0, 'goal_occupied', ['goal', 'blocked']),
    (pose(*FREE_A), pose(*IN_BOX), 0.0, 'no_path', ['no path']),
    (pose(*FREE_A), pose(*FREE_B), -1.0, 'invalid_request', ['tolerance']),
], ids=['wrong_frame', 'goal_outside', 'start_outside', 'nan', 'occupied', 'no_path',
        'negative_tolerance'])
def test_failures_give_an_empty_plan_a_code_and_a_logged_reason(session, start, goal,
                                                                tolerance, code, words):
    mark = session.log_mark()
    path, diag = session.ros.make_plan(start, goal, tolerance)
    assert len(path.poses) == 0
    assert diag is not None and diag['status'] == code, diag
    for word in words:
        assert word in diag['reason']
    assert diag['_level'] == 1   # WARN: a refused request, not an error state (issue 11)
    assert session.node.wait_for_log(f'no plan ({code})', 5.0, after=mark)


def test_malformed_map_is_refused_and_the_old_map_kept(session):
    mark = session.log_mark()
    inflated_before = session.ros.count('inflated')
    bad = occupancy_msg(np.zeros((10, 10), np.int8), RESOLUTION, ORIGIN, data=b'\x00' * 99)
    session.ros.publish_map(bad)
    assert session.node.wait_for_log('refused map', 10.0, after=mark)
    assert 'keeping the previous map' in session.node.log()[mark:]
    path, diag = session.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
    assert diag['status'] == 'success'
    assert path_xy(path)[:, 0].max() > 4.0     # beyond the 1 m wide bad map
    assert path_segments_clear(path, session.inflated) == []
    assert session.ros.count('inflated') == inflated_before
    # the transient-local publisher now holds the bad map: give it the good one back
    session.ros.publish_map(_map())


def _set(params, **values):
    from rclpy.parameter import Parameter

    result = wait_future(params.set_parameters(
        [Parameter(name, value=value) for name, value in values.items()]))
    return result.results


def _get(params, name):
    from rclpy.parameter import parameter_value_to_python

    values = wait_future(params.get_parameters([name])).values
    return parameter_value_to_python(values[0])


def test_describe_shows_ranges_and_choices(params):
    result = wait_future(params.describe_parameters(['beta', 'ant_count', 'algorithm',
                                                     'map_topic']))
    beta, ants, algorithm, topic = result.descriptors
    assert (beta.floating_point_range[0].from_value,
            beta.floating_point_range[0].to_value) == (0.0, 20.0)
    assert (ants.integer_range[0].from_value, ants.integer_range[0].to_value) == (1, 1000)
    assert 'aaco, aco, astar' in algorithm.additional_constraints
    assert topic.read_only and not beta.read_only
    assert beta.description


@pytest.mark.parametrize('name, value, words', [
    ('beta', -1.0, ['beta']),
    ('beta', 'fast', ['type']),
    ('beta', 5, ['type']),
    ('algorithm', 'dijkstra', ['algorithm', 'aaco']),
    ('q', 0.0, ['q', '> 0']),
    ('tau_base', 40.0, ['tau_astar', 'tau_base']),
    ('map_topic', 'other', ['read-only']),
], ids=['range', 'string', 'integer', 'choice', 'strict', 'cross_field', 'read_only'])
def test_invalid_set_is_refused_with_its_reason_and_changes_nothing(params, name, value,
                                                                    words):
    before = _get(params, name)
    (result,) = _set(params, **{name: value})
    assert not result.successful
    for word in words:
        assert word in result.reason
    assert _get(params, name) == before


def test_valid_set_changes_the_next_plan(session, params):
    from aaco_planner.ros.conversions import grid_from_occupancy_grid

    try:
        (result,) = _set(params, algorithm='astar')
        assert result.successful, result.reason
        _, diag = session.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
        assert diag['algorithm'] == 'astar' and diag['iterations_run'] == '0'
        # No colony; the last plan to this goal (kept: the map did not change) may still win.
        assert diag['source'] in ('astar', 'last_plan')

        count = session.ros.count('inflated')
        (result,) = _set(params, robot_radius=0.35)
        assert result.successful, result.reason
        assert session.ros.wait_until(lambda: session.ros.count('inflated') > count, 15.0)
        wider = session.ros.inflated[-1]
        assert (grid_from_occupancy_grid(wider).blocked.sum()
                > grid_from_occupancy_grid(session.inflated).blocked.sum())
        path, diag = session.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
        assert diag['status'] == 'success', diag
        assert path_segments_clear(path, wider) == []
        # 0.35 m from the gap's lower edge (the wall ends at y = 1.0 m)
        assert path_xy(path)[:, 1].max() >= 1.0 + 0.35 - RESOLUTION
    finally:
        count = session.ros.count('inflated')
        _set(params, algorithm='aaco', robot_radius=RADIUS)
        session.ros.wait_until(lambda: session.ros.count('inflated') > count, 15.0)


@pytest.mark.parametrize('args, words', [
    (['-p', 'beta:=-3.0'], ['beta', 'out of range']),
    (['-p', 'beta:=5'], ['beta', 'write a double']),
    (['-p', 'algorithm:=dijkstra'], ['algorithm', 'aaco']),
    (['-p', 'tau_base:=20.0', '-p', 'tau_astar:=10.0'], ['tau_astar', 'tau_base']),
], ids=['range', 'integer_for_double', 'choice', 'cross_field'])
def test_bad_start_up_parameter_exits_with_a_clear_error(tmp_path, args, words):
    proc = PlannerProcess(tmp_path / 'bad.log', fresh_domain_id(),
                          extra_args=['--ros-args'] + args)
    try:
        code = proc.proc.wait(timeout=30)
    finally:
        proc.stop()
    log = proc.log()
    assert code == 1, log
    assert 'refusing to start' in log
    for word in words:
        assert word in log
    assert 'Traceback' not in log


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_fresh_node_has_no_map_and_stops_cleanly(tmp_path, sig):
    sess = Session(tmp_path / 'fresh.log', {'seed': 1})
    try:
        path, diag = sess.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
        assert len(path.poses) == 0 and diag['status'] == 'no_map'
    finally:
        code = sess.node.stop(sig)
        sess.ros.close()
    assert code == 0, sess.node.log()
    assert 'Traceback' not in sess.node.log()


def test_the_clearance_check_catches_a_path_through_the_wall(session):
    from nav_msgs.msg import Path

    through = Path()
    through.poses = [pose(1.5, -1.85), pose(2.5, -1.85)]   # across the wall at x = 2.0..2.1 m
    assert path_segments_clear(through, session.inflated)
    beside = Path()
    beside.poses = [pose(1.5, -1.85), pose(1.75, -1.85)]  # stops short of its inflation
    assert path_segments_clear(beside, session.inflated) == []


def test_publish_pheromone_sends_the_last_plans_pheromone(session, params):
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy

    received = []
    session.ros.node.create_subscription(
        OccupancyGrid, 'pheromone_map', received.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    _, diag = session.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
    time.sleep(0.5)
    assert received == []          # off by default
    try:
        (result,) = _set(params, publish_pheromone=True)
        assert result.successful, result.reason
        # The other way round: a replan to the same goal may reuse its state and run no
        # colony (replan_iterations 0), and so have no pheromone to publish.
        _, diag = session.ros.make_plan(pose(*FREE_B), pose(*FREE_A))
        assert diag['status'] == 'success'
        assert session.ros.wait_until(lambda: bool(received), 10.0)
    finally:
        _set(params, publish_pheromone=False)
    msg = received[-1]
    values = np.frombuffer(msg.data, np.int8)
    assert (msg.info.width, msg.info.height) == (60, 40)
    assert values.min() >= 0 and values.max() == 100
    assert msg.header.frame_id == 'map'


def test_core_cells_are_labelled_with_row_col_and_metres():
    from aaco_planner.core.grid import GridMap
    from aaco_planner.ros.requests import _label_cells

    grid = GridMap(np.zeros((500, 300), dtype=bool), 0.01, origin_x_m=1.155, origin_y_m=-5.95)
    text = _label_cells('start moved to free cell (444, 205); no path from cell (row 1, col 2)',
                        grid)
    assert 'cell (row 444, col 205) at (x 3.21, y -1.50) m' in text
    assert 'cell (row 1, col 2) at (x 1.18, y -5.9' in text  # -5.935: rounding either way


def test_the_node_prepares_its_map_with_the_shared_planning_grid(monkeypatch):
    # Issue 10: the node and aaco_plan prepare a map with one core function, so they
    # cannot drift.  _build_map_state uses nothing of the node, so no node is started.
    from aaco_planner.core.inflation import planning_grid
    from aaco_planner.ros import planner_node
    from aaco_planner.ros import requests
    from aaco_planner.ros.parameters import settings_from_values

    calls = []

    def spy(*args):
        calls.append(args)
        return planning_grid(*args)

    monkeypatch.setattr(requests, 'planning_grid', spy)
    settings = settings_from_values({'robot_radius': RADIUS, 'inflation_radius': 0.5,
                                     'cost_scaling_factor': 2.0, 'cost_weight': 3.0})
    state = planner_node.AacoPlannerNode._build_map_state(None, _map(), settings)
    assert len(calls) == 1 and calls[0][1:] == (RADIUS, 0.5, 2.0)
    expected = planning_grid(state.original, RADIUS, 0.5, 2.0)
    np.testing.assert_array_equal(state.inflated.blocked, expected.blocked)
    np.testing.assert_array_equal(state.inflated.cost, expected.cost)
    assert state.inflated.cost.max() > 0.0 and state.original.cost is None
    assert state.planner.raw_grid is state.original
