"""
Moving AI benchmark maps (``.map``) and scenarios (``.scen``).

:func:`load_movingai_map` keeps the benchmark's own indexing: grid row =
Moving AI ``y`` (counted from the *top* line of the file), grid column =
Moving AI ``x``, resolution 1 m/cell and origin (0, 0).  The rows are not
flipped, so a ``.scen`` line's ``(x, y)`` is cell ``(row=y, col=x)`` and
the scenario files can be used as they are.  In world coordinates such a
map appears mirrored top to bottom when drawn with y up; lengths and
paths are unaffected.  Format: movingai.com/benchmarks/formats.html.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.grid import DEFAULT_MAX_MAP_CELLS, GridMap

__all__ = ['MOVINGAI_BLOCKED', 'MOVINGAI_PASSABLE', 'Scenario', 'load_movingai_map',
           'load_movingai_scenarios']

#: Moving AI terrain: passable characters ('.' ground, 'G' ground, 'S' swamp).
MOVINGAI_PASSABLE = frozenset('.GS')
#: Moving AI terrain: blocked characters ('@'/'O' out of bounds, 'T' trees, 'W' water).
MOVINGAI_BLOCKED = frozenset('@OTW')


class Scenario(NamedTuple):
    """
    One line of a Moving AI ``.scen`` file.

    ``x`` is the column and ``y`` the row counted from the top of the map,
    which is the ``(row=y, col=x)`` cell of :func:`load_movingai_map`'s grid.
    ``optimal_length`` is the 8-connected optimum (1 per straight step,
    sqrt(2) per diagonal, no corner cutting) [cells].
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start_x: int
    start_y: int
    goal_x: int
    goal_y: int
    optimal_length: float


def _read_text(path: str | os.PathLike, what: str, encoding: str) -> str:
    """
    Return a file's text, or raise InvalidMapError naming the file.

    The messages are ``'<what> not found: <path>'`` and ``'cannot read <what>
    <path>: <reason>'``.
    """
    source = str(path)
    try:
        return Path(path).read_text(encoding=encoding)
    except FileNotFoundError:
        raise InvalidMapError(f'{what} not found: {source}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidMapError(f'cannot read {what} {source}: {exc}') from None


def load_movingai_map(path: str | os.PathLike, *,
                      max_cells: int = DEFAULT_MAX_MAP_CELLS) -> GridMap:
    """
    Load a Moving AI benchmark ``.map`` file.

    Parameters
    ----------
    path : str or path-like
        The ``.map`` file (``type octile``, ``height H``, ``width W``,
        ``map``, then H lines of W characters).
    max_cells : int
        Largest accepted width x height.

    Returns
    -------
    GridMap
        Resolution 1 m/cell, origin (0, 0).  Grid row = Moving AI ``y`` (the
        line of the file, from the top), column = ``x``; rows are *not*
        flipped, so a ``.scen`` point ``(x, y)`` is cell ``(row=y, col=x)``.

    Raises
    ------
    InvalidMapError
        On a missing file, a bad header, a wrong row length or an unknown
        terrain character.

    Notes
    -----
    Terrain per the Moving AI format description: ``.``, ``G`` (ground) and
    ``S`` (swamp) are passable; ``@``, ``O`` (out of bounds), ``T`` (trees)
    and ``W`` (water) are blocked.

    """
    source = str(path)
    text = _read_text(path, 'Moving AI map', 'ascii')
    lines = text.splitlines()
    header: dict[str, str] = {}
    index = 0
    while index < len(lines):
        line = lines[index].strip()
        index += 1
        if not line:
            continue
        if line == 'map':
            break
        key, _, value = line.partition(' ')
        header[key] = value.strip()
    else:
        raise InvalidMapError(f'{source}: no "map" line in the Moving AI header')
    sizes = {}
    for key in ('height', 'width'):
        if key not in header:
            raise InvalidMapError(f'{source}: missing "{key}" in the Moving AI header')
        try:
            sizes[key] = int(header[key])
        except ValueError:
            raise InvalidMapError(
                f'{source}: {key} must be an integer, got {header[key]!r}') from None
        if sizes[key] <= 0:
            raise InvalidMapError(f'{source}: {key} must be > 0, got {sizes[key]}')
    height, width = sizes['height'], sizes['width']
    if height * width > max_cells:
        raise InvalidMapError(
            f'{source}: map of {width} x {height} = {width * height} cells exceeds '
            f'max_map_cells = {max_cells}')
    rows = lines[index:index + height]
    if len(rows) < height:
        raise InvalidMapError(f'{source}: {len(rows)} map rows, header says height {height}')
    extra = [line for line in lines[index + height:] if line.strip()]
    if extra:
        raise InvalidMapError(
            f'{source}: {len(extra)} non-empty line(s) after the {height} map rows')
    for y, row in enumerate(rows):
        if len(row) != width:
            raise InvalidMapError(
                f'{source}: map row y={y} has {len(row)} characters, width is {width}')
    chars = np.frombuffer(''.join(rows).encode('ascii'), dtype=np.uint8).reshape(height, width)
    known = np.zeros(256, dtype=bool)
    blocked_lut = np.zeros(256, dtype=bool)
    for ch in MOVINGAI_PASSABLE | MOVINGAI_BLOCKED:
        known[ord(ch)] = True
    for ch in MOVINGAI_BLOCKED:
        blocked_lut[ord(ch)] = True
    unknown = ~known[chars]
    if unknown.any():
        y, x = (int(v) for v in np.argwhere(unknown)[0])
        raise InvalidMapError(
            f'{source}: unknown terrain character {chr(chars[y, x])!r} at x={x}, y={y}')
    return GridMap(blocked_lut[chars], 1.0, 0.0, 0.0)


def load_movingai_scenarios(path: str | os.PathLike) -> list[Scenario]:
    """
    Load a Moving AI ``.scen`` scenario file.

    Parameters
    ----------
    path : str or path-like
        ``version 1`` (optional) then one line per problem: ``bucket map
        width height start_x start_y goal_x goal_y optimal_length``,
        tab-separated (runs of spaces are accepted too).

    Returns
    -------
    list of Scenario
        In file order.

    Raises
    ------
    InvalidMapError
        On a missing file or a malformed line (with its line number).

    """
    source = str(path)
    text = _read_text(path, 'Moving AI scenario file', 'utf-8')
    scenarios = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        if number == 1 and line.split()[0] == 'version':
            continue
        fields = line.rstrip('\r\n').split('\t') if '\t' in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 9:
            raise InvalidMapError(
                f'{source} line {number}: expected 9 fields, got {len(fields)}: {line!r}')
        try:
            ints = [int(fields[i]) for i in (0, 2, 3, 4, 5, 6, 7)]
            optimal = float(fields[8])
        except ValueError:
            raise InvalidMapError(f'{source} line {number}: bad number in {line!r}') from None
        bucket, width, height, sx, sy, gx, gy = ints
        scenarios.append(Scenario(bucket, fields[1], width, height, sx, sy, gx, gy, optimal))
    return scenarios
