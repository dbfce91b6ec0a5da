"""
The colony's heuristics: a small registry, one entry per rule.

Each entry names how the heuristic ``eta`` of a move i -> j is computed and
which key orders the moves for pruning (improvement 5: keep the K best).
The paper's three heuristics depend on the target cell j alone (Euclidean
distances); ``detour`` (ours) depends on the move and needs the exact
cost-to-go field D from the goal (:func:`aaco_planner.core.field.cost_to_go`):

``goal``
    ``eta_j = 1 / d(j, E)`` (the paper's section 3.2 baseline; the goal itself
    counts as half a cell away, since ``1 / 0`` has no value).
``bidirectional``
    ``eta_j = 1 / (d(S, j) + d(j, E))``.
``bidirectional_enhanced``
    ``eta_j = 1 / (w_start d(S, j) + w_goal d(j, E) + epsilon)**gamma``.
``detour`` (ours, the default)
    ``eta_ij = 1 / (1 + c_ij + D_j - D_i)**beta``: the detour of the move, 0
    for a move on an optimal path, whatever the distance to the goal.  With
    ``d(j, E)`` in the thousands of cells the paper's heuristics differ by
    about ``beta * dd / d`` (half a percent) between neighbours, so ants are
    random walks that trap themselves; the detour does not fade with distance.

The paper's heuristics prune by the Euclidean distance of j to the goal (its
rule); ``detour`` prunes by the detour.  The compiled ant walk evaluates them
on the fly from the entry's ``code`` (no per-plan tables).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['Heuristic', 'HEURISTIC_REGISTRY', 'heuristic_log_eta']


class Heuristic(NamedTuple):
    """One heuristic rule of the colony."""

    name: str
    #: The rule's number inside the compiled ant walk.
    code: int
    #: True when it needs the exact cost-to-go field from the goal.
    needs_field: bool
    description: str


HEURISTIC_REGISTRY: dict[str, Heuristic] = {h.name: h for h in (
    Heuristic('goal', 0, False, 'the paper\'s eta_j = 1/d(j,E)'),
    Heuristic('bidirectional', 1, False, 'the paper\'s eta_j = 1/(d(S,j)+d(j,E))'),
    Heuristic('bidirectional_enhanced', 2, False,
              'the paper\'s eta_j = 1/(w_start d(S,j) + w_goal d(j,E) + epsilon)^gamma'),
    Heuristic('detour', 3, True,
              'ours: eta_ij = 1/(1 + c_ij + D_j - D_i)^beta with D the exact cost-to-go '
              'to the goal; alive on maps of any size'),
)}


def heuristic_log_eta(cells: NDArray[np.integer], start: tuple[int, int],
                      goal: tuple[int, int], name: str, *, w_start: float = 0.1,
                      w_goal: float = 1.0, epsilon: float = 1.0,
                      gamma: float = 3.0) -> NDArray[np.float64]:
    """
    Return ``log(eta_j)`` of the paper's node heuristics for ``(row, col)`` cells.

    The reference the compiled walk is tested against (``detour`` is a move
    heuristic and has no per-node value).  Logarithms, because ``eta**beta``
    can overflow or underflow float64 within the allowed ranges while the
    ratios that decide a move cannot.
    """
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    d_goal = np.hypot(cells[:, 0] - goal[0], cells[:, 1] - goal[1])
    d_start = np.hypot(cells[:, 0] - start[0], cells[:, 1] - start[1])
    if name == 'goal':
        return -np.log(np.maximum(d_goal, 0.5))
    if name == 'bidirectional':
        return -np.log(np.maximum(d_start + d_goal, 0.5))
    if name == 'bidirectional_enhanced':
        base = w_start * d_start + w_goal * d_goal + epsilon
        return -gamma * np.log(np.maximum(base, 1e-9))
    raise ValueError(f'{name!r} is not a node heuristic of the paper')
