"""
The same seed on the same map gives the same waypoints as recorded.

``test/data/same_results.json`` was written at 80a5a15 by
``python benchmarks/same_results.py --write`` (both real warehouses at full
resolution with the benchmark pairs, length-only and cost-aware, and the
paper's maps with the defaults, the paper preset and traditional ACO).  A
change that moves a result fails here; one that is meant to must write the
file anew and say why in its commit.
"""

from __future__ import annotations

import json
from pathlib import Path
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks import same_results  # noqa: E402

RECORD = json.loads((REPO / 'test' / 'data' / 'same_results.json').read_text())


def _maps_present() -> bool:
    return all((same_results._maps_dir() / rel).exists()
               for rel in same_results.REAL_MAPS.values())


def test_paper_maps_give_the_recorded_waypoints():
    assert same_results.check(RECORD, 'paper') == []


def test_pair_a_of_each_warehouse_gives_the_recorded_waypoints():
    if not _maps_present():
        pytest.skip('the third-party warehouse maps are missing (AACO_MAPS_DIR)')
    assert same_results.check(RECORD, 'quick') == []


@pytest.mark.slow
def test_every_recorded_case_gives_the_recorded_waypoints():
    if not _maps_present():
        pytest.skip('the third-party warehouse maps are missing (AACO_MAPS_DIR)')
    assert same_results.check(RECORD, 'all') == []


def test_the_record_covers_both_warehouses_and_the_paper_maps():
    preps = {(case['map'], case['prep']) for case in RECORD['cases']}
    assert {('Nav2 warehouse', 'plain'), ('Nav2 warehouse', 'cost'),
            ('AWS small warehouse', 'plain'), ('AWS small warehouse', 'cost')} <= preps
    assert sum(prep == 'paper' for _, prep in preps) == 8
    assert all(case['code'] == 'success' for case in RECORD['cases'])
