"""
The benchmark without the third-party maps (issue 13, item 2).

``make bench-quick`` once crashed on a missing Moving AI map after 26 s and
wrote over six tracked files.  Now a missing map is skipped and said, and the
results go to an untracked folder unless ``--write-results`` asks otherwise.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.run_all import output_folder  # noqa: E402


def test_default_output_is_not_the_tracked_results():
    for quick in (True, False):
        out = output_folder(quick, None, False)
        assert out.parts[-2] == 'benchmark_output'
        assert REPO / 'benchmarks' / 'results' not in [out, *out.parents]
    assert output_folder(True, None, True) == REPO / 'benchmarks' / 'results' / 'quick'
    assert output_folder(False, Path('/tmp/x'), False) == Path('/tmp/x')
    ignored = subprocess.run(['git', 'check-ignore', '-q', 'benchmark_output/quick/x.md'],
                             cwd=REPO)
    if ignored.returncode != 128:  # 128: not a git checkout (an installed copy)
        assert ignored.returncode == 0, 'benchmark_output/ must be ignored by git'


def test_quick_benchmark_without_maps_skips_and_says_so(tmp_path):
    pytest.importorskip('matplotlib')
    env = dict(os.environ, AACO_MAPS_DIR=str(tmp_path / 'no_maps_here'))
    out = tmp_path / 'out'
    proc = subprocess.run(
        [sys.executable, 'benchmarks/run_all.py', '--quick', '--only', 'movingai,scale',
         '--out', str(out)], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'skipped movingai/den312d.map not found' in proc.stdout
    runtime = (out / 'runtime.md').read_text()
    assert 'skipped (map not found): movingai/random-32-32-20.map' in runtime
    assert 'AACO_MAPS_DIR' in runtime
    assert 'Skipped, maps not found' in (out / 'movingai.md').read_text()
    # What needs no third-party map still ran: the paper-size maps of the scale table.
    scale = (out / 'scale.md').read_text()
    assert '20x20 random (map 0)' in scale and 'failed' not in scale
