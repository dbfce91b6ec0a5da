"""
``python_requires``, the README and ``make venv`` agree on the Python versions (issue 13, item 6).

On 3.10 the node crashed with SIGSEGV on shutdown in 2 of 3 demo runs while
``setup.py`` said ``>=3.10``; the README says 3.11 or 3.12.
"""

from __future__ import annotations

from pathlib import Path
import re
import sys

REPO = Path(__file__).resolve().parents[1]


def test_setup_readme_and_makefile_agree_on_python_3_11():
    setup = (REPO / 'setup.py').read_text(encoding='utf-8')
    assert re.search(r"python_requires\s*=\s*'>=3\.11'", setup)
    assert 'Python 3.11 or 3.12' in (REPO / 'README.md').read_text(encoding='utf-8')
    assert 'sys.version_info < (3, 11)' in (REPO / 'Makefile').read_text(encoding='utf-8')


def test_the_tests_run_on_a_supported_python():
    assert sys.version_info >= (3, 11)
