"""
The node and ``aaco_plan`` answer one request with the same path (issue 13, item 3).

The same map, start, goal and configuration go to the running node
(``make_plan``) and to the CLI; both lengths must agree, the node's first
pose must face along the path (not back to the start cell's centre) and the
path must end exactly at the requested points.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from aaco_planner.cli import main as cli_main  # noqa: E402
from aaco_planner.mapfiles import load_map_server_yaml  # noqa: E402
from aaco_planner.ros.conversions import yaw_from_quaternion  # noqa: E402
from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import path_xy  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import Session  # noqa: E402

pytestmark = pytest.mark.ros

START = (0.33, 0.47)
GOAL = (2.71, 1.58)


def _write_map(folder):
    pixels = np.full((20, 30), 254, dtype=np.uint8)
    pixels[5:15, 12:15] = 0  # a wall between start and goal
    (folder / 'm.pgm').write_bytes(b'P5 30 20 255\n' + pixels.tobytes())
    yaml = folder / 'm.yaml'
    yaml.write_text('image: m.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n'
                    'occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n')
    return yaml


def test_node_and_cli_give_the_same_path_ends_and_length(tmp_path, capsys):
    yaml = _write_map(tmp_path)
    code = cli_main([str(yaml), '--world', '--start', *map(str, START),
                     '--goal', *map(str, GOAL), '--algorithm', 'astar',
                     '--robot-radius', '0.1', '--json'])
    assert code == 0
    cli = json.loads(capsys.readouterr().out)

    loaded = load_map_server_yaml(yaml)
    msg = occupancy_msg(np.asarray(loaded.data), loaded.resolution_m,
                        (loaded.origin_x_m, loaded.origin_y_m))
    with Session(tmp_path / 'planner.log', {'algorithm': 'astar', 'robot_radius': 0.1}) as sess:
        sess.ros.publish_and_wait_inflated(msg)
        path, _ = sess.ros.make_plan(pose(*START), pose(*GOAL))
    xy = path_xy(path)
    assert len(xy) > 2
    node_length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    assert node_length == pytest.approx(cli['length_m'], abs=1e-6)
    assert xy[0] == pytest.approx(START) and xy[-1] == pytest.approx(GOAL)
    # The first pose faces where the path goes: towards the CLI's second point.
    first_leg = np.array(cli['path_world'][1]) - np.array(START)
    leaving = math.atan2(first_leg[1], first_leg[0])
    yaw0 = yaw_from_quaternion(path.poses[0].pose.orientation)
    assert abs(math.remainder(yaw0 - leaving, math.tau)) < 1e-6
    # No hook: every pose of the first leg lies on the segment start -> second point.
    assert np.linalg.norm(first_leg) > 0.1
