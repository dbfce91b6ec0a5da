"""
Tours through the node over real DDS: stops on ``tour_stops``, the Path on ``plan``.

The node runs in a subprocess on its own ROS_DOMAIN_ID (as in test_planner_node.py),
on the same map: 0.1 m cells, x -1..5 m, y -2..2 m, a wall with a gap at the top, a
1.5 x 2 m block and a closed box.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from ros_helpers import occupancy_msg  # noqa: E402
from ros_helpers import path_segments_clear  # noqa: E402
from ros_helpers import path_xy  # noqa: E402
from ros_helpers import pose  # noqa: E402
from ros_helpers import Session  # noqa: E402
from ros_helpers import TopicSide  # noqa: E402

pytestmark = pytest.mark.ros

RESOLUTION = 0.1
ORIGIN = (-1.0, -2.0)
START = (-0.6, -1.8)
STOPS = [(4.5, 1.5), (-0.5, 1.5), (2.5, -1.6), (4.6, -0.2)]
IN_BLOCK = (0.75, -0.45)
IN_BOX = (3.55, -1.35)
PARAMS = {'seed': 1, 'ant_count': 10, 'max_iterations': 10, 'stagnation_limit': 5,
          'robot_radius': 0.2}


def _map():
    v = np.zeros((40, 60), dtype=np.int8)
    v[0:30, 30] = 100                       # wall, gap at the top (rows 30..39)
    v[5:25, 10:25] = 100                    # block
    v[2, 40:52] = v[11, 40:52] = 100        # closed box
    v[2:12, 40] = v[2:12, 51] = 100
    return occupancy_msg(v, RESOLUTION, ORIGIN)


class TourSide:
    """The stops publisher and the visiting-order recorder on the test node."""

    def __init__(self, node) -> None:
        from geometry_msgs.msg import PoseArray
        from rclpy.qos import DurabilityPolicy
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy

        self.orders: list = []
        self.stops_pub = node.create_publisher(PoseArray, 'tour_stops', 10)
        self.order_sub = node.create_subscription(
            PoseArray, 'tour_order', self.orders.append,
            QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def wait_matched(self, timeout_s: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.stops_pub.get_subscription_count() > 0 \
                    and self.order_sub.get_publisher_count() > 0:
                return True
            time.sleep(0.02)
        return False

    def publish(self, stops, frame_id: str = 'map') -> None:
        from geometry_msgs.msg import PoseArray

        msg = PoseArray()
        msg.header.frame_id = frame_id
        msg.poses = [pose(x, y).pose for x, y in stops]
        self.stops_pub.publish(msg)


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    log = tmp_path_factory.mktemp('tours_ros') / 'planner.log'
    with Session(log, PARAMS) as sess:
        sess.inflated = sess.ros.publish_and_wait_inflated(_map())
        sess.topics = TopicSide(sess.ros.node)
        sess.tours = TourSide(sess.ros.node)
        assert sess.topics.wait_matched() and sess.tours.wait_matched()
        sess.topics.publish_start(pose(*START))
        time.sleep(0.3)  # the start pose and the stops go through different callback groups
        yield sess


def _tour(session, stops, frame_id: str = 'map'):
    """Publish ``stops``; return (path, visiting-order PoseArray, diagnostics of the tour)."""
    ros, topics, tours = session.ros, session.topics, session.tours
    plans, orders, diags = len(topics.plans), len(tours.orders), ros.count('diagnostics')
    tours.publish(stops, frame_id)
    assert ros.wait_until(lambda: len(topics.plans) > plans and len(tours.orders) > orders
                          and ros.count('diagnostics') > diags, 30.0)
    with ros.lock:
        tour_diags = [d for d in ros.diagnostics[diags:] if d['request'] == 'tour']
    assert len(tour_diags) == 1, tour_diags
    return topics.plans[-1], tours.orders[-1], tour_diags[0]


def test_a_tour_passes_every_stop_in_the_published_order(session):
    path, order, diag = _tour(session, STOPS)
    assert diag['status'] == 'success', diag
    assert diag['_level'] == 0
    visit = [int(k) for k in diag['order'].split()]
    assert sorted(visit) == [0, 1, 2, 3]
    assert diag['order_exact'] == 'true' and diag['order_method'] == 'held_karp'
    assert diag['stops'] == '4'
    for key in ('time_fields_s', 'time_order_s', 'time_legs_s', 'planning_time_s'):
        assert float(diag[key]) >= 0.0
    # The order topic: the stops as received, in visiting order, in the map frame.
    assert order.header.frame_id == 'map'
    ordered = [(p.position.x, p.position.y) for p in order.poses]
    assert ordered == [STOPS[k] for k in visit]
    # The Path: from the start through every stop in that order, clear of the inflation.
    xy = path_xy(path)
    np.testing.assert_allclose(xy[0], START, atol=1e-9)
    np.testing.assert_allclose(xy[-1], ordered[-1], atol=1e-9)
    nearest = [int(np.argmin(np.hypot(*(xy - stop).T))) for stop in ordered]
    for index, stop in zip(nearest, ordered):
        assert np.hypot(*(xy[index] - stop)) < 1e-6
    assert nearest == sorted(nearest)
    assert path_segments_clear(path, session.inflated) == []
    assert float(diag['length_m']) == pytest.approx(
        float(np.hypot(*np.diff(xy, axis=0).T).sum()), rel=1e-6)


def test_the_node_and_the_core_request_path_give_the_same_tour(session):
    from aaco_planner.core.parameters import default_values
    from aaco_planner.core.request import plan_tour_request, prepare_map
    from aaco_planner.core.settings import settings_from_values
    from aaco_planner.ros.conversions import grid_from_occupancy_grid

    settings = settings_from_values({**default_values(), **PARAMS})
    prepared = prepare_map(grid_from_occupancy_grid(_map()),
                           robot_radius_m=settings.robot_radius_m, config=settings.config)
    expected = plan_tour_request(prepared, START, STOPS, settings.config,
                                 max_stops=settings.max_tour_stops)
    path, order, diag = _tour(session, STOPS)
    assert [int(k) for k in diag['order'].split()] == list(expected.order)
    assert float(diag['length_m']) == pytest.approx(expected.length_m, abs=1e-5)
    xy = path_xy(path)
    for point in expected.points_xy:  # every vertex of the polyline is a pose of the Path
        assert np.hypot(*(xy - point).T).min() < 1e-9


def test_every_bad_stop_is_named_in_the_reason(session):
    mark = session.log_mark()
    path, order, diag = _tour(session, [(50.0, 1.0), STOPS[0], IN_BLOCK])
    assert diag['status'] == 'stop_outside_map', diag
    assert diag['_level'] == 1
    assert 'stop 0 (50.000, 1.000) m is outside the map' in diag['reason']
    assert 'stop 2 (0.750, -0.450) m is blocked' in diag['reason']
    assert 'stop 1' not in diag['reason']
    assert len(path.poses) == 0 and len(order.poses) == 0
    assert session.node.wait_for_log('no tour (stop_outside_map)', 5.0, after=mark)


@pytest.mark.parametrize('stops, frame, code, words', [
    ([STOPS[0], IN_BOX], 'map', 'stop_unreachable', ['stop 1', 'cannot be reached']),
    ([STOPS[0]], 'odom', 'wrong_frame', ['odom', 'map']),
    ([], 'map', 'invalid_request', ['at least one stop']),
    ([(float('nan'), 1.0)], 'map', 'invalid_request', ['stop 0', 'finite']),
], ids=['unreachable', 'wrong_frame', 'no_stops', 'nan'])
def test_failures_give_an_empty_plan_and_a_code(session, stops, frame, code, words):
    path, order, diag = _tour(session, stops, frame)
    assert diag['status'] == code, diag
    for word in words:
        assert word in diag['reason']
    assert len(path.poses) == 0 and len(order.poses) == 0


def test_the_stop_cap_and_the_exact_limit_are_parameters(session):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from ros_helpers import wait_future

    client = AsyncParameterClient(session.ros.node, 'aaco_planner')
    assert client.wait_for_services(20.0)

    def set_values(**values):
        results = wait_future(client.set_parameters(
            [Parameter(name, value=value) for name, value in values.items()]), 10.0)
        assert all(r.successful for r in results.results), results

    set_values(max_tour_stops=3)
    try:
        _, _, diag = _tour(session, STOPS)
        assert diag['status'] == 'too_many_stops'
        assert 'max_tour_stops = 3' in diag['reason']
    finally:
        set_values(max_tour_stops=100)
    set_values(tour_exact_limit=2)
    try:
        path, order, diag = _tour(session, STOPS)
        assert diag['status'] == 'success'
        assert diag['order_method'] == 'colony' and diag['order_exact'] == 'false'
        assert len(order.poses) == 4
    finally:
        set_values(tour_exact_limit=12)


def test_a_newer_tour_supersedes_a_queued_one(session):
    """Several tours at once: the older ones are answered superseded, the newest is planned."""
    ros, tours = session.ros, session.tours
    diags = ros.count('diagnostics')
    many = [STOPS, STOPS[::-1], STOPS[1:], STOPS[:3]]
    for stops in many:
        tours.publish(stops)
    assert ros.wait_until(lambda: sum(d['request'] == 'tour' for d in ros.diagnostics[diags:])
                          >= len(many), 30.0)
    with ros.lock:
        codes = [d['status'] for d in ros.diagnostics[diags:] if d['request'] == 'tour']
    assert codes[-1] == 'success'
    assert codes.count('superseded') >= 1, codes
    # The last published order is the newest tour's: three stops.
    assert ros.wait_until(lambda: len(tours.orders[-1].poses) == 3, 5.0)
