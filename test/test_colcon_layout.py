"""``colcon build`` of a copy of the package produces the layout ``ros2 run`` needs."""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_FILES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', 'aaco_planner', 'config',
                 'scripts']


def _colcon() -> str | None:
    beside = Path(sys.executable).parent / 'colcon'
    if beside.exists():
        return str(beside)
    return shutil.which('colcon')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    colcon = _colcon()
    if colcon is None:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions; '
                    'make test installs it into .venv)')
    root = tmp_path_factory.mktemp('ws')
    package = root / 'src' / 'aaco_planner'
    package.mkdir(parents=True)
    for name in PACKAGE_FILES:
        source = REPO / name
        if source.is_dir():
            shutil.copytree(source, package / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
        elif source.exists():
            shutil.copy2(source, package / name)
    env = dict(os.environ)
    # colcon's ament_python build runs setup.py with the Python that runs colcon.
    env['PATH'] = str(Path(sys.executable).parent) + os.pathsep + env.get('PATH', '')
    listed = subprocess.run([colcon, 'list', '--base-paths', 'src'], cwd=root, env=env,
                            capture_output=True, text=True, timeout=120)
    built = subprocess.run(
        [colcon, 'build', '--base-paths', 'src', '--build-base', 'build',
         '--install-base', 'install', '--event-handlers', 'console_direct-'],
        cwd=root, env=env, capture_output=True, text=True, timeout=300)
    return root, listed, built


def test_colcon_sees_an_ament_python_package(workspace):
    _, listed, _ = workspace
    assert listed.returncode == 0, listed.stderr
    assert 'aaco_planner' in listed.stdout
    assert '(ros.ament_python)' in listed.stdout


def test_colcon_build_produces_the_ros2_run_layout(workspace):
    root, _, built = workspace
    assert built.returncode == 0, built.stdout + built.stderr
    install = root / 'install' / 'aaco_planner'
    for script in ('planner_node', 'map_publisher', 'send_goal'):
        assert (install / 'lib' / 'aaco_planner' / script).is_file(), script
    share = install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'aaco_planner').is_file()
    assert (share / 'aaco_planner' / 'package.xml').is_file()
    assert (share / 'aaco_planner' / 'config' / 'aaco_planner.yaml').is_file()
    assert (share / 'aaco_planner' / 'config' / 'warehouse.yaml').is_file()
    assert (share / 'aaco_planner' / 'scripts' / 'run_planner.sh').is_file()
    maps = list(install.rglob('aaco_planner/maps/warehouse.pgm'))
    assert maps, 'the bundled warehouse map is not installed'
