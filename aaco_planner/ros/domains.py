"""
ROS_DOMAIN_IDs that no other process of this package on the machine uses.

The tests and ``make demo`` run real nodes over DDS.  Two runs on the same
domain see each other's maps and plans, so each takes its domains under a
file lock: one lock file per id in :data:`LOCK_DIR`, held (``flock``) until
the process ends, when the kernel releases it even after a crash.  No ROS
import here: the test helpers use this before rclpy is loaded.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import tempfile
import threading
from typing import IO

__all__ = ['DOMAIN_RANGE', 'DOMAINS_PER_PROCESS', 'LOCK_DIR', 'fresh_domain_id',
           'lock_domain_id', 'release_domain_id']

#: Ids handed out (Fast DDS port mapping allows domain ids up to 232).
DOMAIN_RANGE = range(1, 201)
#: Domains one test process holds; its sessions take turns on them.
DOMAINS_PER_PROCESS = 12
#: One ``<id>.lock`` file per domain; the same folder for tests and the demo.
LOCK_DIR = Path(tempfile.gettempdir()) / 'aaco_planner_test_domains'

_lock = threading.Lock()
_owned: list[int] = []
_files: list[IO[str]] = []
_turn = [0]
#: Domains a live user holds: never handed out again until released.
_leased: set[int] = set()


def lock_domain_id() -> int | None:
    """
    Lock one more domain id that no other process holds, for the rest of this process.

    Returns
    -------
    int or None
        The id, or None when every id of :data:`DOMAIN_RANGE` is locked.

    """
    LOCK_DIR.mkdir(exist_ok=True)
    start = (os.getpid() * 37) % len(DOMAIN_RANGE)
    for k in range(len(DOMAIN_RANGE)):
        domain = DOMAIN_RANGE[(start + k) % len(DOMAIN_RANGE)]
        if domain in _owned:
            continue
        handle = open(LOCK_DIR / f'{domain}.lock', 'a')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _files.append(handle)  # held until this process exits
        _owned.append(domain)
        return domain
    return None


def fresh_domain_id(*, lease: bool = False) -> int:
    """
    Return a ROS_DOMAIN_ID that no other process on this machine uses.

    A process locks up to :data:`DOMAINS_PER_PROCESS` ids and hands them out
    in turn, so consecutive users in one process get different domains too.
    With ``lease`` the id stays out of circulation until
    :func:`release_domain_id` (a long-lived session must not share its
    domain with a node started while it runs).

    Raises
    ------
    RuntimeError
        When no id is free.

    """
    with _lock:
        domain = None
        if len(_owned) < DOMAINS_PER_PROCESS:
            domain = lock_domain_id()
        if domain is None:
            free = [d for d in _owned if d not in _leased]
            if not free:
                raise RuntimeError('no free ROS_DOMAIN_ID: every one is locked by another '
                                   f'process (lock files in {LOCK_DIR})')
            _turn[0] += 1
            domain = free[_turn[0] % len(free)]
        if lease:
            _leased.add(domain)
        return domain


def release_domain_id(domain: int) -> None:
    """Return a leased domain id to circulation."""
    with _lock:
        _leased.discard(domain)
