"""
The move model of the grid searches: which moves exist, what they cost, which cells they need.

Cells are ``(row, col)``.  8-connectivity (the paper's) has 4 straight moves
at cost 1 and 4 diagonal moves at cost sqrt(2); a diagonal needs both
orthogonal cells it squeezes between to be free (no corner cutting, the
Moving AI rule).  16-connectivity (ours) adds the 8 knight moves (1, 2) at
cost sqrt(5), each allowed when the two cells it crosses are free, so every
move passes the exact line-of-sight test.

With a cost layer ``cost`` (a float per cell in [0, 1)) and a weight
``cost_weight >= 0``, a move of length ``L`` costs ``L * (1 + cost_weight *
(mean cost of the cells it passes through))``: a straight or diagonal move
from ``a`` to ``b`` ``L * (1 + cost_weight * (cost[a] + cost[b]) / 2)``
(:func:`weighted_step`), a knight move the mean of ``a``, its two crossed cells
and ``b`` (:func:`weighted_knight_step`).  That is the move's exact cost
integral (its segment spends an equal length in each of those cells, and
only touches the diagonal's side cells at a corner), the one definition
every search and the ants use: symmetric, so a field computed from the goal
equals the cost of going forward, and never below ``L``, so the octile
heuristic stays admissible.

:func:`move_table` turns the moves into flat-index offsets on a padded grid
for the compiled kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

__all__ = ['CONNECTIVITIES', 'NEIGHBOUR_OFFSETS', 'STEP_COSTS', 'KNIGHT_OFFSETS',
           'KNIGHT_COSTS', 'KNIGHT_CROSSED', 'SQRT2', 'SQRT5', 'path_length',
           'move_table', 'weighted_step', 'weighted_knight_step']

SQRT2 = math.sqrt(2.0)
SQRT5 = math.sqrt(5.0)
CONNECTIVITIES = (8, 16)

#: ``(d_row, d_col)`` of the 8 moves: 4 straight, then 4 diagonal.
NEIGHBOUR_OFFSETS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1),
                              (-1, -1), (-1, 1), (1, -1), (1, 1)], dtype=np.int64)
#: Length of each move in :data:`NEIGHBOUR_OFFSETS` [cells].
STEP_COSTS = np.array([1.0] * 4 + [SQRT2] * 4)

#: ``(d_row, d_col)`` of the 8 knight moves that 16-connectivity adds.
KNIGHT_OFFSETS = np.array([(-1, -2), (-2, -1), (-1, 2), (-2, 1),
                           (1, -2), (2, -1), (1, 2), (2, 1)], dtype=np.int64)
#: Length of each knight move [cells].
KNIGHT_COSTS = np.full(8, SQRT5)


def _knight_crossed() -> NDArray[np.int64]:
    """Return the two cells each knight move crosses, relative to its source, in order."""
    crossed = np.zeros((8, 2, 2), dtype=np.int64)
    for m, (dr, dc) in enumerate(KNIGHT_OFFSETS.tolist()):
        sr, sc = int(math.copysign(1, dr)), int(math.copysign(1, dc))
        if abs(dc) == 2:
            # (dr, 2 dc) crosses (0, dc) then (dr, dc)
            crossed[m] = [(0, sc), (sr, sc)]
        else:
            # (2 dr, dc) crosses (dr, 0) then (dr, dc)
            crossed[m] = [(sr, 0), (sr, sc)]
    return crossed


#: ``KNIGHT_CROSSED[m]`` = the two cells knight move ``m`` crosses, relative to its
#: source, in the order the move passes them; both must be free.
KNIGHT_CROSSED = _knight_crossed()


def path_length(cells: NDArray[np.integer]) -> float:
    """Return the Euclidean length of a polyline of ``(row, col)`` cells [cells]."""
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    return float(np.hypot(*np.diff(cells, axis=0).T).sum())


def move_table(connectivity: int, stride: int) -> tuple[NDArray[np.int64], NDArray[np.float64],
                                                        NDArray[np.int64], NDArray[np.int64]]:
    """
    Return the moves as flat-index offsets on a grid of row length ``stride``.

    Parameters
    ----------
    connectivity : {8, 16}
        Which moves.
    stride : int
        Row length of the (padded) flat grid [cells].

    Returns
    -------
    offsets : ndarray of int64, shape (M,)
        Flat offset of each move's target.
    lengths : ndarray of float64, shape (M,)
        Length of each move [cells].
    cross_a, cross_b : ndarray of int64, shape (M,)
        Flat offsets (from the source) of two cells that must be free for the
        move: 0 and 0 (the source itself) for straight moves, the two side
        cells for diagonals, the two crossed cells (in order) for knight moves.

    Raises
    ------
    ValueError
        When ``connectivity`` is not 8 or 16.

    """
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f'connectivity must be 8 or 16, got {connectivity!r}')
    offsets, lengths, cross_a, cross_b = [], [], [], []
    for (dr, dc), length in zip(NEIGHBOUR_OFFSETS.tolist(), STEP_COSTS.tolist()):
        offsets.append(dr * stride + dc)
        lengths.append(length)
        if dr and dc:
            cross_a.append(dr * stride)
            cross_b.append(dc)
        else:
            cross_a.append(0)
            cross_b.append(0)
    if connectivity == 16:
        for (dr, dc), ((ar, ac), (br, bc)) in zip(KNIGHT_OFFSETS.tolist(),
                                                  KNIGHT_CROSSED.tolist()):
            offsets.append(dr * stride + dc)
            lengths.append(SQRT5)
            cross_a.append(ar * stride + ac)
            cross_b.append(br * stride + bc)
    return (np.array(offsets, dtype=np.int64), np.array(lengths, dtype=np.float64),
            np.array(cross_a, dtype=np.int64), np.array(cross_b, dtype=np.int64))


@kernel
def weighted_step(length, cost_weight, cost_a, cost_b):
    """Return the cost of a move of ``length`` between cells of costs ``cost_a`` and ``cost_b``."""
    return length * (1.0 + cost_weight * 0.5 * (cost_a + cost_b))


@kernel
def weighted_knight_step(cost_weight, cost_a, cost_crossed_1, cost_crossed_2, cost_b):
    """Return the cost of a knight move from ``a`` to ``b`` over its two crossed cells."""
    passed = cost_a + cost_crossed_1 + cost_crossed_2 + cost_b
    return SQRT5 * (1.0 + cost_weight * 0.25 * passed)
