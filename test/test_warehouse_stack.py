"""
``scripts/warehouse_stack.sh`` and ``run_planner.sh`` stop all they started (issue 13, item 4).

The script used to leave both nodes running when it got SIGINT or SIGTERM in
a sourced workspace (``ros2 run`` does not pass signals on to the node it
starts), and the planner running when the map publisher failed to start.
Here the signal goes to the script's pid alone, as a service manager or
``kill`` sends it, never to a process group; every process the script ever
started must be gone afterwards.  Both ways the script runs nodes are
covered: the console scripts of the virtual environment, and ``ros2 run``
(a stand-in ``ros2`` on PATH that, like the real one, runs the node as its
child and does not forward signals).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from aaco_planner.ros.domains import fresh_domain_id

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / 'scripts' / 'warehouse_stack.sh'
NODE_NAMES = ('planner_node', 'map_publisher')

FAKE_ROS2 = '''#!/usr/bin/env bash
# Stand-in for `ros2`: knows aaco_planner, and `run` starts the node as a child
# without exec and without passing signals on (as the real `ros2 run` does).
case "$1" in
    pkg) [ "$2" = prefix ] && [ "$3" = aaco_planner ] && { echo /fake; exit 0; }; exit 1 ;;
    run) shift 2; name=$1; shift; "{bin}/$name" "$@"; exit $? ;;
esac
exit 1
'''


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f'/proc/{entry}/stat').read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(')', 1)[1].split()[1])
        tree.setdefault(ppid, []).append(int(entry))
    return tree


def _descendants(root: int) -> set[int]:
    tree = _children()
    found, todo = set(), [root]
    while todo:
        for child in tree.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def _cmdline(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


def _env(tmp_path: Path, mode: str) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(fresh_domain_id())
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    venv_bin = str(Path(sys.executable).parent)
    path = [venv_bin] + [p for p in env.get('PATH', '').split(os.pathsep)
                         if p and not (Path(p) / 'ros2').exists()]
    if mode == 'ros2 run':
        fake = tmp_path / 'fake_ros2'
        fake.mkdir()
        (fake / 'ros2').write_text(FAKE_ROS2.replace('{bin}', venv_bin))
        (fake / 'ros2').chmod(0o755)
        path.insert(0, str(fake))
    env['PATH'] = os.pathsep.join(path)
    return env


class _Stack:
    """The script in a subprocess, with every process it ever started recorded."""

    def __init__(self, tmp_path: Path, mode: str, *args: str, script: Path = SCRIPT,
                 nodes: tuple[str, ...] = NODE_NAMES) -> None:
        self.nodes = nodes
        self.log = open(tmp_path / 'stack.log', 'w+')
        self.proc = subprocess.Popen(['bash', str(script), *args], cwd=REPO,
                                     env=_env(tmp_path, mode), stdout=self.log,
                                     stderr=subprocess.STDOUT)
        self.seen: dict[int, str] = {}

    def poll(self) -> None:
        for pid in _descendants(self.proc.pid):
            self.seen.setdefault(pid, _cmdline(pid))

    def nodes_seen(self) -> set[str]:
        return {name for name in NODE_NAMES for cmd in self.seen.values() if name in cmd}

    def wait_for_nodes(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self.proc.poll() is None:
            self.poll()
            running = {name for name in self.nodes for pid, cmd in self.seen.items()
                       if name in cmd and _alive(pid) and 'python' in _cmdline(pid)}
            if running == set(self.nodes):
                time.sleep(2.0)  # let both reach their spin loops
                self.poll()
                return
            time.sleep(0.05)
        raise AssertionError(f'the nodes did not start:\n{self.text()}')

    def wait_exit(self, timeout_s: float) -> int:
        deadline = time.monotonic() + timeout_s
        while self.proc.poll() is None and time.monotonic() < deadline:
            self.poll()
            time.sleep(0.05)
        assert self.proc.poll() is not None, f'the script did not end:\n{self.text()}'
        return self.proc.returncode

    def survivors(self, timeout_s: float = 15.0) -> dict[int, str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            left = {pid: cmd for pid, cmd in self.seen.items() if _alive(pid)}
            if not left:
                return {}
            time.sleep(0.1)
        return left

    def text(self) -> str:
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def cleanup(self) -> None:
        for pid in list(self.seen) + [self.proc.pid]:
            if _alive(pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
        self.proc.wait(timeout=10)
        self.log.close()


@pytest.mark.parametrize('mode', ['venv', 'ros2 run'])
@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_a_signal_to_the_script_stops_every_node(tmp_path, mode, sig):
    stack = _Stack(tmp_path, mode)
    try:
        stack.wait_for_nodes(60.0)
        assert stack.nodes_seen() == set(NODE_NAMES)
        os.kill(stack.proc.pid, sig)  # the script's pid only, not its group
        assert stack.wait_exit(30.0) == 0, stack.text()
        assert stack.survivors() == {}, stack.text()
    finally:
        stack.cleanup()


@pytest.mark.parametrize('mode', ['venv', 'ros2 run'])
def test_a_map_publisher_that_fails_stops_the_planner(tmp_path, mode):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n'
                   'occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n')
    stack = _Stack(tmp_path, mode, str(bad))
    try:
        code = stack.wait_exit(60.0)
        assert code != 0, stack.text()
        assert 'cannot load map' in stack.text()
        assert 'planner_node' in stack.nodes_seen()  # it was started, and then stopped
        assert stack.survivors() == {}, stack.text()
    finally:
        stack.cleanup()


def test_a_missing_map_file_starts_nothing(tmp_path):
    stack = _Stack(tmp_path, 'venv', str(tmp_path / 'no_such_map.yaml'))
    try:
        assert stack.wait_exit(20.0) == 2
        assert 'map file not found' in stack.text()
        assert stack.nodes_seen() == set()
    finally:
        stack.cleanup()


@pytest.mark.parametrize('mode', ['venv', 'ros2 run'])
def test_run_planner_stops_its_node_on_sigterm(tmp_path, mode):
    stack = _Stack(tmp_path, mode, script=REPO / 'scripts' / 'run_planner.sh',
                   nodes=('planner_node',))
    try:
        stack.wait_for_nodes(60.0)
        os.kill(stack.proc.pid, signal.SIGTERM)
        assert stack.wait_exit(30.0) == 0, stack.text()
        assert stack.survivors() == {}, stack.text()
    finally:
        stack.cleanup()
