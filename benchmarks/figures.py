"""Figures like the paper's Figs 1-6 (path on the map, convergence) and the scale curve."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['path_and_convergence', 'scale_curve']


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def path_and_convergence(rep: dict[str, Any], family: str, out: Path) -> Path:
    """Draw the map with traditional ACO's and A*-ACO's paths, and both convergence curves."""
    plt = _plt()
    pm = rep['map']
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    styles = {'traditional ACO': ('tab:red', 'traditional ACO'),
              'A*-ACO': ('tab:blue', 'A*-ACO')}
    for ax, label in zip(axes[:2], ('traditional ACO', 'A*-ACO')):
        run = rep['runs'].get(label)
        ax.imshow(pm.blocked, cmap='Greys', origin='upper', interpolation='nearest')
        ax.set_title(f'{family} map 0 (seed {pm.seed}): {label}')
        if run is None or not run.ok:
            continue
        raw = np.asarray(run.raw_cells)
        way = np.asarray(run.waypoints)
        color = styles[label][0]
        ax.plot(raw[:, 1], raw[:, 0], '-', color=color, alpha=0.45, lw=1.5,
                label=f'raw {run.raw_length_cells:.2f}')
        if label == 'A*-ACO':
            ax.plot(way[:, 1], way[:, 0], 'o-', color='tab:green', lw=2,
                    label=f'smoothed {run.length_cells:.2f}')
        opt = rep.get('any_angle_path')
        if opt is not None and len(opt):
            ax.plot(opt[:, 1], opt[:, 0], '--', color='tab:purple', lw=1.2,
                    label=f'any-angle optimum {rep["limits"]["any_angle"]:.2f}')
        ax.plot(*pm.start[::-1], 'g^', ms=9)
        ax.plot(*pm.goal[::-1], 'r*', ms=12)
        ax.legend(loc='lower left', fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    ax = axes[2]
    for label, (color, name) in styles.items():
        run = rep['runs'].get(label)
        if run is None or not run.ok:
            continue
        hist = np.asarray(run.history, dtype=float)
        ax.plot(np.arange(1, len(hist) + 1), hist, '-', color=color, label=f'{name} (raw best)')
    lim = rep['limits']
    ax.axhline(lim['octile'], color='k', ls=':', label=f'8-connected optimum {lim["octile"]:.2f}')
    ax.axhline(lim['centre'], color='tab:green', ls='--',
               label=f'best strict cell-centre path {lim["centre"]:.2f}')
    ax.axhline(lim['any_angle'], color='tab:purple', ls='-.',
               label=f'any-angle optimum {lim["any_angle"]:.2f}')
    ax.set_xlabel('iteration')
    ax.set_ylabel('best path length so far [cells]')
    ax.set_title('convergence (seed 0)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / f'path_convergence_{family}.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def scale_curve(data: list[dict[str, Any]], out: Path) -> Path:
    """Draw planning time (and its split) against the number of free cells."""
    plt = _plt()
    ok = sorted((d for d in data if 'error' not in d), key=lambda d: d['free'])
    free = np.array([d['free'] for d in ok], dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    ax = axes[0]
    ax.loglog(free, [d['aaco']['total_s'] for d in ok], 'o-', label='A*-ACO total')
    ax.loglog(free, [d['aaco']['astar_s'] for d in ok], 's--', label='A*-ACO: A*')
    ax.loglog(free, [d['aaco']['colony_s'] for d in ok], '^--', label='A*-ACO: colony')
    ax.loglog(free, [max(d['aaco']['smoothing_s'], 1e-6) for d in ok], 'v--',
              label='A*-ACO: smoothing')
    ax.loglog(free, [d['astar_smooth']['total_s'] for d in ok], 'k.-', label='A* + smoothing')
    for d, x in zip(ok, free):
        ax.annotate(d['name'], (x, d['aaco']['total_s']), fontsize=7, rotation=20)
    ax.set_xlabel('free cells')
    ax.set_ylabel('median planning time [s]')
    ax.set_title('planning time vs map size')
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.loglog(free, [d['tracemalloc_peak_mb'] for d in ok], 'o-', label='tracemalloc peak')
    ax.loglog(free, [d['rss_peak_mb'] for d in ok], 's-', label='process peak RSS')
    ax.set_xlabel('free cells')
    ax.set_ylabel('MB')
    ax.set_title('memory vs map size')
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / 'scale.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
