"""
Bad maps sent to the running planner node (issue 6, item 2).

One node per module (real DDS, subprocess, own ROS_DOMAIN_ID).  A good map
goes first; then every malformed map must be refused with a named reason in
the node's log, the previous map must stay in use (no new ``inflated_map``,
``make_plan`` still plans on the old map) and the node must keep answering.
The old map is open; every bad map carries a wall between the request's start
and goal, so a plan made on a bad map would have to bend around it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from reliability_ros import blocked_of  # noqa: E402
from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_is_clear_on  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import Session  # noqa: E402
from reliability_ros import vm_kib  # noqa: E402

pytestmark = pytest.mark.ros

SIZE = 50  # cells, at 0.1 m: a 5 m x 5 m map
RES = 0.1
START = (0.5, 2.55)
GOAL = (4.5, 2.55)


def walled() -> np.ndarray:
    """Return a map with a wall across x = 2.5 m except a gap at the top."""
    values = np.zeros((SIZE, SIZE), dtype=np.int8)
    values[:SIZE - 8, SIZE // 2] = 100
    return values


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    log = tmp_path_factory.mktemp('maps') / 'planner.log'
    with Session(log, {'seed': 3, 'algorithm': 'astar'}) as sess:
        sess.good_inflated = sess.ros.publish_and_wait_inflated(
            occupancy_msg(np.zeros((SIZE, SIZE), dtype=np.int8), RES))
        yield sess


def _bad_maps():
    ok = walled()
    cases = [
        ('data_too_short', dict(data=ok.tobytes()[:-1]), 'map data has 2499 values'),
        ('data_too_long', dict(data=ok.tobytes() + b'\0'), 'map data has 2501 values'),
        ('data_empty', dict(data=b''), 'map data has 0 values'),
        ('width_zero', dict(width=0, data=b''), 'map size must be > 0'),
        ('height_zero', dict(height=0, data=b''), 'map size must be > 0'),
        ('width_zero_with_data', dict(width=0), 'map size must be > 0'),
        ('resolution_zero', dict(resolution_m=0.0), 'resolution must be finite and > 0'),
        ('resolution_negative', dict(resolution_m=-0.1), 'resolution must be finite and > 0'),
        ('resolution_nan', dict(resolution_m=math.nan), 'resolution must be finite and > 0'),
        ('resolution_inf', dict(resolution_m=math.inf), 'resolution must be finite and > 0'),
        ('origin_x_nan', dict(origin_xy=(math.nan, 0.0)), 'origin must be finite'),
        ('origin_y_inf', dict(origin_xy=(0.0, -math.inf)), 'origin must be finite'),
        ('origin_rotated', dict(quaternion=(0.0, 0.0, math.sin(0.15), math.cos(0.15))),
         'rotated maps are not supported'),
        ('origin_rotated_half_turn', dict(quaternion=(0.0, 0.0, 1.0, 0.0)),
         'rotated maps are not supported'),
        ('origin_quaternion_not_normalised', dict(quaternion=(0.0, 0.0, 0.0, 2.0)),
         'not normalised'),
        ('origin_quaternion_zero', dict(quaternion=(0.0, 0.0, 0.0, 0.0)), 'not normalised'),
        ('origin_quaternion_nan', dict(quaternion=(0.0, 0.0, math.nan, 1.0)),
         'quaternion must be finite'),
        ('origin_roll', dict(quaternion=(1.0, 0.0, 0.0, 0.0)), 'roll or pitch'),
    ]
    for name, value in (('value_101', 101), ('value_minus_2', -2), ('value_127', 127),
                        ('value_minus_128', -128)):
        values = ok.copy()
        values[3, 7] = value
        cases.append((name, dict(values=values), 'occupancy values must be -1'))
    return cases


BAD_MAPS = _bad_maps()


def _straight_plan_on_old_map(session) -> None:
    path, diag = session.ros.make_plan(pose(*START), pose(*GOAL), timeout_s=15.0)
    assert len(path.poses) > 0, diag
    assert diag is not None and diag['status'] == 'success'
    xy = path_xy(path)
    # The old map is open: the path runs straight along y = 2.55; on the walled
    # map it would have to climb to the gap at y >= 4.2.
    assert np.allclose(xy[:, 1], START[1], atol=1e-6), xy
    assert path_is_clear_on(path, session.good_inflated)


def _send_bad(session, msg, reason_fragment: str) -> str:
    inflated_before = session.ros.count('inflated')
    mark = session.log_mark()
    session.ros.publish_map(msg)
    assert session.node.wait_for_log('refused map', 10.0, after=mark), \
        session.node.log()[mark:]
    new_log = session.node.log()[mark:]
    refusal = next(line for line in new_log.splitlines() if 'refused map' in line)
    assert reason_fragment in refusal, refusal
    assert 'keeping the previous map' in refusal
    assert 'Traceback' not in new_log
    # The refusal is the whole reaction: no inflated_map replaces the old one.
    assert not session.ros.wait_until(lambda: session.ros.count('inflated') > inflated_before,
                                      0.3)
    return refusal


@pytest.mark.parametrize('name,overrides,reason', BAD_MAPS, ids=[c[0] for c in BAD_MAPS])
def test_bad_map_is_refused_and_old_map_kept(session, name, overrides, reason):
    overrides = dict(overrides)
    values = overrides.pop('values', walled())
    overrides.setdefault('resolution_m', RES)
    msg = occupancy_msg(values, **overrides)
    _send_bad(session, msg, reason)
    assert session.node.alive()
    _straight_plan_on_old_map(session)


@pytest.mark.parametrize('width,height,data_len', [
    (100_000, 100_000, 16),     # 1e10 cells: over max_map_cells
    (2**32 - 1, 2**32 - 1, 16),  # the largest header uint32 allows
    (8_000, 8_000, 16),          # exactly max_map_cells, but the data is missing
])
def test_huge_header_refused_before_allocation(session, width, height, data_len):
    pid = session.node.pid
    rss_before = vm_kib(pid, 'VmRSS')
    peak_before = vm_kib(pid, 'VmHWM')
    msg = occupancy_msg(np.zeros((1, 1), dtype=np.int8), RES, width=width, height=height,
                        data=bytes(data_len))
    fragment = ('map data has 16 values' if width * height <= 64_000_000
                else 'exceeds max_map_cells')
    refusal = _send_bad(session, msg, fragment)
    assert str(width) in refusal
    rss_after = vm_kib(pid, 'VmRSS')
    peak_after = vm_kib(pid, 'VmHWM')
    # Anything of the claimed size would be >= 64 MB (one byte per cell).
    assert rss_after - rss_before < 20_000, (rss_before, rss_after)
    assert peak_after - peak_before < 20_000, (peak_before, peak_after)
    _straight_plan_on_old_map(session)


def test_unknown_cells_are_not_bad_values(session):
    """-1 is a legal value (unknown): such a map is accepted and replaces the old one."""
    values = np.zeros((SIZE, SIZE), dtype=np.int8)
    values[10:20, 10:20] = -1
    inflated = session.ros.publish_and_wait_inflated(occupancy_msg(values, RES))
    assert blocked_of(inflated)[15, 15]  # allow_unknown is false: unknown is blocked
    session.good_inflated = inflated
    _straight_plan_on_old_map(session)


def test_unchanged_map_is_republished_without_rebuilding(session):
    """A map sent again unchanged (a new stamp) keeps the grid; one changed cell rebuilds it."""
    open_map = np.zeros((SIZE, SIZE), dtype=np.int8)
    session.good_inflated = session.ros.publish_and_wait_inflated(occupancy_msg(open_map, RES))
    mark = session.log_mark()
    again = session.ros.publish_and_wait_inflated(occupancy_msg(open_map, RES))
    assert session.node.wait_for_log('received an unchanged map', 10.0, after=mark)
    assert 'received map' not in session.node.log()[mark:]
    np.testing.assert_array_equal(blocked_of(again), blocked_of(session.good_inflated))
    changed = open_map.copy()
    changed[5, 5] = 100
    mark = session.log_mark()
    inflated = session.ros.publish_and_wait_inflated(occupancy_msg(changed, RES))
    assert session.node.wait_for_log('received map', 10.0, after=mark)
    assert blocked_of(inflated)[5, 5] and not blocked_of(session.good_inflated)[5, 5]
    session.good_inflated = session.ros.publish_and_wait_inflated(occupancy_msg(open_map, RES))
    _straight_plan_on_old_map(session)


def test_valid_map_after_bad_ones_replaces_the_map(session):
    """The node is not stuck after refusals: a good new map is taken and planned on."""
    _send_bad(session, occupancy_msg(walled(), -1.0), 'resolution')
    inflated = session.ros.publish_and_wait_inflated(occupancy_msg(walled(), RES))
    path, diag = session.ros.make_plan(pose(*START), pose(*GOAL), timeout_s=15.0)
    assert len(path.poses) > 0, diag
    assert path_is_clear_on(path, inflated)
    assert path_xy(path)[:, 1].max() > 4.1  # it goes through the gap at the top
    # Restore the open map for any later test.
    session.good_inflated = session.ros.publish_and_wait_inflated(
        occupancy_msg(np.zeros((SIZE, SIZE), dtype=np.int8), RES))
    assert session.node.alive()
