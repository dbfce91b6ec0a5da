"""
Draw a plan or a tour to a PNG file (matplotlib, an optional extra).

matplotlib is imported only when a picture is drawn, with the
non-interactive Agg canvas and without ``pyplot`` (no global figure state,
no display needed).  Install it with ``pip install 'aaco_planner[plot]'``.
"""

from __future__ import annotations

import os

import numpy as np

from .core.grid import GridMap
from .core.result import PlanResult

__all__ = ['save_plan_png', 'save_tour_png', 'PLOT_INSTALL_HINT']

#: What to tell a user whose Python lacks matplotlib.
PLOT_INSTALL_HINT = "pip install 'aaco_planner[plot]'"

# Cell classes drawn by the colour map: free, inflation, obstacle.
_FREE, _INFLATION, _OBSTACLE = 0, 1, 2
_COLOURS = ('#ffffff', '#b4b4b4', '#000000')
# The cost layer on free cells: pale to dark purple (no path colour is purple); the
# lower bound below 0 keeps the smallest costs visible against white.
_COST_COLOURS = 'Purples'
_COST_LOW, _COST_HIGH = -0.25, 1.0
# Longest side of the picture [inches] at _DPI.
_FIGURE_SIDE_IN = 10.0
_DPI = 120


def _import_matplotlib():
    """Return ``(Figure, FigureCanvasAgg, ListedColormap, colormaps)`` or raise a RuntimeError."""
    try:
        from matplotlib import colormaps
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import ListedColormap
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise RuntimeError(
            f'drawing a PNG needs matplotlib, which is not installed ({exc}); '
            f'install it with: {PLOT_INSTALL_HINT}') from None
    return Figure, FigureCanvasAgg, ListedColormap, colormaps


def _map_figure(grid_original: GridMap, grid_inflated: GridMap | None):
    """Return ``(figure, axes, extent, plan_grid)`` with the map, inflation and cost drawn."""
    Figure, FigureCanvasAgg, ListedColormap, colormaps = _import_matplotlib()
    if grid_inflated is not None and grid_inflated.shape != grid_original.shape:
        raise ValueError(f'grid_inflated shape {grid_inflated.shape} != grid_original shape '
                         f'{grid_original.shape}')
    classes = np.full(grid_original.shape, _FREE, dtype=np.uint8)
    if grid_inflated is not None:
        classes[grid_inflated.blocked] = _INFLATION
    classes[grid_original.blocked] = _OBSTACLE
    res = grid_original.resolution_m
    x0, y0 = grid_original.origin_x_m, grid_original.origin_y_m
    extent = (x0, x0 + grid_original.width * res, y0, y0 + grid_original.height * res)

    aspect = grid_original.width / grid_original.height
    if aspect >= 1.0:
        size = (_FIGURE_SIDE_IN, max(_FIGURE_SIDE_IN / aspect, 2.5) + 0.8)
    else:
        size = (max(_FIGURE_SIDE_IN * aspect, 2.5) + 1.5, _FIGURE_SIDE_IN)
    figure = Figure(figsize=size, dpi=_DPI)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot(1, 1, 1)
    axes.imshow(classes, cmap=ListedColormap(_COLOURS), vmin=0, vmax=2, origin='lower',
                extent=extent, interpolation='nearest')
    plan_grid = grid_inflated if grid_inflated is not None else grid_original
    if plan_grid.cost is not None:
        # Under the obstacles and the inflation: only free cells with a cost are shaded.
        shaded = np.ma.masked_where((classes != _FREE) | (plan_grid.cost <= 0.0),
                                    plan_grid.cost)
        if shaded.count():
            layer = axes.imshow(shaded, cmap=colormaps[_COST_COLOURS], vmin=_COST_LOW,
                                vmax=_COST_HIGH, origin='lower', extent=extent,
                                interpolation='nearest')
            bar = figure.colorbar(layer, ax=axes, fraction=0.04, pad=0.02)
            bar.set_label('cost layer', fontsize=8)
            bar.ax.set_ylim(0.0, 1.0)
    return figure, axes, extent, plan_grid


def save_plan_png(path: str | os.PathLike, grid_original: GridMap, grid_inflated: GridMap | None,
                  result: PlanResult, title: str | None = None) -> None:
    """
    Draw the map, the inflation, the raw and the smoothed path to a PNG.

    Free cells are white, obstacles black and cells blocked only by the
    inflation grey.  When the plan's grid has a cost layer (``cost``, see
    :func:`.core.inflation.planning_grid`), the free cells with a cost are
    shaded pale to dark purple by it, with a colour bar.  The raw cell path
    is a thin line, the smoothed path a thick line with its waypoints; the
    start is a green circle and the goal a red star (hollow markers show a
    requested start/goal that was moved).  Axes are world metres (y up).

    Parameters
    ----------
    path : str or path-like
        The PNG file to write.
    grid_original : GridMap
        The map before inflation.
    grid_inflated : GridMap or None
        The map the plan was made on (same shape), with its cost layer if it
        has one; None draws no inflation and the cost layer of
        ``grid_original``, if any.
    result : PlanResult
        The plan, in cells of ``grid_inflated`` (or ``grid_original``).
    title : str, optional
        Figure title; a summary of the plan when omitted.

    Raises
    ------
    RuntimeError
        When matplotlib is not installed (the message says how to install it).
    ValueError
        When the two grids differ in shape.

    Notes
    -----
    The map is one ``imshow`` image, so a 1.7 million cell map draws in
    about a second.

    """
    figure, axes, extent, plan_grid = _map_figure(grid_original, grid_inflated)
    raw_xy = plan_grid.cells_to_world(result.raw_cells)
    smooth_xy = np.asarray(result.waypoints_world, dtype=np.float64).reshape(-1, 2)
    axes.plot(raw_xy[:, 0], raw_xy[:, 1], '-', color='#1f77b4', linewidth=1.0, alpha=0.8,
              label=f'raw path ({result.raw_length_cells:.1f} cells)')
    axes.plot(smooth_xy[:, 0], smooth_xy[:, 1], '-o', color='#d62728', linewidth=2.0,
              markersize=3.0, label=f'smoothed path ({result.length_m:.2f} m)')
    start_xy = plan_grid.cell_to_world(*result.start_cell)
    goal_xy = plan_grid.cell_to_world(*result.goal_cell)
    axes.plot(*start_xy, 'o', color='#2ca02c', markersize=9, markeredgecolor='k',
              label='start')
    axes.plot(*goal_xy, '*', color='#ff7f0e', markersize=13, markeredgecolor='k',
              label='goal')
    if tuple(result.requested_start_cell) != tuple(result.start_cell):
        axes.plot(*plan_grid.cell_to_world(*result.requested_start_cell), 'o',
                  markerfacecolor='none', markeredgecolor='#2ca02c', markersize=9,
                  label='requested start')
    if tuple(result.requested_goal_cell) != tuple(result.goal_cell):
        axes.plot(*plan_grid.cell_to_world(*result.requested_goal_cell), '*',
                  markerfacecolor='none', markeredgecolor='#ff7f0e', markersize=13,
                  label='requested goal')
    if title is None:
        title = (f'{result.source} path, {result.length_cells:.1f} cells = '
                 f'{result.length_m:.2f} m, {result.time_total_s * 1000.0:.0f} ms '
                 f'({result.status})')
    _finish(figure, axes, extent, title, path)


def _finish(figure, axes, extent, title: str, path: str | os.PathLike) -> None:
    """Label the axes, add the legend and write the PNG."""
    axes.set_title(title, fontsize=10)
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')
    axes.set_xlim(extent[0], extent[1])
    axes.set_ylim(extent[2], extent[3])
    axes.set_aspect('equal')
    axes.legend(loc='best', fontsize=8, framealpha=0.85)
    figure.tight_layout()
    figure.savefig(os.fspath(path), format='png')


def save_tour_png(path: str | os.PathLike, grid_original: GridMap,
                  grid_inflated: GridMap | None, points_xy, start_xy, stops_xy,
                  order, stop_point_index, end_xy=None, title: str | None = None) -> None:
    """
    Draw the map and a tour, its stops numbered in visiting order, to a PNG.

    The map is drawn as by :func:`save_plan_png`; the tour's polyline is a
    thick line, the start a green circle, every stop a blue disc with its
    place in the visiting order (1 the first visited) and its request index
    (``#k``, the index of ``--stop``), the fixed end a red star.

    Parameters
    ----------
    path : str or path-like
        The PNG file to write.
    grid_original, grid_inflated : GridMap
        As :func:`save_plan_png`.
    points_xy : array_like, shape (N, 2)
        The tour's polyline [m].
    start_xy : pair of float
        The start [m].
    stops_xy : sequence of (x, y)
        The stops as requested [m].
    order : sequence of int
        Indices of ``stops_xy`` in visiting order.
    stop_point_index : sequence of int
        Where each visited stop (then the end) is in ``points_xy``.
    end_xy : pair of float, optional
        The fixed last stop [m].
    title : str, optional
        Figure title; the stop count and the length when omitted.

    Raises
    ------
    RuntimeError
        When matplotlib is not installed.
    ValueError
        When the two grids differ in shape.

    """
    figure, axes, extent, _ = _map_figure(grid_original, grid_inflated)
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    length_m = float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0
    axes.plot(points[:, 0], points[:, 1], '-', color='#d62728', linewidth=2.0,
              label=f'tour ({length_m:.2f} m)')
    axes.plot(*start_xy, 'o', color='#2ca02c', markersize=10, markeredgecolor='k',
              label='start', zorder=4)
    visited = np.array([stops_xy[k] for k in order], dtype=np.float64).reshape(-1, 2)
    axes.plot(visited[:, 0], visited[:, 1], 'o', color='#1f77b4', markersize=13,
              markeredgecolor='k', label='stops: visiting order (#request index)', zorder=4)
    for place, (k, (x_m, y_m)) in enumerate(zip(order, visited), start=1):
        axes.annotate(str(place), (x_m, y_m), ha='center', va='center', fontsize=7,
                      color='white', fontweight='bold', zorder=5)
        axes.annotate(f'#{k}', (x_m, y_m), xytext=(7, 7), textcoords='offset points',
                      fontsize=7, color='#1f77b4', zorder=5)
    if end_xy is not None:
        axes.plot(*end_xy, '*', color='#ff7f0e', markersize=15, markeredgecolor='k',
                  label='end', zorder=4)
    if title is None:
        title = (f'tour through {len(visited)} stop(s)'
                 f'{" and a fixed end" if end_xy is not None else ""}, {length_m:.2f} m')
    _finish(figure, axes, extent, title, path)
