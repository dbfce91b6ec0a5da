"""
Seeded random maps of the paper's sizes (Tables 1 and 2 of ALGORITHM.md).

The paper's maps are not published.  These have the same size and obstacle
count, start in the top-left cell and goal in the bottom-right cell:

* ``20x20``: 50 blocked cells (12.5 %), 10 maps, seeds 20000..20009.
* ``30x30``: 225 blocked cells (25 %, the density issue 2 states), 30 maps,
  seeds 30000..30029.

Generator: ``rng = numpy.random.default_rng(seed)``; the blocked cells are
``rng.choice`` of ``obstacle_count`` distinct cells among all cells except
start ``(0, 0)`` and goal ``(N-1, N-1)``, uniformly.  When the goal is not
reachable from the start (8-connected, no corner cutting), the same ``rng``
draws again, until it is; the number of draws is recorded.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['FAMILIES', 'PaperMap', 'random_map', 'paper_maps', 'reachable']


class Family(NamedTuple):
    """A family of random maps."""

    size: int
    obstacle_count: int
    map_count: int
    seed_base: int


FAMILIES: dict[str, Family] = {
    '20x20': Family(20, 50, 10, 20000),
    '30x30': Family(30, 225, 30, 30000),
}


class PaperMap(NamedTuple):
    """One generated map."""

    name: str
    blocked: NDArray[np.bool_]
    start: tuple[int, int]
    goal: tuple[int, int]
    seed: int
    draws: int


def reachable(blocked: NDArray[np.bool_], start: tuple[int, int]) -> NDArray[np.bool_]:
    """
    Return the cells reachable from ``start`` (8-connected, no corner cutting).

    A flood fill by numpy shifts; a diagonal step needs both side cells free.
    """
    free = ~np.asarray(blocked, dtype=bool)
    height, width = free.shape
    seen = np.zeros((height + 2, width + 2), dtype=bool)
    fp = np.zeros((height + 2, width + 2), dtype=bool)
    fp[1:-1, 1:-1] = free
    if not fp[start[0] + 1, start[1] + 1]:
        return seen[1:-1, 1:-1].copy()
    seen[start[0] + 1, start[1] + 1] = True
    inner = (slice(1, -1), slice(1, -1))
    while True:
        s = seen
        grow = s.copy()
        # Straight moves.
        grow[1:-1, 1:-1] |= s[:-2, 1:-1] | s[2:, 1:-1] | s[1:-1, :-2] | s[1:-1, 2:]
        # Diagonal moves from (r+dr, c+dc) into (r, c) need (r+dr, c) and (r, c+dc) free.
        for dr in (-1, 1):
            for dc in (-1, 1):
                src = s[1 + dr:s.shape[0] - 1 + dr, 1 + dc:s.shape[1] - 1 + dc]
                side_r = fp[1 + dr:fp.shape[0] - 1 + dr, 1:-1]
                side_c = fp[1:-1, 1 + dc:fp.shape[1] - 1 + dc]
                grow[inner] |= src & side_r & side_c
        grow &= fp
        if np.array_equal(grow, seen):
            return seen[1:-1, 1:-1].copy()
        seen = grow


def random_map(size: int, obstacle_count: int, seed: int,
               max_draws: int = 10000) -> tuple[NDArray[np.bool_], int]:
    """
    Return ``(blocked, draws)``: a connected random ``size`` x ``size`` map.

    See the module docstring for the rule.
    """
    rng = np.random.default_rng(seed)
    cells = size * size
    candidates = np.arange(1, cells - 1)
    if obstacle_count > len(candidates):
        raise ValueError(f'obstacle_count = {obstacle_count} > {len(candidates)} free cells')
    for draw in range(1, max_draws + 1):
        chosen = rng.choice(candidates, size=obstacle_count, replace=False)
        blocked = np.zeros(cells, dtype=bool)
        blocked[chosen] = True
        blocked = blocked.reshape(size, size)
        if reachable(blocked, (0, 0))[size - 1, size - 1]:
            return blocked, draw
    raise RuntimeError(f'no connected map in {max_draws} draws (seed {seed})')


def paper_maps(family: str, count: int | None = None) -> list[PaperMap]:
    """Return the first ``count`` (default all) maps of a family of :data:`FAMILIES`."""
    fam = FAMILIES[family]
    count = fam.map_count if count is None else min(count, fam.map_count)
    out = []
    for i in range(count):
        seed = fam.seed_base + i
        blocked, draws = random_map(fam.size, fam.obstacle_count, seed)
        out.append(PaperMap(f'{family}#{i}', blocked, (0, 0), (fam.size - 1, fam.size - 1),
                            seed, draws))
    return out
