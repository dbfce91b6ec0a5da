"""
Planning memory estimate: what one plan of the compiled engine allocates, before it starts.

The node refuses a map or a request whose estimate exceeds its memory budget
(``max_planning_memory_mb``), so a large map or an expensive request ends with
a reason up front instead of a ``MemoryError`` in the middle of a plan.

The estimate counts the arrays that grow with the map; everything else (the
path, a few hundred ants' positions) is small.  Per plan (one per worker):

* the cost-to-go field: float64 per planning cell
  (:data:`FIELD_BYTES_PER_CELL`);
* A*'s arrays: float64 g, int32 parent, uint8 flags and the heap
  (:data:`ASTAR_BYTES_PER_CELL`);
* the pheromone: float32 over free nodes x 8 moves
  (:data:`PHEROMONE_BYTES_PER_NODE`).

Per map (cached and shared by the plans on it): the node graph, an int32
``node_of`` per cell (:data:`GRAPH_BYTES_PER_CELL`) and int32 x 8 neighbours
per free node (:data:`GRAPH_BYTES_PER_NODE`).

The constants are the engine's array layout, not a measurement; re-measure
them (peak RSS of a plan minus the idle RSS, on maps of a few sizes) when the
engine changes.
"""

from __future__ import annotations

from .config import PlannerConfig

__all__ = ['FIELD_BYTES_PER_CELL', 'ASTAR_BYTES_PER_CELL', 'PHEROMONE_BYTES_PER_NODE',
           'GRAPH_BYTES_PER_CELL', 'GRAPH_BYTES_PER_NODE', 'MOVES',
           'estimate_plan_memory_mb', 'estimate_map_memory_mb', 'estimate_request_memory_mb']

#: 8-connected moves per node.
MOVES = 8
#: float64 cost-to-go per cell [B].
FIELD_BYTES_PER_CELL = 8
#: A*: float64 g (8) + int32 parent (4) + uint8 flags (1) + heap entries (~17) [B/cell].
ASTAR_BYTES_PER_CELL = 30
#: float32 pheromone on each of the 8 moves of a free node [B/node].
PHEROMONE_BYTES_PER_NODE = 4 * MOVES
#: int32 node index of every cell [B/cell].
GRAPH_BYTES_PER_CELL = 4
#: int32 neighbour index of each of the 8 moves of a free node [B/node].
GRAPH_BYTES_PER_NODE = 4 * MOVES

_MB = 1024.0 * 1024.0


def _planning_shape(height: int, width: int, free_cells: int,
                    config: PlannerConfig | None) -> tuple[int, int]:
    """Return (cells, free nodes) of the grid the search runs on (coarser with downsampling)."""
    if height < 0 or width < 0 or free_cells < 0:
        raise ValueError(f'sizes must be >= 0, got {height} x {width}, {free_cells} free')
    factor = 1 if config is None else max(1, int(config.downsample_factor))
    cells = (-(-height // factor)) * (-(-width // factor))
    # A coarse cell is free only when all its cells are: at most free / factor^2 of them.
    nodes = min(cells, -(-free_cells // (factor * factor)))
    return cells, nodes


def estimate_map_memory_mb(height: int, width: int, free_cells: int,
                           config: PlannerConfig | None = None) -> float:
    """
    Return the per-map part of the estimate: the cached node graph [MiB].

    Parameters
    ----------
    height, width : int
        Map size [cells].
    free_cells : int
        Free cells of the inflated map.
    config : PlannerConfig, optional
        Its ``downsample_factor`` shrinks the planning grid.

    """
    cells, nodes = _planning_shape(height, width, free_cells, config)
    return (GRAPH_BYTES_PER_CELL * cells + GRAPH_BYTES_PER_NODE * nodes) / _MB


def estimate_request_memory_mb(height: int, width: int, free_cells: int,
                               config: PlannerConfig | None = None) -> float:
    """Return the per-plan part of the estimate: field, A* and pheromone [MiB]."""
    cells, nodes = _planning_shape(height, width, free_cells, config)
    per_cell = FIELD_BYTES_PER_CELL + ASTAR_BYTES_PER_CELL
    return (per_cell * cells + PHEROMONE_BYTES_PER_NODE * nodes) / _MB


def estimate_plan_memory_mb(height: int, width: int, free_cells: int,
                            config: PlannerConfig | None = None) -> float:
    """
    Estimate the memory one plan needs on a map: its own arrays plus the map's graph [MiB].

    Parameters
    ----------
    height, width : int
        Map size [cells].
    free_cells : int
        Free cells of the inflated map (the colony's nodes).
    config : PlannerConfig, optional
        The plan's configuration (``downsample_factor`` > 1 plans on a coarser
        grid).  ``algorithm='astar'`` still counts the pheromone: the estimate
        is an upper bound a budget can rely on.

    Returns
    -------
    float
        Mebibytes (2**20 bytes).

    Raises
    ------
    ValueError
        If a size is negative.

    """
    return (estimate_map_memory_mb(height, width, free_cells, config)
            + estimate_request_memory_mb(height, width, free_cells, config))
