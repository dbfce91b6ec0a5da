"""
Tests of aaco_planner.core.smoothing: greedy and optimal line-of-sight shortcutting.

Against one-pair-at-a-time references, the numpy smoothing the package used
before its kernels were compiled (``oracle_los``), and brute-force dynamic
programmes over all point pairs.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import oracle_los
import pytest

from aaco_planner.core import smoothing
from aaco_planner.core.astar import astar, path_length
from aaco_planner.core.errors import NoPathError
from third_party_maps import missing_maps_reason, third_party_maps_dir
from aaco_planner.core.line_of_sight import (segment_is_clear, segments_clear,
                                             segments_clear_sampled, segments_cost)
from aaco_planner.core.smoothing import path_is_clear, smooth_path, smooth_paths
from aaco_planner.core.stop import StopSignal

WAREHOUSE = third_party_maps_dir() / 'ros' / 'nav2_bringup' / 'warehouse.yaml'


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


# ---------------------------------------------------------------------------
# Agreement with the numpy smoothing of before (the oracle)


ORACLE_CASES = _cases(120, seed=21, size=24, density=0.22)


@pytest.mark.parametrize('mode', ['exact', 'sampled'])
@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
def test_equals_oracle(mode, shortcut):
    compared = 0
    for blocked, path in ORACLE_CASES:
        if shortcut == 'optimal' and len(path) > oracle_los.MATRIX_MAX_POINTS:
            continue          # the oracle was greedy there
        want = oracle_los.smooth_path(blocked, path, mode, 0.5, shortcut)
        assert np.array_equal(smooth_path(blocked, path, mode, 0.5, shortcut), want)
        compared += 1
    assert compared > 100


def test_equals_oracle_in_batches():
    blocked = ORACLE_CASES[0][0]
    paths = [p for _, p in ORACLE_CASES[:30]]
    for shortcut in ('greedy', 'optimal'):
        got = smooth_paths(blocked, paths, 'exact', 0.5, shortcut)
        want = oracle_los.smooth_paths(blocked, paths, 'exact', 0.5, shortcut)
        assert all(np.array_equal(g, w) for g, w in zip(got, want))


# ---------------------------------------------------------------------------
# Optimal: a brute-force programme over all pairs, on any length


def _must_be_free(path, i, j, cell_cost, free_span):
    """Pairs that must be cost-free: longer than free_span, between two cost-free points."""
    point_free = cell_cost[path[:, 0], path[:, 1]] == 0.0
    far = np.hypot(*(path[i] - path[j]).T.astype(np.float64)) > free_span
    return point_free[i] & point_free[j] & far


def brute_optimal(blocked, path, mode='exact', step=0.5, cell_cost=None, cost_weight=0.0,
                  free_span=math.inf):
    """Return (chain indices, weight) of the lightest visible chain, all pairs tested."""
    path = smoothing._dedupe(path)
    n = len(path)
    i, j = np.triu_indices(n, 1)
    if mode == 'exact':
        visible = segments_clear(blocked, path[i], path[j])
    else:
        visible = segments_clear_sampled(blocked, path[i], path[j], step)
    weight = np.hypot(*(path[i] - path[j]).T.astype(np.float64))
    if cost_weight > 0:
        weight = weight + cost_weight * segments_cost(cell_cost, path[i], path[j])
        # The rule: a long segment between cost-free points must touch no costly cell.
        must = _must_be_free(path, i, j, cell_cost, free_span)
        free_visible = segments_clear(blocked | (cell_cost > 0), path[i], path[j])
        visible = np.where(must, free_visible, visible)
    table = np.full((n, n), np.inf)
    table[i, j] = np.where(visible | (j == i + 1), weight, np.inf)
    best = np.full(n, np.inf)
    best[0] = 0.0
    parent = np.zeros(n, dtype=int)
    for k in range(1, n):
        totals = best[:k] + table[:k, k]
        parent[k] = int(np.argmin(totals))
        best[k] = totals[parent[k]]
    chain = [n - 1]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    return path[chain[::-1]], float(best[-1])


def _long_walks(count, seed, size=60, density=0.12, steps=600):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        blocked = rng.random((size, size)) < density
        walk = random_walk(blocked, rng, steps)
        if len(smoothing._dedupe(walk)) > 200:
            out.append((blocked, walk))
    return out


LONG_CASES = _long_walks(6, seed=3)


@pytest.mark.parametrize('index', range(0, len(CASES), 2))
def test_optimal_equals_brute_force_short(index):
    blocked, path = CASES[index]
    chain, _ = brute_optimal(blocked, path)
    assert np.array_equal(smooth_path(blocked, path, shortcut='optimal'), chain)


@pytest.mark.parametrize('index', range(len(LONG_CASES)))
@pytest.mark.parametrize('mode', ['exact', 'sampled'])
def test_optimal_equals_brute_force_long(index, mode):
    blocked, path = LONG_CASES[index]
    assert len(smoothing._dedupe(path)) > oracle_los.MATRIX_MAX_POINTS
    chain, weight = brute_optimal(blocked, path, mode)
    out, fell_back = smooth_path(blocked, path, mode, 0.5, 'optimal', return_fallback=True)
    assert fell_back is False
    assert np.array_equal(out, chain)
    greedy = smooth_path(blocked, path, mode)
    assert path_length(out) <= path_length(greedy) + 1e-9
    if mode == 'exact':
        assert path_is_clear(blocked, out)


def test_optimal_beats_greedy_on_long_paths():
    gains = [path_length(smooth_path(b, p)) - path_length(smooth_path(b, p, shortcut='optimal'))
             for b, p in LONG_CASES]
    assert min(gains) >= -1e-9 and max(gains) > 1e-3


def _warehouse_crop():
    from aaco_planner.core.inflation import inflate
    from aaco_planner.mapfiles import load_map_server_yaml
    grid = inflate(load_map_server_yaml(WAREHOUSE).to_grid(), 0.3)
    return np.array(grid.blocked[300:620, 200:520])


@pytest.mark.skipif(not WAREHOUSE.exists(),
                    reason=str(missing_maps_reason('ros', 'nav2_bringup')))
def test_optimal_equals_brute_force_on_the_warehouse():
    blocked = _warehouse_crop()
    free = np.argwhere(~blocked)
    rng = np.random.default_rng(0)
    done = 0
    while done < 2:
        a, b = (tuple(int(v) for v in free[k]) for k in rng.choice(len(free), 2))
        try:
            path, _ = astar(blocked, a, b)
        except NoPathError:
            continue
        if len(path) < 200:
            continue
        chain, _ = brute_optimal(blocked, path)
        out = smooth_path(blocked, path, shortcut='optimal')
        assert np.array_equal(out, chain) and path_is_clear(blocked, out)
        assert path_length(out) <= path_length(smooth_path(blocked, path)) + 1e-9
        done += 1


# ---------------------------------------------------------------------------
# Work cap and stop


def test_work_cap_falls_back_to_greedy_and_says_so():
    blocked, path = LONG_CASES[0]
    greedy = smooth_path(blocked, path)
    out, fell_back = smooth_path(blocked, path, shortcut='optimal', work_cap=0,
                                 return_fallback=True)
    assert fell_back is True and np.array_equal(out, greedy)
    out, fell_back = smooth_path(blocked, path, shortcut='optimal', return_fallback=True)
    assert fell_back is False and not np.array_equal(out, greedy)
    paths = [p for _, p in LONG_CASES[:3]] + [np.array([(0, 0), (0, 1)])]
    outs, flags = smooth_paths(blocked, paths, shortcut='optimal', work_cap=0,
                               return_fallback=True)
    assert flags == [True, True, True, False]        # two points need no search
    _, flags = smooth_paths(blocked, paths, shortcut='greedy', return_fallback=True)
    assert flags == [False] * 4
    assert smooth_paths(blocked, paths, mode='none', return_fallback=True)[1] == [False] * 4
    assert smooth_path(blocked, path, return_fallback=True)[1] is False


def _smoothed_prefix_then_raw(out, raw):
    """Tell whether ``out`` is a kept prefix of ``raw`` followed by all of raw's rest."""
    raw = smoothing._dedupe(raw)
    if not (is_subsequence(out, raw) and tuple(out[0]) == tuple(raw[0])
            and tuple(out[-1]) == tuple(raw[-1])):
        return False
    for k in range(len(out)):
        tail = out[k:]
        if len(tail) <= len(raw) and np.array_equal(tail, raw[len(raw) - len(tail):]) and \
                is_subsequence(out[:k + 1], raw[:len(raw) - len(tail) + 1]):
            return True
    return False


@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
def test_stop_before_start_returns_raw_paths(shortcut):
    paths = [p for _, p in CASES[:5]]
    blocked = CASES[0][0]
    with StopSignal(should_stop=lambda: True) as stop:
        outs = smooth_paths(blocked, paths, shortcut=shortcut, stop=stop)
    for out, raw in zip(outs, paths):
        assert np.array_equal(out, smoothing._dedupe(raw))


@pytest.mark.parametrize('timed', [False, pytest.param(True, marks=pytest.mark.timing)],
                         ids=['stops', 'within_half_the_time'])
def test_stop_mid_way_keeps_a_valid_path(timed):
    rng = np.random.default_rng(77)
    blocked = rng.random((90, 90)) < 0.05
    raw = random_walk(blocked, rng, 12000)
    started = time.perf_counter()
    full = smooth_path(blocked, raw, shortcut='optimal', work_cap=10**12)
    full_s = time.perf_counter() - started
    assert full_s > 0.05, 'the case is too quick to stop mid-way'
    stop_at = []

    def later():
        time.sleep(full_s / 10)
        stop_at.append(time.perf_counter())
        stop.flag[0] = 1

    for shortcut in ('optimal', 'greedy'):
        stop = StopSignal()
        stop_at.clear()
        thread = threading.Thread(target=later)
        thread.start()
        out = smooth_path(blocked, raw, shortcut=shortcut, stop=stop, work_cap=10**12)
        finished = time.perf_counter()
        thread.join()
        assert _smoothed_prefix_then_raw(out, raw)
        assert path_is_clear(blocked, out) == path_is_clear(blocked, raw)
        if shortcut == 'optimal':
            assert not np.array_equal(out, full)
            assert not timed or finished - stop_at[0] < full_s / 2  # it stopped, not finished


# ---------------------------------------------------------------------------
# Cost-aware smoothing


def _band_case():
    """Free 30 x 30 map, an L path along two edges, a cost band across the diagonal."""
    blocked = np.zeros((30, 30), dtype=bool)
    path = np.array([(0, c) for c in range(30)] + [(r, 29) for r in range(1, 30)])
    cost = np.zeros((30, 30), dtype=np.float32)
    rows, cols = np.indices(cost.shape)
    cost[np.abs(rows - cols) <= 3] = 0.9            # the band across the diagonal
    cost[0, :] = cost[:, 29] = 0.0                  # the raw path keeps off it
    return blocked, path, cost


@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
def test_cost_aware_refuses_a_shortcut_across_a_cost_band(shortcut):
    blocked, path, cost = _band_case()
    plain = smooth_path(blocked, path, shortcut=shortcut)
    assert plain.tolist() == [[0, 0], [29, 29]]       # collision-free: length-only cuts
    out = smooth_path(blocked, path, shortcut=shortcut, cell_cost=cost, cost_weight=5.0)
    assert len(out) > 2 and is_subsequence(out, path)
    weights = np.hypot(*np.diff(out, axis=0).T.astype(float)) + \
        5.0 * segments_cost(cost, out[:-1], out[1:])
    raw_weight = float(np.sum(np.hypot(*np.diff(path, axis=0).T.astype(float))))
    assert weights.sum() <= raw_weight + 1e-9
    # The band is crossed as little as the path's own points allow.
    assert segments_cost(cost, out[:-1], out[1:]).sum() < segments_cost(
        cost, plain[:-1], plain[1:]).sum() / 3


@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
@pytest.mark.parametrize('mode', ['exact', 'sampled'])
def test_cost_weight_zero_is_length_only(shortcut, mode):
    rng = np.random.default_rng(5)
    for blocked, path in CASES[:30] + LONG_CASES[:2]:
        cost = rng.random(blocked.shape).astype(np.float32) * 0.99
        plain = smooth_path(blocked, path, mode, 0.5, shortcut)
        assert np.array_equal(smooth_path(blocked, path, mode, 0.5, shortcut, cell_cost=cost,
                                          cost_weight=0.0), plain)


def reference_cost_greedy(blocked, path, cost, weight, free_span=math.inf):
    path = smoothing._dedupe(path)
    n = len(path)
    steps = np.hypot(*np.diff(path, axis=0).T.astype(float)) + \
        weight * segments_cost(cost, path[:-1], path[1:])
    raw = np.concatenate([[0.0], np.cumsum(steps)])
    costly = blocked | (cost > 0)
    kept, i = [0], 0
    while i < n - 1:
        nxt = i + 1
        for j in range(n - 1, i + 1, -1):
            if _must_be_free(path, np.array([i]), np.array([j]), cost, free_span)[0]:
                if segment_is_clear(costly, path[i], path[j]):
                    nxt = j
                    break
                continue
            if not segment_is_clear(blocked, path[i], path[j]):
                continue
            along = segments_cost(cost, [path[i]], [path[j]])[0]
            w = math.dist(path[i], path[j]) + weight * along
            replaced = raw[j] - raw[i]
            if w <= replaced + 1e-12 * (1.0 + replaced):
                nxt = j
                break
        kept.append(nxt)
        i = nxt
    return path[kept]


def _near_blocked(blocked, fall):
    """Cost 0.9 on blocked cells, falling by ``fall`` a cell (chessboard) up to 2 cells out."""
    near = np.zeros(blocked.shape, dtype=np.float32)
    padded = np.pad(blocked, 2)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            shifted = padded[2 + dr:2 + dr + blocked.shape[0], 2 + dc:2 + dc + blocked.shape[1]]
            near = np.maximum(near, shifted * (0.9 - fall * max(abs(dr), abs(dc))))
    return near


def _cost_layer(blocked, rng):
    """Cost rising near blocked cells, as an inflation layer would, plus noise."""
    near = _near_blocked(blocked, 0.3)
    return np.clip(near + 0.05 * rng.random(blocked.shape), 0, 0.99).astype(np.float32)


def _band_layer(blocked):
    """Cost only near blocked cells (an inflation band), cost-free elsewhere."""
    return _near_blocked(blocked, 0.4)


# Sparse obstacles: their cost bands leave cost-free space between, where the rule bites.
BAND_CASES = _cases(40, seed=11, size=40, density=0.02) + _long_walks(2, seed=4, density=0.03)


@pytest.mark.parametrize('free_span', [0.0, 3.0, 8.0, math.inf])
@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
def test_cost_aware_shortcuts_follow_the_free_span_rule(shortcut, free_span):
    weight = 2.0
    bites = 0
    for blocked, path in BAND_CASES:
        cost = _band_layer(blocked)
        path = smoothing._dedupe(path)
        kw = dict(shortcut=shortcut, cell_cost=cost, cost_weight=weight)
        out = smooth_path(blocked, path, free_span_cells=free_span, **kw)
        assert is_subsequence(out, path) and path_is_clear(blocked, out)
        if shortcut == 'greedy':
            assert np.array_equal(out, reference_cost_greedy(blocked, path, cost, weight,
                                                             free_span))
        else:
            _, best = brute_optimal(blocked, path, cell_cost=cost, cost_weight=weight,
                                    free_span=free_span)
            got = path_length(out) + weight * float(segments_cost(cost, out[:-1], out[1:]).sum())
            assert got == pytest.approx(best, rel=1e-9, abs=1e-9)
        weighed = smooth_path(blocked, path, free_span_cells=math.inf, **kw)
        bites += int(not np.array_equal(out, weighed))
    # The cases exercise the rule: it changes some results (none when every shortcut is weighed).
    assert (bites >= 3) if math.isfinite(free_span) else (bites == 0)


def test_free_span_refuses_a_cheap_cut_across_a_band():
    # Across the band costs little at this weight: weighed, the shortcut is taken; under
    # the rule (the default) a long shortcut between cost-free points must be cost-free.
    blocked, path, cost = _band_case()
    weighed = smooth_path(blocked, path, shortcut='optimal', cell_cost=cost, cost_weight=0.01,
                          free_span_cells=math.inf)
    assert weighed.tolist() == [[0, 0], [29, 29]]
    ruled = smooth_path(blocked, path, shortcut='optimal', cell_cost=cost, cost_weight=0.01)
    assert len(ruled) > 2
    assert float(segments_cost(cost, ruled[:-1], ruled[1:]).sum()) == 0.0
    with pytest.raises(ValueError, match='free_span_cells'):
        smooth_path(blocked, path, cell_cost=cost, cost_weight=1.0, free_span_cells=-1.0)


@pytest.mark.parametrize('weight', [0.5, 4.0])
def test_cost_aware_greedy_equals_reference(weight):
    rng = np.random.default_rng(8)
    for blocked, path in CASES[:30]:
        cost = _cost_layer(blocked, rng)
        out = smooth_path(blocked, path, cell_cost=cost, cost_weight=weight)
        assert np.array_equal(out, reference_cost_greedy(blocked, path, cost, weight))


@pytest.mark.parametrize('weight', [0.5, 4.0])
def test_cost_aware_optimal_equals_brute_force(weight):
    rng = np.random.default_rng(9)
    for blocked, path in CASES[:30] + LONG_CASES[:2]:
        cost = _cost_layer(blocked, rng)
        out = smooth_path(blocked, path, shortcut='optimal', cell_cost=cost, cost_weight=weight)
        _, best = brute_optimal(blocked, path, cell_cost=cost, cost_weight=weight)
        got = path_length(out) + weight * float(segments_cost(cost, out[:-1], out[1:]).sum())
        assert got == pytest.approx(best, rel=1e-9, abs=1e-9)
        greedy = smooth_path(blocked, path, cell_cost=cost, cost_weight=weight)
        greedy_weight = path_length(greedy) + weight * float(
            segments_cost(cost, greedy[:-1], greedy[1:]).sum())
        assert got <= greedy_weight + 1e-9
        assert is_subsequence(out, path)


def test_cost_arguments_checked():
    blocked = np.zeros((3, 3), bool)
    path = [(0, 0), (1, 1), (2, 2)]
    with pytest.raises(ValueError, match='cell_cost'):
        smooth_path(blocked, path, cost_weight=1.0)
    with pytest.raises(ValueError, match='shape'):
        smooth_path(blocked, path, cost_weight=1.0, cell_cost=np.zeros((2, 2), np.float32))
    for bad in (-1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='cost_weight'):
            smooth_path(blocked, path, cost_weight=bad, cell_cost=np.zeros((3, 3), np.float32))
    cost = np.zeros((3, 3), np.float32)
    for bad in (-1.0, float('nan')):
        with pytest.raises(ValueError, match='free_span_cells'):
            smooth_path(blocked, path, cost_weight=1.0, cell_cost=cost, free_span_cells=bad)
    wrong = dict(cost_run=np.zeros((2, 2), np.uint8), costly_cells=np.zeros((2, 2), bool))
    for name, array in wrong.items():
        with pytest.raises(ValueError, match=f'{name} shape'):
            smooth_paths(blocked, [path], cost_weight=1.0, cell_cost=cost, **{name: array})


# ---------------------------------------------------------------------------
# Paths smoothed together share work, never results


def _variants(blocked, base, rng, count):
    """Paths sharing first and/or last points with ``base`` (and duplicates, prefixes)."""
    n = len(base)
    out = [base, base.copy(), base[: n // 2], base[n // 3:]]
    for _ in range(count):
        a, b = sorted(int(v) for v in rng.integers(1, n - 1, size=2))
        detour = random_walk(blocked, rng, int(rng.integers(1, 40)))
        choice = rng.integers(4)
        if choice == 0:
            out.append(np.concatenate([base[:a], detour, base[b:]]))
        elif choice == 3:
            out.append(np.concatenate([base[:a], detour, base[a:]]))
        elif choice == 1:
            out.append(np.concatenate([base[:a], detour]))
        else:
            out.append(np.concatenate([detour, base[b:]]))
    return out


@pytest.mark.parametrize('mode', ['exact', 'sampled'])
@pytest.mark.parametrize('shortcut', ['greedy', 'optimal'])
@pytest.mark.parametrize('weight', [0.0, 2.0])
def test_batch_with_shared_parts_equals_single(mode, shortcut, weight):
    rng = np.random.default_rng(31)
    for blocked, base in LONG_CASES[:3] + [c for c in CASES if len(c[1]) > 30][:5]:
        cost = _cost_layer(blocked, rng)
        # Jumps between far points too: consecutive points that do not see each other.
        jumpy = np.concatenate([base, random_walk(blocked, rng, 30), base[::-1]])
        paths = _variants(blocked, base, rng, 12) + _variants(blocked, jumpy, rng, 12)
        kwargs = dict(cell_cost=cost, cost_weight=weight)
        batch = smooth_paths(blocked, paths, mode, 0.5, shortcut, **kwargs)
        for path, got in zip(paths, batch):
            assert np.array_equal(got, smooth_path(blocked, path, mode, 0.5, shortcut,
                                                   **kwargs))


def test_batch_donor_step_taken_by_contract_is_not_in_sight():
    # q's step from A to B crosses the wall (taken by contract, never in sight);
    # k has A, then D, then q's points from B on: from A, k must keep D, not B.
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[:, 2] = True
    q = np.array([(0, 0), (0, 4), (1, 4), (2, 4)])
    k = np.array([(0, 0), (1, 0), (0, 4), (1, 4), (2, 4)])
    assert smooth_path(blocked, k).tolist()[:2] == [[0, 0], [1, 0]]
    for shortcut in ('greedy', 'optimal'):
        batch = smooth_paths(blocked, [q, k], shortcut=shortcut)
        assert [b.tolist() for b in batch] == [smooth_path(blocked, p, shortcut=shortcut).tolist()
                                               for p in (q, k)]


def test_batch_cost_refusals_are_not_shared():
    # q refuses the diagonal across the band; k, with a long loop inserted, takes it
    # (its raw sub-path now weighs more): a refusal of q's must not carry over.
    blocked, q, cost = _band_case()
    loop = [(r, 15) for r in range(1, 21)] + [(r, 15) for r in range(19, 0, -1)]
    k = np.concatenate([q[:16], np.array(loop), q[15:]])
    # Every shortcut weighed (free_span inf): a long one between cost-free points may
    # cross the band when that weighs less.
    kw = dict(cell_cost=cost, cost_weight=1.0, free_span_cells=math.inf)
    alone = [smooth_path(blocked, p, **kw) for p in (q, k)]
    assert len(alone[0]) > 2 and alone[1].tolist()[:2] != alone[0].tolist()[:2]
    batch = smooth_paths(blocked, [q, k], **kw)
    assert [b.tolist() for b in batch] == [a.tolist() for a in alone]


# ---------------------------------------------------------------------------
# Programmes kept from one call and lent to a later path with the same first points


def _diverging(path, cut):
    """Return the first ``cut`` points of ``path``, then back the way it came (a new way on)."""
    return np.vstack([path[:cut], path[cut - 2::-1][:80]])


@pytest.mark.parametrize('index', range(0, len(LONG_CASES), 2))
@pytest.mark.parametrize('mode, weight', [('exact', 0.0), ('exact', 2.0), ('sampled', 0.0)])
def test_a_programme_lends_its_first_points_and_changes_no_result(index, mode, weight):
    blocked, path = LONG_CASES[index]
    path = smoothing._dedupe(path)
    cost = np.random.default_rng(index).random(blocked.shape).astype(np.float32) * 0.9
    kw = dict(cell_cost=cost, cost_weight=weight)
    _, (programme,) = smooth_paths(blocked, [path], mode, 0.5, 'optimal',
                                   return_programmes=True, **kw)
    assert programme is not None and len(programme.points) == len(path)
    later = _diverging(path, len(path) // 2)
    want = smooth_path(blocked, later, mode, 0.5, 'optimal', **kw)
    (got,), (again,) = smooth_paths(blocked, [later], mode, 0.5, 'optimal',
                                    programme=programme, return_programmes=True, **kw)
    assert np.array_equal(got, want)
    # Its own programme is whole: the lent part plus what it ran itself.
    _, (fresh,) = smooth_paths(blocked, [later], mode, 0.5, 'optimal',
                               return_programmes=True, **kw)
    np.testing.assert_array_equal(again.parent, fresh.parent)
    np.testing.assert_allclose(again.best, fresh.best, rtol=1e-12)


def test_a_programme_is_used_only_with_its_own_settings():
    blocked, path = LONG_CASES[0]
    path = smoothing._dedupe(path)
    _, (programme,) = smooth_paths(blocked, [path], 'exact', 0.5, 'optimal',
                                   return_programmes=True)
    # A forged programme (every point one step from the start) shows whether it was read.
    forged = smoothing.OptimalProgramme(programme.points, np.zeros_like(programme.best),
                                        np.zeros_like(programme.parent), programme.witness,
                                        programme.key)
    later = _diverging(path, len(path) // 2)
    honest = smooth_path(blocked, later, 'exact', 0.5, 'optimal')
    (lent,) = smooth_paths(blocked, [later], 'exact', 0.5, 'optimal', programme=forged)
    assert not np.array_equal(lent, honest)
    cost = np.zeros(blocked.shape, dtype=np.float32)
    for other in (dict(mode='sampled'), dict(cost_weight=1.0, cell_cost=cost)):
        mode = other.pop('mode', 'exact')
        want = smooth_path(blocked, later, mode, 0.5, 'optimal', **other)
        (got,) = smooth_paths(blocked, [later], mode, 0.5, 'optimal', programme=forged,
                              **other)
        assert np.array_equal(got, want)
    # Greedy has no programme to take.
    assert np.array_equal(smooth_paths(blocked, [later], 'exact', 0.5, 'greedy',
                                       programme=forged)[0],
                          smooth_path(blocked, later, 'exact', 0.5, 'greedy'))
