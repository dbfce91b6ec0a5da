"""ament_flake8 and ament_pep257 over the package, the tests and the benchmarks."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _paths() -> list[str]:
    names = ['aaco_planner', 'test', 'setup.py', 'benchmarks']
    return [str(REPO / name) for name in names if (REPO / name).exists()]


@pytest.mark.linter
def test_flake8():
    main_with_errors = pytest.importorskip('ament_flake8.main').main_with_errors
    rc, errors = main_with_errors(argv=_paths())
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    main = pytest.importorskip('ament_pep257.main').main
    rc = main(argv=_paths())
    assert rc == 0, 'Found code style errors / warnings (see the output above)'
