"""The planning core and the CLI import and run without ROS (no rclpy, no *_msgs)."""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]
CORE = REPO / 'aaco_planner' / 'core'

# Runs in a fresh interpreter: any attempt to import rclpy or a *_msgs package
# raises ImportError (and is recorded), then the core and the CLI are imported
# and a tiny plan is made.
CHILD = r'''
import importlib
import importlib.abc
import json
import pkgutil
import sys

attempts = []


def _is_ros(name):
    top = name.split('.')[0]
    return top in ('rclpy', 'rosidl_runtime_py', 'rcl_interfaces', 'ament_index_python') \
        or top.endswith('_msgs') or top.endswith('_srvs')


class BlockRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if _is_ros(name):
            attempts.append(name)
            raise ImportError(f'{name} is blocked: the core must not need ROS')
        return None


sys.meta_path.insert(0, BlockRos())
for name in list(sys.modules):
    if _is_ros(name):
        del sys.modules[name]

import numpy as np
import aaco_planner.core as core
import aaco_planner.cli  # noqa: F401
for info in pkgutil.walk_packages(core.__path__, 'aaco_planner.core.'):
    importlib.import_module(info.name)
grid = core.inflate(core.GridMap(np.zeros((6, 6), bool), 0.1), 0.1)
result = core.plan(grid, (0, 0), (5, 5), core.PlannerConfig(ant_count=3, max_iterations=2,
                                                            stagnation_limit=0, seed=1))
loaded = sorted(m for m in sys.modules if _is_ros(m))
report = {'attempts': list(attempts), 'loaded': loaded, 'status': result.status,
          'rclpy': 'rclpy' in sys.modules}
try:  # the blocker itself works
    import rclpy  # noqa: F401
    report['blocker_works'] = False
except ImportError:
    report['blocker_works'] = True
print(json.dumps(report))
'''


def test_core_and_cli_import_with_ros_blocked():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    proc = subprocess.run([sys.executable, '-c', CHILD], cwd=str(REPO), env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report['status'] == 'success'
    assert report['blocker_works'] is True
    assert report['rclpy'] is False
    assert report['loaded'] == []
    assert report['attempts'] == [], f'the core tried to import {report["attempts"]}'


def test_cli_help_runs_with_ros_blocked():
    code = CHILD.split('import numpy as np')[0] + (
        'import aaco_planner.cli as cli\n'
        'try:\n'
        '    cli.main(["--help"])\n'
        'except SystemExit as exc:\n'
        '    assert exc.code in (0, None), exc.code\n'
        'assert "rclpy" not in sys.modules, "rclpy imported"\n'
        'assert not attempts, attempts\n')
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    proc = subprocess.run([sys.executable, '-c', code], cwd=str(REPO), env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert 'usage' in proc.stdout.lower()


def test_core_sources_do_not_mention_ros_imports():
    sources = sorted(CORE.glob('*.py'))
    assert len(sources) >= 10
    pattern = re.compile(r'^\s*(import|from)\s+(rclpy|\w+_msgs|\w+_srvs)\b', re.MULTILINE)
    for path in sources:
        text = path.read_text(encoding='utf-8')
        assert 'rclpy' not in text, f'{path.name} mentions rclpy'
        assert not pattern.search(text), f'{path.name} imports a ROS package'
