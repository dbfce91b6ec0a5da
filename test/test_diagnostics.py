"""The node's /diagnostics statuses, built in process from plain values (no node, no DDS)."""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

pytest.importorskip('diagnostic_msgs')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402

from aaco_planner.ros.diagnostics import diagnostic_array  # noqa: E402
from aaco_planner.ros.diagnostics import plan_level  # noqa: E402
from aaco_planner.ros.diagnostics import plan_summary  # noqa: E402
from aaco_planner.ros.diagnostics import plan_values  # noqa: E402
from aaco_planner.ros.diagnostics import planner_status  # noqa: E402
from aaco_planner.ros.diagnostics import planner_values  # noqa: E402
from aaco_planner.server.scheduler import SchedulerState  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

PLAN_KEYS = ['status', 'reason', 'request', 'algorithm', 'planning_time_s', 'queue_wait_s',
             'time_field_s', 'time_astar_s', 'time_colony_s', 'time_smoothing_s', 'length_m',
             'poses', 'iterations', 'iterations_run', 'dead_ants', 'ants_total', 'ants_arrived',
             'source', 'reused']


def test_a_refusal_has_the_plan_keys_in_order_with_zeros():
    values = plan_values(code='no_map', reason='no map received yet', source='make_plan',
                         algorithm='aaco', time_s=0.00125, wait_s=0.5, length_m=0.0, poses=0,
                         result=None)
    assert list(values)[:len(PLAN_KEYS)] == PLAN_KEYS
    assert values['status'] == 'no_map' and values['request'] == 'make_plan'
    assert values['planning_time_s'] == '0.001250'
    assert values['queue_wait_s'] == '0.500000'
    assert values['time_colony_s'] == '0' and values['iterations'] == '0'
    assert values['source'] == '' and values['reused'] == 'false'
    # The objective's keys follow, 'nan' while not known.
    assert all(v == 'nan' for k, v in values.items() if k not in PLAN_KEYS)
    assert plan_summary(0, 0.0, 0.0012, None) == '0 poses, 0.00 m, 0.001 s, no search'


@pytest.mark.parametrize('code, has_path, level', [
    ('success', True, DiagnosticStatus.OK),
    ('timeout', True, DiagnosticStatus.WARN),
    ('timeout', False, DiagnosticStatus.WARN),
    ('busy', False, DiagnosticStatus.WARN),
    ('no_path', False, DiagnosticStatus.WARN),
    ('internal_error', False, DiagnosticStatus.ERROR),
])
def test_plan_levels(code, has_path, level):
    assert plan_level(code, has_path) == level


def test_the_planner_status_counts_and_warns_without_a_map():
    state = SchedulerState(queued=3, running=2, workers=2, max_queued=16, served=7, refused=1)
    values = planner_values(state, 'make_plan success: 10 poses')
    assert values == {'queue_length': '3', 'max_queued_plans': '16', 'busy_workers': '2',
                      'workers': '2', 'plans_served': '7', 'plans_refused': '1',
                      'last_plan': 'make_plan success: 10 poses'}
    assert planner_status(state, True) == (DiagnosticStatus.OK, '2 of 2 workers busy, 3 queued')
    assert planner_status(state, False) == (DiagnosticStatus.WARN,
                                            'no map yet; 2 of 2 workers busy, 3 queued')


def test_the_array_holds_one_status_with_the_values_in_order():
    from builtin_interfaces.msg import Time

    array = diagnostic_array('aaco_planner: plan', DiagnosticStatus.WARN, 'why', '/aaco_planner',
                             {'b': '2', 'a': '1'}, Time(sec=5))
    (status,) = array.status
    assert (status.name, status.level, status.message, status.hardware_id) == (
        'aaco_planner: plan', DiagnosticStatus.WARN, 'why', '/aaco_planner')
    assert [(kv.key, kv.value) for kv in status.values] == [('b', '2'), ('a', '1')]
    assert array.header.stamp.sec == 5


def test_the_server_package_imports_without_ros():
    # The scheduler and the allocator serve any front end: no rclpy, no messages.
    child = r'''
import importlib.abc, json, sys
attempts = []
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split('.')[0]
        if top == 'rclpy' or top.endswith('_msgs') or top.endswith('_srvs'):
            attempts.append(name)
            raise ImportError(name)
sys.meta_path.insert(0, Block())
import aaco_planner.server.allocator, aaco_planner.server.scheduler  # noqa
print(json.dumps(attempts))
'''
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, '-c', child], capture_output=True, text=True,
                         env=env, cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == []
