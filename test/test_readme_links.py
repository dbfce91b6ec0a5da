"""
The README points only at files the repository has (issue 13, items 1 and 2).

It once sent readers to an ``ALGORITHM.md`` "of the project notes" that a
clone does not have; every relative link and picture must now resolve.
"""

from __future__ import annotations

from pathlib import Path
import re

REPO = Path(__file__).resolve().parents[1]


def test_relative_links_and_pictures_exist():
    text = (REPO / 'README.md').read_text(encoding='utf-8')
    targets = re.findall(r'\]\(([^)#\s]+)[^)]*\)', text)
    relative = [t for t in targets if '://' not in t]
    assert 'docs/ALGORITHM.md' in relative and 'docs/warehouse_plan.png' in relative
    missing = [t for t in relative if not (REPO / t).exists()]
    assert missing == []
    assert 'project notes' not in text


def test_picture_is_a_png():
    assert (REPO / 'docs' / 'warehouse_plan.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
