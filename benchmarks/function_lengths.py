"""
List the longest functions of the package with their line and argument counts.

A function's length is its lines from the ``def`` (decorators excluded) to
its last line, docstring and comments included, as an editor shows it; nested
functions count inside their parent and are listed on their own as well.
Arguments count every parameter (positional, keyword-only, ``*args``,
``**kwargs``), ``self`` and ``cls`` included::

    python benchmarks/function_lengths.py            # the ten longest
    python benchmarks/function_lengths.py --top 25 --root aaco_planner/core
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path
import sys
from typing import Iterator, NamedTuple

REPO = Path(__file__).resolve().parents[1]


class FunctionLength(NamedTuple):
    """One function: where it is, its lines and its arguments."""

    path: str
    qualified_name: str
    first_line: int
    lines: int
    arguments: int


def _argument_count(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    args = node.args
    count = len(args.posonlyargs) + len(args.args) + len(args.kwonlyargs)
    return count + (args.vararg is not None) + (args.kwarg is not None)


def _walk(tree: ast.AST, path: str, prefix: str = '') -> Iterator[FunctionLength]:
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = prefix + node.name
            yield FunctionLength(path, name, node.lineno, node.end_lineno - node.lineno + 1,
                                 _argument_count(node))
            yield from _walk(node, path, name + '.')
        elif isinstance(node, ast.ClassDef):
            yield from _walk(node, path, prefix + node.name + '.')
        else:
            yield from _walk(node, path, prefix)


def function_lengths(root: Path) -> list[FunctionLength]:
    """Return every function under ``root``, longest first."""
    found = []
    for source in sorted(root.rglob('*.py')):
        tree = ast.parse(source.read_text(), filename=str(source))
        found.extend(_walk(tree, str(source.relative_to(REPO))))
    return sorted(found, key=lambda f: (-f.lines, f.path, f.first_line))


def main(argv: list[str] | None = None) -> int:
    """Print the longest functions as a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--root', default='aaco_planner',
                        help='folder to scan, relative to the repository (default: %(default)s)')
    parser.add_argument('--top', type=int, default=10, help='how many to list')
    args = parser.parse_args(argv)
    rows = function_lengths(REPO / args.root)[:args.top]
    print(f'{"lines":>5} {"args":>4}  function')
    for row in rows:
        print(f'{row.lines:5d} {row.arguments:4d}  {row.path}:{row.first_line} '
              f'{row.qualified_name}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
