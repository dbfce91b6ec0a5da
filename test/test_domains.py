"""
ROS domains under one lock for the tests and ``make demo`` (issue 13, item 7).

``make demo`` used to pick ``100 + pid % 100`` without the tests' lock, and
foreign maps showed up in a fault test.  Now both take their ids from
:mod:`aaco_planner.ros.domains`: an id another process holds is never handed
out.  These tests use a lock folder and id range of their own, so they never
take ids from test runs that go on beside them.
"""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

import pytest

from aaco_planner import demo
from aaco_planner.ros import domains

HOLDER = '''
import sys
from pathlib import Path
from aaco_planner.ros import domains
domains.LOCK_DIR = Path(sys.argv[1])
domains.DOMAIN_RANGE = range(int(sys.argv[2]), int(sys.argv[3]))
held = []
while len(held) < int(sys.argv[4]):
    d = domains.lock_domain_id()
    if d is None:
        break
    held.append(d)
print(' '.join(map(str, held)), flush=True)
sys.stdin.read()  # hold the locks until the test closes stdin
'''
IDS = range(150, 155)


@pytest.fixture
def private_locks(tmp_path, monkeypatch):
    monkeypatch.setattr(domains, 'LOCK_DIR', tmp_path)
    monkeypatch.setattr(domains, 'DOMAIN_RANGE', IDS)
    monkeypatch.setattr(domains, '_owned', [])
    monkeypatch.setattr(domains, '_files', [])
    monkeypatch.setattr(domains, '_leased', set())
    return tmp_path


def _holder(folder: Path, count: int) -> tuple[subprocess.Popen, set[int]]:
    proc = subprocess.Popen([sys.executable, '-c', HOLDER, str(folder), str(IDS.start),
                             str(IDS.stop), str(count)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    return proc, {int(v) for v in proc.stdout.readline().split()}


def test_demo_never_takes_a_domain_another_process_holds(private_locks):
    proc, held = _holder(private_locks, len(IDS) - 1)
    try:
        assert len(held) == len(IDS) - 1
        picked = demo._pick_domain()
        assert picked is not None and picked not in held
        assert demo._pick_domain() is None  # all five taken: the demo refuses, never shares
    finally:
        proc.stdin.close()
        proc.wait(timeout=10)


def test_locks_are_released_when_the_holder_ends(private_locks):
    proc, held = _holder(private_locks, len(IDS))
    assert held == set(IDS)
    assert domains.lock_domain_id() is None
    proc.stdin.close()
    proc.wait(timeout=10)
    assert domains.lock_domain_id() in IDS


def test_fresh_domain_ids_rotate_and_leases_are_respected(private_locks):
    first = domains.fresh_domain_id(lease=True)
    others = {domains.fresh_domain_id() for _ in range(20)}
    assert first not in others and others <= set(IDS)
    domains.release_domain_id(first)
    assert first in {domains.fresh_domain_id() for _ in range(20)}


def test_the_tests_and_the_demo_share_one_lock_folder():
    # The node tests' helper (test/reliability_ros.py) must lock in the same folder.
    helper = (Path(__file__).parent / 'reliability_ros.py').read_text(encoding='utf-8')
    uses_module = 'aaco_planner.ros.domains' in helper
    same_folder = "'aaco_planner_test_domains'" in helper and \
        domains.LOCK_DIR.name == 'aaco_planner_test_domains'
    assert uses_module or same_folder
