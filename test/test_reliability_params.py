"""
Bad parameters, at start-up and at run time (issue 6, item 4).

Start-up: a bad ``-p`` value or ``--params-file`` must stop the node with a
non-zero exit code and one clear message naming the parameter, without a
Python traceback.  Run time: a bad set through the parameter services (what
``ros2 param set`` uses, here rclpy's AsyncParameterClient from the test
process) must be refused with a reason and change nothing, including the
cross-field rules and wrong types.
"""

from __future__ import annotations

import math
import subprocess
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter import parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from reliability_ros import fresh_domain_id  # noqa: E402
from reliability_ros import occupancy_msg  # noqa: E402
from reliability_ros import planner_command  # noqa: E402
from reliability_ros import PlannerProcess  # noqa: E402
from reliability_ros import pose  # noqa: E402
from reliability_ros import REPO  # noqa: E402
from reliability_ros import ros_env  # noqa: E402
from reliability_ros import Session  # noqa: E402

pytestmark = pytest.mark.ros

T = Parameter.Type


def _run_startup(args: list[str], timeout_s: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run(planner_command() + ['--ros-args'] + args, capture_output=True,
                          text=True, timeout=timeout_s, env=ros_env(fresh_domain_id()))


# -p argument, parameter named in the message, words of the reason
BAD_STARTUP = [
    ('alpha:=-1.0', 'alpha', ['out of range']),
    ('beta:=.nan', 'beta', []),
    ('q:=0.0', 'q', ['must be > 0']),
    ('ant_count:=0', 'ant_count', []),
    ('algorithm:=foo', 'algorithm', ['not one of aaco, aco, astar']),
    ('heuristic:=manhattan', 'heuristic', ['not one of']),
    ('alpha:=1', 'alpha', ["expecting type 'DOUBLE'"]),
    ('ant_count:=1.5', 'ant_count', ["expecting type 'INTEGER'"]),
    ('algorithm:=42', 'algorithm', ["expecting type 'STRING'"]),
    ('allow_unknown:=maybe', 'allow_unknown', ["expecting type 'BOOL'"]),
    ('tau_astar:=1.0', 'tau_astar', ['tau_base']),
    ('stagnation_limit:=200', 'stagnation_limit', ['max_iterations']),
    ('downsample_factor:=2', 'downsample_factor', ['odd']),
    ('astar_connectivity:=12', 'astar_connectivity', ['must be 8 or 16']),
    ('deposit_length:=best', 'deposit_length', ['not one of raw, smoothed']),
    ('max_map_cells:=0', 'max_map_cells', []),
    ('robot_radius:=-0.5', 'robot_radius', []),
    ("map_topic:=''", 'map_topic', ['must not be empty']),
]


#: One refusal of each kind (range, rclpy's type, choice, cross-field, empty) by default:
#: each case is a node start; the whole sweep with -m slow.
QUICK_STARTUP = {'alpha:=-1.0', 'alpha:=1', 'algorithm:=foo', 'tau_astar:=1.0', "map_topic:=''"}


@pytest.mark.parametrize('arg,name,words', [
    pytest.param(*case, id=case[0], marks=() if case[0] in QUICK_STARTUP else pytest.mark.slow)
    for case in BAD_STARTUP])
def test_startup_bad_parameter_exits_with_message(arg, name, words):
    result = _run_startup(['-p', arg])
    output = result.stdout + result.stderr
    assert result.returncode != 0, output
    assert 'Traceback' not in output, output
    assert 'aaco_planner ready' not in output
    lines = [line for line in output.splitlines() if 'refusing to start' in line]
    assert len(lines) == 1, output
    assert name in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_startup_bad_params_file(tmp_path):
    params = tmp_path / 'bad.yaml'
    params.write_text('aaco_planner:\n  ros__parameters:\n    rho: 1.5\n    beta: 3.0\n')
    result = _run_startup(['--params-file', str(params)])
    output = result.stdout + result.stderr
    assert result.returncode != 0
    assert 'Traceback' not in output
    assert 'rho' in output and 'refusing to start' in output


def test_startup_missing_params_file(tmp_path):
    result = _run_startup(['--params-file', str(tmp_path / 'missing.yaml')])
    output = result.stdout + result.stderr
    assert result.returncode != 0
    assert 'Traceback' not in output
    assert 'missing.yaml' in output


def test_startup_wrong_type_hint_fits():
    """The 'write 5.0' hint is for an integer given to a double, not the other way round."""
    output = _run_startup(['-p', 'ant_count:=1.5']).stderr
    assert 'refusing to start' in output
    assert 'write a double' not in output
    output = _run_startup(['-p', 'beta:=5']).stderr
    assert 'write a double' in output


def _starts(args: list[str], tmp_path) -> tuple[bool, str]:
    proc = PlannerProcess(tmp_path / 'start.log', fresh_domain_id(), extra_args=args)
    try:
        started = proc.wait_for_log('aaco_planner ready', 20.0)
    finally:
        code = proc.stop()
    return started and code == 0, proc.log()


@pytest.mark.parametrize('args', [
    ['-p', 'tau_base:=20.0', '-p', 'tau_astar:=30.0'],
    ['-p', 'max_iterations:=500', '-p', 'stagnation_limit:=200'],
    ['-p', 'max_iterations:=3', '-p', 'stagnation_limit:=2'],
], ids=['tau', 'stagnation_high', 'iterations_low'])
def test_startup_valid_cross_field_combination(args, tmp_path):
    """Cross-field rules judge the whole start-up set, not one value against the defaults."""
    ok, log = _starts(['--ros-args'] + args, tmp_path)
    assert ok, log


@pytest.mark.parametrize('name', ['aaco_planner.yaml', 'warehouse.yaml'])
def test_shipped_params_files_start(name, tmp_path):
    ok, log = _starts(['--ros-args', '--params-file', str(REPO / 'config' / name)], tmp_path)
    assert ok, log


# ----------------------------------------------------------------------------
# Run time


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    log = tmp_path_factory.mktemp('params') / 'planner.log'
    with Session(log, {'seed': 11}) as sess:
        sess.ros.publish_and_wait_inflated(occupancy_msg(np.zeros((30, 30), np.int8), 0.1))
        sess.params = AsyncParameterClient(sess.ros.node, 'aaco_planner')
        assert sess.params.wait_for_services(20.0)
        yield sess


def _wait(future, timeout_s: float = 10.0):
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert future.done(), 'parameter service did not answer'
    return future.result()


def _get(session, names):
    response = _wait(session.params.get_parameters(list(names)))
    return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}


def _declared_type(name: str):
    from aaco_planner.core.parameters import PARAMETER_BY_NAME

    return {bool: T.BOOL, int: T.INTEGER, float: T.DOUBLE,
            str: T.STRING}[PARAMETER_BY_NAME[name].type]


WATCHED = ['alpha', 'beta', 'q', 'ant_count', 'max_iterations', 'stagnation_limit', 'tau_base',
           'tau_astar', 'downsample_factor', 'algorithm', 'smoothing', 'robot_radius',
           'occupied_threshold', 'goal_tolerance', 'map_topic', 'max_planning_time',
           'astar_connectivity', 'deposit_length']

# parameter, type, value, words the reason must contain (besides the name)
BAD_RUNTIME = [
    ('alpha', T.DOUBLE, -1.0, []),
    ('alpha', T.INTEGER, 1, []),
    ('alpha', T.STRING, 'one', []),
    ('beta', T.DOUBLE, math.nan, []),
    ('q', T.DOUBLE, 0.0, []),
    ('ant_count', T.DOUBLE, 1.5, []),
    ('ant_count', T.INTEGER, 0, []),
    ('algorithm', T.STRING, 'dijkstra', ['aaco']),
    ('algorithm', T.INTEGER, 3, []),
    ('smoothing', T.BOOL, True, []),
    ('tau_astar', T.DOUBLE, 1.0, ['tau_base']),
    ('tau_base', T.DOUBLE, 20.0, ['tau_astar']),
    ('stagnation_limit', T.INTEGER, 200, ['max_iterations']),
    ('max_iterations', T.INTEGER, 2, ['stagnation_limit']),
    ('downsample_factor', T.INTEGER, 4, ['odd']),
    ('astar_connectivity', T.INTEGER, 12, ['must be 8 or 16']),
    ('astar_connectivity', T.DOUBLE, 16.0, []),
    ('deposit_length', T.STRING, 'best', ['raw, smoothed']),
    ('robot_radius', T.DOUBLE, -0.1, []),
    ('occupied_threshold', T.INTEGER, 0, []),
    ('goal_tolerance', T.DOUBLE, math.inf, []),
    ('max_planning_time', T.DOUBLE, -1.0, []),
    ('map_topic', T.STRING, 'other_map', []),
]


@pytest.mark.parametrize('name,ptype,value,words', BAD_RUNTIME,
                         ids=[f'{c[0]}-{c[1].name.lower()}-{c[2]}' for c in BAD_RUNTIME])
def test_runtime_bad_set_is_refused_and_changes_nothing(session, name, ptype, value, words):
    before = _get(session, WATCHED)
    response = _wait(session.params.set_parameters([Parameter(name, ptype, value)]))
    assert len(response.results) == 1
    result = response.results[0]
    assert not result.successful
    if ptype is _declared_type(name):
        assert name in result.reason, result.reason
    else:  # rclpy refuses a wrong type itself, for this one parameter
        assert 'type' in result.reason, result.reason
    for word in words:
        assert word in result.reason, (word, result.reason)
    assert _get(session, WATCHED) == before


def test_runtime_unknown_parameter_refused(session):
    response = _wait(session.params.set_parameters([Parameter('no_such_thing', T.DOUBLE, 1.0)]))
    assert not response.results[0].successful
    assert response.results[0].reason


def test_runtime_atomic_set_with_one_bad_value_changes_nothing(session):
    before = _get(session, WATCHED)
    response = _wait(session.params.set_parameters_atomically(
        [Parameter('beta', T.DOUBLE, 3.0), Parameter('alpha', T.DOUBLE, -1.0)]))
    assert not response.result.successful
    assert 'alpha' in response.result.reason
    assert _get(session, WATCHED) == before


def test_runtime_atomic_cross_field_set_is_judged_as_a_whole(session):
    """tau_base 20 alone breaks tau_astar >= tau_base; with tau_astar 30 in one set it is fine."""
    response = _wait(session.params.set_parameters_atomically(
        [Parameter('tau_base', T.DOUBLE, 20.0), Parameter('tau_astar', T.DOUBLE, 30.0)]))
    try:
        assert response.result.successful, response.result.reason
        assert _get(session, ['tau_base', 'tau_astar']) == {'tau_base': 20.0, 'tau_astar': 30.0}
    finally:
        restore = _wait(session.params.set_parameters_atomically(
            [Parameter('tau_astar', T.DOUBLE, 15.0), Parameter('tau_base', T.DOUBLE, 2.0)]))
        assert restore.result.successful, restore.result.reason


def test_refused_change_does_not_reach_the_next_plan(session):
    mark = session.log_mark()
    response = _wait(session.params.set_parameters(
        [Parameter('algorithm', T.STRING, 'dijkstra')]))
    assert not response.results[0].successful
    assert session.node.wait_for_log('refused parameter change', 5.0, after=mark)
    path, diag = session.ros.make_plan(pose(0.5, 0.5), pose(2.5, 2.5))
    assert len(path.poses) > 0
    assert diag['algorithm'] == 'aaco'
    # A good change does reach it (control for the assertion above).
    response = _wait(session.params.set_parameters([Parameter('algorithm', T.STRING, 'astar')]))
    try:
        assert response.results[0].successful, response.results[0].reason
        path, diag = session.ros.make_plan(pose(0.5, 0.5), pose(2.5, 2.5))
        assert diag['algorithm'] == 'astar'
    finally:
        _wait(session.params.set_parameters([Parameter('algorithm', T.STRING, 'aaco')]))
    assert session.node.alive()
    assert 'Traceback' not in session.node.log()
