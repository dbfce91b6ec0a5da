"""
The two front ends give one input one answer (issue 24): ``aaco_plan --json`` and ``make_plan``.

Both answer through :mod:`aaco_planner.core.request`.  The same map (a
map_server file for ``aaco_plan``, the same cells as an ``OccupancyGrid`` for
the node) and the same parameter file (the node's YAML, given to both, so
neither front end's own defaults count) go in; the codes, the reasons and the
polylines (to 1e-9 m) must be equal.  ``path_resolution`` is 100 m, so the
node's Path has exactly the polyline's points as poses.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from aaco_planner import cli  # noqa: E402
from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import Session  # noqa: E402

pytestmark = pytest.mark.ros

#: 0.02 m cells: the 6 m x 6 m map has 300 x 300 cells, which need more than the least
#: memory budget (1 MiB) a node accepts.
RES = 0.02
SIZE = 300
ORIGIN = (-1.0, 2.0)
PARAMETERS = {
    'seed': 7, 'robot_radius': 0.2, 'ant_count': 10, 'max_iterations': 20,
    'goal_tolerance': 0.5, 'start_escape': 0.5,
    # Generous: a busy machine must not turn a plan into a timeout on one side only.
    'max_planning_time': 60.0,
    # The node's own: every polyline point a pose, no replan reuse between the requests.
    'path_resolution': 100.0, 'replan_cache_mb': 0.0,
}


def occupancy() -> np.ndarray:
    """Return the 6 m x 6 m map (rows = y up): a solid block and a closed box."""
    values = np.zeros((SIZE, SIZE), dtype=np.int8)

    def block(x0_m, x1_m, y0_m, y1_m):  # from the map's corner [m]
        values[round(y0_m / RES):round(y1_m / RES), round(x0_m / RES):round(x1_m / RES)] = 100

    block(3.0, 5.0, 0.5, 2.5)
    for x0_m, x1_m, y0_m, y1_m in ((0.3, 2.3, 3.8, 3.9), (0.3, 2.3, 5.7, 5.8),
                                   (0.3, 0.4, 3.8, 5.8), (2.2, 2.3, 3.8, 5.8)):
        block(x0_m, x1_m, y0_m, y1_m)
    return values


def world(x_m: float, y_m: float) -> tuple[float, float]:
    """Return the world point ``(x, y)`` [m] from the map's corner."""
    return (ORIGIN[0] + x_m, ORIGIN[1] + y_m)


FREE_A = world(0.561, 0.527)
FREE_B = world(5.571, 1.523)     # behind the block: the path goes round it
IN_BLOCK = world(4.05, 1.55)      # 0.95 m from free space: beyond start_escape, goal_tolerance
IN_BOX = world(1.25, 4.75)        # free, but inside the closed box: no path


def write_map(folder) -> str:
    """Write occupancy() as a map_server map (black = occupied, image top = largest y)."""
    values = occupancy()
    pixels = np.where(values[::-1] == 100, 0, 254).astype(np.uint8)
    (folder / 'rooms.pgm').write_bytes(f'P5\n{SIZE} {SIZE}\n255\n'.encode() + pixels.tobytes())
    path = folder / 'rooms.yaml'
    path.write_text(f'image: rooms.pgm\nresolution: {RES}\norigin: [{ORIGIN[0]}, {ORIGIN[1]}, '
                    '0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n')
    return str(path)


def write_parameters(folder, **extra) -> str:
    """Write the node's parameter YAML with PARAMETERS (and ``extra``)."""
    lines = ''.join(f'    {name}: {json.dumps(value)}\n'
                    for name, value in {**PARAMETERS, **extra}.items())
    path = folder / f'params_{len(extra)}.yaml'
    path.write_text(f'/aaco_planner:\n  ros__parameters:\n{lines}')
    return str(path)


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp('front_ends')
    return folder, write_map(folder), write_parameters(folder)


@pytest.fixture(scope='module')
def session(files):
    folder, _, params_file = files
    with Session(folder / 'planner.log', extra_args=['--ros-args', '--params-file',
                                                     params_file]) as sess:
        msg = occupancy_msg(occupancy(), RES, origin_xy=ORIGIN)
        sess.inflated = sess.ros.publish_and_wait_inflated(msg)
        yield sess


def aaco_plan(capsys, map_file, params_file, start, goal, *extra) -> tuple[int, dict]:
    """Run ``aaco_plan --json`` in-process; return the exit status and the JSON answer."""
    code = cli.main([map_file, '--world', '--start', repr(start[0]), repr(start[1]),
                     '--goal', repr(goal[0]), repr(goal[1]), '--params-file', params_file,
                     '--json', *extra])
    lines = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    return code, json.loads(lines[0])


def make_plan(session, start, goal) -> tuple[np.ndarray, dict]:
    """Call the node's make_plan; return the Path's points and the plan's diagnostics."""
    path, diag = session.ros.make_plan(pose(*start), pose(*goal), timeout_s=60.0)
    assert diag is not None, 'no /diagnostics after the request'
    return path_xy(path), diag


def assert_same_path(cli_answer, node_points, diag):
    assert cli_answer['status'] == diag['status'] and cli_answer['status'] in ('success',
                                                                               'timeout')
    assert cli_answer['reason'] == diag['reason']
    polyline = np.array(cli_answer['path_world'], dtype=np.float64)
    assert polyline.shape == node_points.shape, (polyline, node_points)
    np.testing.assert_allclose(node_points, polyline, rtol=0.0, atol=1e-9)
    length = float(np.hypot(*np.diff(node_points, axis=0).T).sum())
    assert abs(cli_answer['length_m'] - length) <= 1e-9
    assert abs(cli_answer['length_m'] - float(diag['length_m'])) <= 1e-6  # 6 decimals


def test_a_path_is_the_same_polyline(session, files, capsys):
    _, map_file, params_file = files
    code, answer = aaco_plan(capsys, map_file, params_file, FREE_A, FREE_B)
    assert code == 0, answer
    points, diag = make_plan(session, FREE_A, FREE_B)
    assert_same_path(answer, points, diag)
    assert len(points) >= 3  # round the block: a real plan, not a straight line
    assert tuple(points[0]) == FREE_A and tuple(points[-1]) == FREE_B


def test_two_points_in_one_free_cell_are_the_same_segment(session, files, capsys):
    _, map_file, params_file = files
    start, goal = world(3.006, 3.004), world(3.012, 3.016)  # one 0.02 m cell
    code, answer = aaco_plan(capsys, map_file, params_file, start, goal)
    assert code == 0, answer
    points, diag = make_plan(session, start, goal)
    assert_same_path(answer, points, diag)
    assert answer['reason'] == 'start and goal lie in the same free cell'
    assert len(points) == 2


REFUSALS = [
    ('start_outside', (-1.5, 3.0), FREE_B, 'start_outside_map', 2),
    ('goal_outside', FREE_A, (5.0, 5.0), 'goal_outside_map', 2),
    ('start_equals_goal', FREE_A, FREE_A, 'start_equals_goal', 2),
    ('start_blocked', IN_BLOCK, FREE_B, 'start_occupied', 2),
    ('goal_blocked', FREE_A, IN_BLOCK, 'goal_occupied', 2),
    ('no_path', FREE_A, IN_BOX, 'no_path', 3),
]


@pytest.mark.parametrize('name,start,goal,code,exit_status', REFUSALS,
                         ids=[r[0] for r in REFUSALS])
def test_a_refusal_has_the_same_code_and_reason(session, files, capsys, name, start, goal,
                                                code, exit_status):
    _, map_file, params_file = files
    status, answer = aaco_plan(capsys, map_file, params_file, start, goal)
    assert status == exit_status and answer['status'] == 'error', answer
    points, diag = make_plan(session, start, goal)
    assert len(points) == 0
    assert (answer['code'], answer['reason']) == (diag['status'], diag['reason'])
    assert answer['code'] == code


def test_the_memory_budget_refuses_on_both(session, files, capsys):
    """Over the budget: the same code; the refused map gives the same reason."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from ros_helpers import wait_future

    folder, map_file, params_file = files
    small = write_parameters(folder, max_planning_memory_mb=1.0)  # the map needs ~9 MiB
    status, answer = aaco_plan(capsys, map_file, small, FREE_A, FREE_B)
    assert status == 2 and answer['code'] == 'memory_budget', answer
    assert 'estimated' in answer['reason'] and 'max_planning_memory_mb = 1 MiB' in \
        answer['reason']
    # The running node with the same budget: its map was prepared under the old one, so the
    # request's own estimate refuses it.
    client = AsyncParameterClient(session.ros.node, 'aaco_planner')
    assert client.wait_for_services(20.0)
    (result,) = wait_future(client.set_parameters(
        [Parameter('max_planning_memory_mb', value=1.0)])).results
    assert result.successful, result.reason
    try:
        points, diag = make_plan(session, FREE_A, FREE_B)
        assert len(points) == 0
        assert diag['status'] == answer['code']
        assert 'this plan needs an estimated' in diag['reason']
        assert 'max_planning_memory_mb = 1 MiB' in diag['reason']
    finally:
        (result,) = wait_future(client.set_parameters(
            [Parameter('max_planning_memory_mb', value=1024.0)])).results
        assert result.successful, result.reason
    # A node that starts with the budget refuses the map itself, with aaco_plan's reason.
    with Session(folder / 'small.log', extra_args=['--ros-args', '--params-file',
                                                   small]) as other:
        other.ros.publish_map(occupancy_msg(occupancy(), RES, origin_xy=ORIGIN))
        assert other.node.wait_for_log(f'refused map on /map: {answer["reason"]}', 15.0), \
            other.node.log()
        points, diag = make_plan(other, FREE_A, FREE_B)
        assert len(points) == 0 and diag['status'] == 'no_map'
    assert math.isfinite(float(make_plan(session, FREE_A, FREE_B)[1]['length_m']))
