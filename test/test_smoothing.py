"""Tests of aaco_planner.core.smoothing: greedy and optimal line-of-sight shortcutting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aaco_planner.core.astar import astar, path_length
from aaco_planner.core.errors import NoPathError
from aaco_planner.core.line_of_sight import (segment_is_clear, segments_clear,
                                             segments_clear_sampled)
from aaco_planner.core.smoothing import path_is_clear, smooth_path, smooth_paths


def random_walk(blocked: np.ndarray, rng, steps: int) -> np.ndarray:
    """Return a random 8-connected walk over free cells without corner cutting (revisits ok)."""
    height, width = blocked.shape
    free = np.argwhere(~blocked)
    r, c = (int(v) for v in free[rng.integers(len(free))])
    walk = [(r, c)]
    moves = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
    for _ in range(steps):
        options = []
        for dr, dc in moves:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < height and 0 <= nc < width) or blocked[nr, nc]:
                continue
            if dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]):
                continue
            options.append((nr, nc))
        if not options:
            break
        r, c = options[rng.integers(len(options))]
        walk.append((r, c))
    return np.array(walk, dtype=np.intp)


def reference_greedy(blocked, path, clear=segment_is_clear):
    """Apply the paper's rule one pair at a time: from P_i the farthest later P_j in sight."""
    path = [tuple(p) for p in path.tolist()]
    dedup = [path[0]] + [p for prev, p in zip(path, path[1:]) if p != prev]
    n = len(dedup)
    if n <= 2:
        return np.array(dedup, dtype=np.intp)
    kept, i = [0], 0
    while i < n - 1:
        nxt = i + 1
        for j in range(n - 1, i, -1):
            if clear(blocked, dedup[i], dedup[j]):
                nxt = j
                break
        kept.append(nxt)
        i = nxt
    return np.array([dedup[k] for k in kept], dtype=np.intp)


def reference_optimal_length(blocked, path) -> float:
    path = [tuple(p) for p in path.tolist()]
    dedup = [path[0]] + [p for prev, p in zip(path, path[1:]) if p != prev]
    n = len(dedup)
    best = [0.0] + [math.inf] * (n - 1)
    for j in range(1, n):
        for i in range(j):
            if i == j - 1 or segment_is_clear(blocked, dedup[i], dedup[j]):
                best[j] = min(best[j], best[i] + math.dist(dedup[i], dedup[j]))
    return best[-1]


def is_subsequence(sub: np.ndarray, seq: np.ndarray) -> bool:
    it = iter(map(tuple, seq.tolist()))
    return all(any(p == q for q in it) for p in map(tuple, sub.tolist()))


def _cases(n: int, seed: int = 0, size: int = 16, density: float = 0.2):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        blocked = rng.random((size, size)) < density
        if (~blocked).sum() < 2:
            continue
        if rng.random() < 0.5:
            path = random_walk(blocked, rng, int(rng.integers(1, 60)))
        else:
            free = np.argwhere(~blocked)
            a, b = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2))
            try:
                path, _ = astar(blocked, a, b)
            except NoPathError:
                continue
        out.append((blocked, path))
    return out


CASES = _cases(60)


@pytest.mark.parametrize('index', range(len(CASES)))
def test_greedy_exact_properties(index):
    blocked, path = CASES[index]
    before = path.copy()
    out = smooth_path(blocked, path)
    assert np.array_equal(path, before)
    assert out.dtype == np.intp and out.shape[1] == 2
    assert tuple(out[0]) == tuple(path[0]) and tuple(out[-1]) == tuple(path[-1])
    assert is_subsequence(out, path)
    if len(out) > 1:
        assert segments_clear(blocked, out[:-1], out[1:]).all()
    assert path_is_clear(blocked, out)
    assert path_length(out) <= path_length(path) + 1e-9
    assert np.array_equal(out, reference_greedy(blocked, path))


@pytest.mark.parametrize('index', range(0, len(CASES), 3))
def test_optimal_shortcut(index):
    blocked, path = CASES[index]
    greedy = smooth_path(blocked, path)
    best = smooth_path(blocked, path, shortcut='optimal')
    assert tuple(best[0]) == tuple(path[0]) and tuple(best[-1]) == tuple(path[-1])
    assert is_subsequence(best, path)
    assert path_is_clear(blocked, best)
    assert path_length(best) <= path_length(greedy) + 1e-9
    assert path_length(best) == pytest.approx(reference_optimal_length(blocked, path))


def test_optimal_beats_greedy_somewhere():
    gains = [path_length(smooth_path(b, p)) - path_length(smooth_path(b, p, shortcut='optimal'))
             for b, p in CASES]
    assert max(gains) > 1e-6


def test_greedy_shortens_somewhere():
    assert any(path_length(smooth_path(b, p)) < path_length(p) - 1e-6 for b, p in CASES)


def test_doc_example_and_open_map():
    assert smooth_path(np.zeros((3, 3), bool), [(0, 0), (0, 1), (1, 2), (2, 2)]).tolist() == \
        [[0, 0], [2, 2]]
    cells, _ = astar(np.zeros((10, 10), bool), (0, 0), (9, 3))
    assert smooth_path(np.zeros((10, 10), bool), cells).tolist() == [[0, 0], [9, 3]]


def test_corner_is_kept_around_an_obstacle():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[1:4, 2] = True
    cells, _ = astar(blocked, (2, 0), (2, 4))
    out = smooth_path(blocked, cells)
    assert len(out) > 2
    assert path_is_clear(blocked, out)


def test_none_returns_input_copy():
    blocked, path = CASES[1]
    out = smooth_path(blocked, path, mode='none')
    assert np.array_equal(out, path)
    assert out is not path
    out[0] = (-5, -5)
    assert tuple(path[0]) != (-5, -5)
    with_repeats = np.array([(0, 0), (0, 0), (0, 1)])
    assert smooth_path(np.zeros((2, 2), bool), with_repeats, mode='none').tolist() == \
        with_repeats.tolist()


def test_consecutive_repeats_dropped():
    path = np.array([(0, 0), (0, 0), (0, 1), (0, 1), (0, 2)])
    assert smooth_path(np.zeros((1, 3), bool), path).tolist() == [[0, 0], [0, 2]]
    assert smooth_path(np.zeros((1, 3), bool), [(0, 1), (0, 1)]).tolist() == [[0, 1]]


def test_short_paths():
    blocked = np.zeros((3, 3), bool)
    assert smooth_path(blocked, [(1, 1)]).tolist() == [[1, 1]]
    assert smooth_path(blocked, [(1, 1), (2, 2)]).tolist() == [[1, 1], [2, 2]]
    assert smooth_path(blocked, [(1, 1)], shortcut='optimal').tolist() == [[1, 1]]


@pytest.mark.parametrize('step', [0.5, 1.0])
def test_sampled_mode_segments_pass_sampled_test(step):
    for blocked, path in CASES:
        out = smooth_path(blocked, path, mode='sampled', step_cells=step)
        assert tuple(out[0]) == tuple(path[0]) and tuple(out[-1]) == tuple(path[-1])
        assert is_subsequence(out, path)
        assert path_length(out) <= path_length(path) + 1e-9
        if len(out) > 1:
            ok = segments_clear_sampled(blocked, out[:-1], out[1:], step)
            # A segment the sampled test refuses can only be a step between neighbours
            # (consecutive path points are in sight by contract).
            neighbours = np.abs(np.diff(out, axis=0)).max(axis=1) == 1
            assert np.all(ok | neighbours)


def test_sampled_mode_can_cut_what_exact_refuses():
    """The paper's sampled test lets smoothing through a diagonal gap; the exact one never."""
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 2] = blocked[2, 1] = True
    path = np.array([(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (3, 3)])
    # (0, 0) -> (3, 3) passes the corner point between blocked (1, 2) and (2, 1).
    sampled = smooth_path(blocked, path, mode='sampled', step_cells=0.5)
    exact = smooth_path(blocked, path, mode='exact')
    assert sampled.tolist() == [[0, 0], [3, 3]]
    assert not path_is_clear(blocked, sampled)
    assert path_is_clear(blocked, exact) and len(exact) > 2


def test_sampled_vs_exact_on_random_cases():
    found = False
    for blocked, path in _cases(200, seed=5, size=20, density=0.25):
        sampled = smooth_path(blocked, path, mode='sampled', step_cells=0.5)
        assert path_is_clear(blocked, smooth_path(blocked, path))
        if not path_is_clear(blocked, sampled):
            found = True
            break
    assert found, 'the sampled test never produced an unsafe shortcut'


def test_smooth_paths_batch_equals_single():
    paths = [p for _, p in CASES[:10]]
    blocked = CASES[0][0]
    # Paths of other maps may cross blocked cells of this one: still a valid input for
    # the batch-vs-single comparison (same rules either way).
    for shortcut in ('greedy', 'optimal'):
        batch = smooth_paths(blocked, paths, 'exact', 0.5, shortcut)
        assert len(batch) == len(paths)
        for p, b in zip(paths, batch):
            assert np.array_equal(b, smooth_path(blocked, p, 'exact', 0.5, shortcut))


def test_long_path_uses_batched_greedy():
    rng = np.random.default_rng(3)
    blocked = rng.random((60, 60)) < 0.12
    path = random_walk(blocked, rng, 600)
    assert len(path) > 160
    out = smooth_path(blocked, path)
    assert np.array_equal(out, reference_greedy(blocked, path))
    opt = smooth_path(blocked, path, shortcut='optimal')   # falls back to greedy when long
    assert path_is_clear(blocked, opt) and np.array_equal(opt, out)


def test_bad_modes():
    with pytest.raises(ValueError, match='exact'):
        smooth_path(np.zeros((3, 3), bool), [(0, 0), (1, 1), (2, 2)], mode='magic')
    with pytest.raises(ValueError, match='greedy'):
        smooth_path(np.zeros((3, 3), bool), [(0, 0), (1, 1), (2, 2)], shortcut='best')


def test_read_only_inputs():
    blocked, path = CASES[2]
    blocked = blocked.copy()
    path = path.copy()
    blocked.setflags(write=False)
    path.setflags(write=False)
    for shortcut in ('greedy', 'optimal'):
        out = smooth_path(blocked, path, shortcut=shortcut)
        assert path_is_clear(blocked, out)


def test_path_is_clear():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    assert not path_is_clear(blocked, np.zeros((0, 2), int))
    assert not path_is_clear(blocked, [(0, 0), (0, 3)])
    assert not path_is_clear(blocked, [(-1, 0), (0, 0)])
    assert not path_is_clear(blocked, [(1, 1)])
    assert path_is_clear(blocked, [(0, 0)])
    assert path_is_clear(blocked, [(0, 0), (0, 2), (2, 2)])
    assert not path_is_clear(blocked, [(0, 0), (2, 2)])
    assert not path_is_clear(blocked, [(0, 1), (1, 2)])       # corner contact
