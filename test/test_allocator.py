"""Allocator tuning happens when a program's main() asks for it, never at import."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]


def _is_glibc() -> bool:
    try:
        return bool(os.confstr('CS_GNU_LIBC_VERSION'))
    except (AttributeError, OSError, ValueError):
        return False


def test_importing_the_node_does_not_tune_the_allocator_and_main_can():
    pytest.importorskip('rclpy')
    child = r'''
import aaco_planner.ros.planner_node  # noqa: F401
from aaco_planner.server import allocator
assert allocator._libc is None, 'tuned at import'
tuned = allocator.tune()
allocator.release_memory()
print('glibc' if tuned else 'other')
'''
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, '-c', child], capture_output=True, text=True,
                         env=env, cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    if _is_glibc():
        assert out.stdout.strip() == 'glibc'
