"""
Bad ``make_plan`` requests to the running planner node (issue 6, item 3).

Every bad request must get an empty plan and its own reason, in the node's
log and on ``/diagnostics`` (status = the failure code, level WARN); none
may crash the node, and a good request must still be served afterwards.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_is_clear_on  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import Session  # noqa: E402

pytestmark = pytest.mark.ros

RES = 0.1
NAN, INF = math.nan, math.inf
FREE_A = (0.5, 0.5)
FREE_B = (5.5, 5.5)
IN_BLOCK = (4.0, 1.5)     # centre of a 2 m x 2 m obstacle: 1.3 m from free after inflation
IN_ENCLOSURE = (1.3, 4.75)  # inside a closed box: free, but unreachable


def request_map() -> np.ndarray:
    """Return the 6 m x 6 m test map: a solid block and a closed box."""
    values = np.zeros((60, 60), dtype=np.int8)
    values[5:25, 30:50] = 100        # x 3..5 m, y 0.5..2.5 m
    values[38, 3:23] = 100           # the box: y 3.8..5.7 m, x 0.3..2.2 m
    values[57, 3:23] = 100
    values[38:58, 3] = 100
    values[38:58, 22] = 100
    return values


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    log = tmp_path_factory.mktemp('requests') / 'planner.log'
    with Session(log, {'seed': 5}) as sess:
        sess.inflated = sess.ros.publish_and_wait_inflated(occupancy_msg(request_map(), RES))
        yield sess


@pytest.fixture(scope='module')
def mapless(tmp_path_factory):
    """Return a node that never receives a map (it listens on an unused topic)."""
    log = tmp_path_factory.mktemp('requests_nomap') / 'planner.log'
    with Session(log, {'map_topic': 'no_map_here'}) as sess:
        yield sess


def _refused(session, start, goal, tolerance=0.0):
    mark = session.log_mark()
    path, diag = session.ros.make_plan(start, goal, tolerance, timeout_s=20.0)
    assert len(path.poses) == 0, path_xy(path)
    assert diag is not None, 'no /diagnostics after the request'
    assert diag['_level'] == 1  # WARN: a refused request, not an error state (issue 11)
    assert diag['poses'] == '0'
    assert diag['reason'] and diag['_message'] == diag['reason']
    line = f"make_plan: no plan ({diag['status']}): {diag['reason']}"
    assert session.node.wait_for_log(line, 5.0, after=mark), session.node.log()[mark:]
    assert 'Traceback' not in session.node.log()[mark:]
    assert session.node.alive()
    return diag


# name, start, goal, tolerance, expected code, words the reason must contain
BAD_REQUESTS = [
    ('start_x_nan', pose(NAN, 0.5), pose(*FREE_B), 0.0, 'invalid_request',
     ['start', 'finite']),
    ('start_y_inf', pose(0.5, INF), pose(*FREE_B), 0.0, 'invalid_request', ['start', 'finite']),
    ('goal_x_minus_inf', pose(*FREE_A), pose(-INF, 1.0), 0.0, 'invalid_request',
     ['goal', 'finite']),
    ('goal_y_nan', pose(*FREE_A), pose(1.0, NAN), 0.0, 'invalid_request', ['goal', 'finite']),
    ('goal_quaternion_not_normalised', pose(*FREE_A),
     pose(*FREE_B, quaternion=(0.0, 0.0, 0.0, 2.0)), 0.0, 'invalid_request',
     ['goal', 'normalised']),
    ('goal_quaternion_nan', pose(*FREE_A), pose(*FREE_B, quaternion=(0.0, 0.0, NAN, 1.0)),
     0.0, 'invalid_request', ['goal', 'finite']),
    ('goal_quaternion_roll', pose(*FREE_A), pose(*FREE_B, quaternion=(1.0, 0.0, 0.0, 0.0)),
     0.0, 'invalid_request', ['goal', 'roll or pitch']),
    ('goal_wrong_frame', pose(*FREE_A), pose(*FREE_B, frame_id='odom'), 0.0, 'wrong_frame',
     ['goal', "'odom'", "'map'"]),
    ('start_wrong_frame', pose(*FREE_A, frame_id='base_link'), pose(*FREE_B), 0.0,
     'wrong_frame', ['start', "'base_link'"]),
    ('start_outside', pose(-1.0, 1.0), pose(*FREE_B), 0.0, 'start_outside_map',
     ['start', 'outside']),
    ('goal_outside', pose(*FREE_A), pose(10.0, 1.0), 0.0, 'goal_outside_map',
     ['goal', 'outside']),
    ('goal_just_past_far_edge', pose(*FREE_A), pose(6.001, 1.0), 0.0, 'goal_outside_map',
     ['goal', 'outside']),
    ('start_occupied', pose(*IN_BLOCK), pose(*FREE_B), 0.0, 'start_occupied',
     ['start', 'blocked']),
    ('goal_occupied', pose(*FREE_A), pose(*IN_BLOCK), 0.0, 'goal_occupied',
     ['goal', 'blocked']),
    ('goal_occupied_beyond_tolerance', pose(*FREE_A), pose(*IN_BLOCK), 0.8, 'goal_occupied',
     ['goal', '0.8']),
    ('goal_unreachable', pose(*FREE_A), pose(*IN_ENCLOSURE), 0.0, 'no_path', ['no path']),
    ('tolerance_negative', pose(*FREE_A), pose(*FREE_B), -0.1, 'invalid_request',
     ['tolerance']),
    ('tolerance_nan', pose(*FREE_A), pose(*FREE_B), NAN, 'invalid_request', ['tolerance']),
    ('start_from_latest_pose_none_received', pose(0.0, 0.0, frame_id=''), pose(*FREE_B), 0.0,
     'no_start', ['start pose']),
]


@pytest.mark.parametrize('name,start,goal,tolerance,code,words', BAD_REQUESTS,
                         ids=[r[0] for r in BAD_REQUESTS])
def test_bad_request_gets_empty_plan_and_reason(session, name, start, goal, tolerance, code,
                                                words):
    diag = _refused(session, start, goal, tolerance)
    assert diag['status'] == code, diag
    for word in words:
        assert word in diag['reason'], (word, diag['reason'])


def test_reasons_are_distinct(session):
    """Every kind of bad request is told apart: by its code, and within a code by its text."""
    reasons = {}
    for name, start, goal, tolerance, _, _ in BAD_REQUESTS:
        diag = _refused(session, start, goal, tolerance)
        reasons[name] = (diag['status'], diag['reason'])
    codes = {code for code, _ in reasons.values()}
    assert codes == {'invalid_request', 'wrong_frame', 'start_outside_map', 'goal_outside_map',
                     'start_occupied', 'goal_occupied', 'no_path', 'no_start'}
    texts = [text for _, text in reasons.values()]
    assert len(set(texts)) == len(texts), reasons


@pytest.mark.parametrize('quaternion', [(0.0, 0.0, 0.0, 2.0), (0.0, 0.0, NAN, 1.0)],
                         ids=['not_normalised', 'nan'])
def test_start_quaternion_is_checked(session, quaternion):
    diag = _refused(session, pose(*FREE_A, quaternion=quaternion), pose(*FREE_B))
    assert diag['status'] == 'invalid_request'
    assert 'start' in diag['reason']


def test_no_map_yet(mapless):
    diag = _refused(mapless, pose(*FREE_A), pose(*FREE_B))
    assert diag['status'] == 'no_map'
    assert 'no map' in diag['reason'] and 'no_map_here' in diag['reason']


def test_occupied_goal_within_tolerance_is_moved(session):
    """Control for goal_occupied: a tolerance that reaches free space gives a plan."""
    path, diag = session.ros.make_plan(pose(*FREE_A), pose(*IN_BLOCK), 2.0)
    assert len(path.poses) > 0, diag
    assert 'goal moved' in diag['reason']
    assert path_is_clear_on(path, session.inflated)


def test_start_equals_goal(session):
    """Start = goal is refused with its own reason (issue 6); nearby points still plan."""
    path, diag = session.ros.make_plan(pose(*FREE_B), pose(*FREE_B, yaw=1.0))
    assert len(path.poses) == 0
    assert diag['status'] == 'start_equals_goal'
    assert 'same point' in diag['reason'] and 'nothing to plan' in diag['reason']
    # Two different points in one free cell: a straight two-pose path between them.
    near = (FREE_B[0] + 0.01, FREE_B[1])
    path, diag = session.ros.make_plan(pose(*FREE_B), pose(*near))
    assert diag['status'] == 'success', diag
    assert 'same free cell' in diag['reason']
    assert np.allclose(path_xy(path)[[0, -1]], [FREE_B, near])


def test_bad_goal_on_goal_topic_and_bad_initial_pose(session):
    """The topic interface survives bad input too and answers with an empty Path."""
    from geometry_msgs.msg import PoseStamped
    from geometry_msgs.msg import PoseWithCovarianceStamped

    node = session.ros.node
    goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
    start_pub = node.create_publisher(PoseWithCovarianceStamped, 'initialpose', 10)
    try:
        assert session.ros.wait_until(lambda: goal_pub.get_subscription_count() > 0
                                      and start_pub.get_subscription_count() > 0, 10.0)
        start = PoseWithCovarianceStamped()
        start.header.frame_id = 'map'
        start.pose.pose.position.x = NAN
        start.pose.pose.orientation.w = 1.0
        start_pub.publish(start)
        assert session.node.wait_for_log('start pose (nan', 5.0)
        before = session.ros.count('diagnostics')
        mark = session.log_mark()
        goal_pub.publish(pose(*FREE_B))
        assert session.node.wait_for_log('goal_pose: no plan (invalid_request)', 10.0,
                                         after=mark), session.node.log()[mark:]
        assert session.ros.wait_until(lambda: session.ros.count('diagnostics') > before, 5.0)
        bad = pose(INF, 1.0)
        goal_pub.publish(bad)
        assert session.node.wait_for_log('goal position must be finite', 10.0, after=mark)
    finally:
        node.destroy_publisher(goal_pub)
        node.destroy_publisher(start_pub)
    assert session.node.alive()


def test_node_still_serves_after_bad_requests(session):
    path, diag = session.ros.make_plan(pose(*FREE_A), pose(*FREE_B))
    assert len(path.poses) > 0, diag
    assert diag['status'] in ('success', 'timeout')
    assert path_is_clear_on(path, session.inflated)
    xy = path_xy(path)
    assert np.allclose(xy[0], FREE_A) and np.allclose(xy[-1], FREE_B)
    assert 'Traceback' not in session.node.log()
