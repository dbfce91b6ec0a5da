"""
The README and the docs pages point only at files the repository has (issue 13, items 1 and 2).

The README once sent readers to an ``ALGORITHM.md`` "of the project notes"
that a clone does not have; every relative link and picture of the README and
of ``docs/*.md`` must resolve, anchors included, and the README, a front page
since issue 24, links every reference page.
"""

from __future__ import annotations

from pathlib import Path
import re

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / 'README.md'] + sorted((REPO / 'docs').glob('*.md'))


def _anchors(path: Path) -> set[str]:
    """Return GitHub's anchors of a page's headings."""
    anchors = set()
    for line in path.read_text(encoding='utf-8').splitlines():
        if line.startswith('#'):
            title = line.lstrip('#').strip().lower()
            title = re.sub(r'[^\w\- ]', '', title)
            anchors.add(title.replace(' ', '-'))
    return anchors


def _links(path: Path) -> list[str]:
    text = path.read_text(encoding='utf-8')
    return [t for t in re.findall(r'\]\(([^)\s]+)[^)]*\)', text) if '://' not in t]


@pytest.mark.parametrize('page', PAGES, ids=lambda p: p.name)
def test_relative_links_pictures_and_anchors_exist(page):
    missing = []
    for target in _links(page):
        file_part, _, anchor = target.partition('#')
        path = (page.parent / file_part).resolve() if file_part else page
        if not path.exists():
            missing.append(target)
        elif anchor and path.suffix == '.md' and anchor not in _anchors(path):
            missing.append(target)
    assert missing == []
    assert 'project notes' not in page.read_text(encoding='utf-8')


def test_the_readme_links_every_docs_page():
    links = {t.partition('#')[0] for t in _links(REPO / 'README.md')}
    pages = {f'docs/{p.name}' for p in (REPO / 'docs').glob('*.md')}
    assert pages - links == set()
    assert 'docs/warehouse_plan.png' in links


def test_picture_is_a_png():
    assert (REPO / 'docs' / 'warehouse_plan.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
