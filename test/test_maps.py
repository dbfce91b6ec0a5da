"""Tests of aaco_planner.core.maps: map_server YAML + PGM/PNG and Moving AI loaders."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.maps import (bundled_map_path, load_map_server_yaml, load_movingai_map,
                                    load_movingai_scenarios, MapServerMap, missing_maps_reason,
                                    parse_map_yaml, read_pgm, third_party_maps_dir)

# One lookup for tests and benchmarks: $AACO_MAPS_DIR or ../shared/maps beside the checkout.
ROS_MAPS = third_party_maps_dir() / 'ros'
MOVINGAI_MAPS = third_party_maps_dir() / 'movingai'
NO_ROS_MAPS = missing_maps_reason('ros')
NO_MOVINGAI_MAPS = missing_maps_reason('movingai')

# (yaml relative to ros/, width, height, resolution) from shared/maps/SOURCES.md.
ROS_MAP_TABLE = [
    ('turtlebot3/map.yaml', 384, 384, 0.05),
    ('nav2_bringup/warehouse.yaml', 1006, 1674, 0.03),
    ('nav2_bringup/depot.yaml', 604, 307, 0.05),
    ('nav2_bringup/tb3_sandbox.yaml', 384, 384, 0.05),
    ('aws_small_warehouse/map.yaml', 1536, 1504, 0.02),
]
# (name, width, height); the 32 x 32 sizes are in the names.
MOVINGAI_TABLE = [
    ('warehouse-10-20-10-2-1', 161, 63),
    ('random-32-32-20', 32, 32),
    ('room-32-32-4', 32, 32),
    ('maze-32-32-2', 32, 32),
    ('den312d', 65, 81),
]


# ---------------------------------------------------------------------------
# helpers


def write_pgm(path: Path, pixels, maxval: int = 255, *, binary: bool = True,
              comments: bool = False) -> Path:
    """Write ``pixels`` (rows top first) as a PGM file."""
    pixels = np.asarray(pixels)
    height, width = pixels.shape
    sep = b'\n# a comment\n' if comments else b'\n'
    header = (b'P5' if binary else b'P2') + sep + str(width).encode() + sep \
        + str(height).encode() + sep + str(maxval).encode() + b'\n'
    if binary:
        dtype = '>u2' if maxval > 255 else 'u1'
        body = pixels.astype(dtype).tobytes()
    else:
        body = b'# pixel comment\n'.join(
            b' '.join(str(int(v)).encode() for v in row) + b'\n' for row in pixels)
    path.write_bytes(header + body)
    return path


def write_map(tmp_path: Path, pixels, *, maxval: int = 255, name: str = 'm',
              extra: str = '', **keys) -> Path:
    """Write a PGM and a YAML naming it; ``keys`` override the YAML values."""
    write_pgm(tmp_path / f'{name}.pgm', pixels, maxval)
    values = {'image': f'{name}.pgm', 'resolution': '0.05', 'origin': '[-1.0, 2.5, 0.0]',
              'negate': '0', 'occupied_thresh': '0.65', 'free_thresh': '0.196'}
    values.update({k: str(v) for k, v in keys.items()})
    text = ''.join(f'{k}: {v}\n' for k, v in values.items() if v != 'DROP') + extra
    path = tmp_path / f'{name}.yaml'
    path.write_text(text)
    return path


def reference_cell(pixel: int, maxval: int, mode: str, negate: bool, occ_t: float,
                   free_t: float) -> int:
    """Scalar restatement of nav2 map_io's per-pixel rule, for cross-checks."""
    shade = pixel / maxval
    if mode == 'raw':
        value = math.floor(shade * 255 + 0.5)
        return value if 0 <= value <= 100 else -1
    occ = shade if negate else 1.0 - shade
    if occ > occ_t:
        return 100
    if occ < free_t:
        return 0
    if mode == 'trinary':
        return -1
    return int(round((occ - free_t) / (occ_t - free_t) * 100.0))


# ---------------------------------------------------------------------------
# YAML parsing


def test_parse_yaml_flat_keys_comments_quotes_and_lists():
    text = ('# header comment\n---\nimage: "my map #1.pgm"  # trailing\n'
            "mode: 'scale'\norigin: [ -1.5 , 2,0 ]\n\nresolution: 0.05\n")
    values = parse_map_yaml(text)
    assert values == {'image': 'my map #1.pgm', 'mode': 'scale',
                      'origin': ['-1.5', '2', '0'], 'resolution': '0.05'}


@pytest.mark.parametrize('text, fragment', [
    ('image: a.pgm\nimage: b.pgm\n', 'twice'),
    ('image a.pgm\n', 'key: value'),
    ('origin:\n  - 1\n', 'indented'),
    ('origin: [1, 2\n', 'unterminated list'),
    ('image: "a.pgm\n', 'unterminated quoted'),
])
def test_parse_yaml_rejects_unsupported_or_broken_lines(text, fragment):
    with pytest.raises(InvalidMapError, match=fragment):
        parse_map_yaml(text, 'x.yaml')


# ---------------------------------------------------------------------------
# map_server semantics


def test_trinary_thresholds_are_strict_like_map_server(tmp_path):
    # maxval 4 makes occ exactly 1, 0.75, 0.5, 0.25, 0: the thresholds are hit exactly.
    path = write_map(tmp_path, [[0, 1, 2, 3, 4]], maxval=4, occupied_thresh=0.75,
                     free_thresh=0.25)
    loaded = load_map_server_yaml(path)
    assert loaded.data.tolist() == [[100, -1, -1, -1, 0]]
    assert loaded.data.dtype == np.int8
    assert loaded.mode == 'trinary'


def test_negate_swaps_black_and_white(tmp_path):
    path = write_map(tmp_path, [[0, 1, 2, 3, 4]], maxval=4, occupied_thresh=0.7,
                     free_thresh=0.3, negate=1)
    assert load_map_server_yaml(path).data.tolist() == [[0, 0, -1, 100, 100]]
    path = write_map(tmp_path, [[0, 1, 2, 3, 4]], maxval=4, occupied_thresh=0.7,
                     free_thresh=0.3, negate='true', name='b')
    loaded = load_map_server_yaml(path)
    assert loaded.negate is True
    assert loaded.data.tolist() == [[0, 0, -1, 100, 100]]


def test_typical_map_saver_values(tmp_path):
    # map_saver writes 0 occupied, 254 free, 205 unknown.
    path = write_map(tmp_path, [[0, 254, 205, 255]])
    assert load_map_server_yaml(path).data.tolist() == [[100, 0, -1, 0]]


def test_scale_mode_maps_linearly_between_thresholds(tmp_path):
    # maxval 10: occ = 1, 0.8, 0.7, 0.5, 0.2, 0 for pixels 0, 2, 3, 5, 8, 10.
    path = write_map(tmp_path, [[0, 2, 3, 5, 8, 10]], maxval=10, mode='scale',
                     occupied_thresh=0.8, free_thresh=0.2)
    assert load_map_server_yaml(path).data.tolist() == [[100, 100, 83, 50, 0, 0]]


def test_raw_mode_keeps_pixel_values_and_ignores_negate(tmp_path):
    path = write_map(tmp_path, [[0, 50, 100, 101, 255]], mode='raw', negate=1)
    assert load_map_server_yaml(path).data.tolist() == [[0, 50, 100, -1, -1]]


@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('negate', [0, 1])
def test_every_8bit_value_matches_the_scalar_rule(tmp_path, mode, negate):
    pixels = np.arange(256).reshape(16, 16)
    path = write_map(tmp_path, pixels, mode=mode, negate=negate, occupied_thresh=0.65,
                     free_thresh=0.196)
    loaded = load_map_server_yaml(path)
    expected = [[reference_cell(int(v), 255, mode, bool(negate), 0.65, 0.196) for v in row]
                for row in pixels[::-1]]
    assert loaded.data.tolist() == expected


def test_rows_are_flipped_so_row0_is_the_bottom(tmp_path):
    # The top image row is black (occupied); OccupancyGrid row 0 is the bottom.
    path = write_map(tmp_path, [[0, 0, 0], [254, 254, 254]])
    loaded = load_map_server_yaml(path)
    assert loaded.data.tolist() == [[0, 0, 0], [100, 100, 100]]
    grid = loaded.to_grid()
    assert grid.blocked[1].all() and not grid.blocked[0].any()
    # The occupied top row has the larger world y.
    assert grid.cell_to_world(1, 0)[1] > grid.cell_to_world(0, 0)[1]


def test_geometry_and_to_grid(tmp_path):
    path = write_map(tmp_path, [[205, 0], [254, 254]], resolution=0.5, origin='[-1.0, 2.5, 0]')
    loaded = load_map_server_yaml(path)
    assert isinstance(loaded, MapServerMap)
    assert (loaded.width, loaded.height) == (2, 2)
    assert (loaded.resolution_m, loaded.origin_x_m, loaded.origin_y_m,
            loaded.origin_yaw_rad) == (0.5, -1.0, 2.5, 0.0)
    assert loaded.image_path == tmp_path / 'm.pgm'
    assert not loaded.data.flags.writeable
    grid = loaded.to_grid()
    assert grid.blocked.tolist() == [[False, False], [True, True]]
    assert grid.cell_to_world(0, 0) == (-0.75, 2.75)
    assert loaded.to_grid(allow_unknown=True).blocked.tolist() == [[False, False],
                                                                   [False, True]]


def test_to_grid_occupied_threshold_on_scale_map(tmp_path):
    path = write_map(tmp_path, [[3, 5]], maxval=10, mode='scale', occupied_thresh=0.8,
                     free_thresh=0.2)
    loaded = load_map_server_yaml(path)  # values 83 and 50
    assert loaded.to_grid(occupied_threshold=65).blocked.tolist() == [[True, False]]
    assert loaded.to_grid(occupied_threshold=50).blocked.tolist() == [[True, True]]
    assert loaded.to_grid(occupied_threshold=90).blocked.tolist() == [[False, False]]


def test_rotated_map_loads_but_to_grid_refuses_it(tmp_path):
    path = write_map(tmp_path, [[254]], origin='[0, 0, 0.5]')
    loaded = load_map_server_yaml(path)
    assert loaded.origin_yaw_rad == 0.5
    with pytest.raises(InvalidMapError, match='yaw'):
        loaded.to_grid()


def test_image_paths_quoted_relative_subfolder_and_absolute(tmp_path):
    sub = tmp_path / 'img dir'
    sub.mkdir()
    write_pgm(sub / 'a b.pgm', [[0, 254]])
    (tmp_path / 'rel.yaml').write_text(
        'image: "img dir/a b.pgm"\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n'
        'occupied_thresh: 0.65\nfree_thresh: 0.196\n')
    assert load_map_server_yaml(tmp_path / 'rel.yaml').data.tolist() == [[100, 0]]
    other = tmp_path / 'elsewhere'
    other.mkdir()
    (other / 'abs.yaml').write_text(
        f"image: '{sub / 'a b.pgm'}'\nresolution: 1\norigin: [0, 0, 0]\nnegate: false\n"
        'occupied_thresh: 0.65\nfree_thresh: 0.196\nunrelated_key: ignored\n')
    assert load_map_server_yaml(str(other / 'abs.yaml')).data.tolist() == [[100, 0]]


# ---------------------------------------------------------------------------
# PGM reading


def test_pgm_header_comments_binary_and_ascii(tmp_path):
    pixels = np.array([[0, 10, 20], [200, 254, 255]])
    for binary in (True, False):
        path = write_pgm(tmp_path / f'c{binary}.pgm', pixels, binary=binary, comments=True)
        read, maxval = read_pgm(path)
        assert maxval == 255
        assert read.tolist() == pixels.tolist()
    # A comment glued to a token and a comment right after the magic number.
    path = tmp_path / 'glued.pgm'
    path.write_bytes(b'P2# c\n2#w\n 1 # h\n255\n7 8\n')
    assert read_pgm(path)[0].tolist() == [[7, 8]]


def test_pgm_16bit_binary_is_big_endian(tmp_path):
    pixels = np.array([[0, 256, 65535], [1, 32768, 65534]])
    path = write_pgm(tmp_path / 'w.pgm', pixels, maxval=65535)
    read, maxval = read_pgm(path)
    assert maxval == 65535
    assert read.tolist() == pixels.tolist()


def test_16bit_map_uses_maxval_for_the_shade(tmp_path):
    # 65535 white, 0 black, 32768 mid grey (unknown).
    path = write_map(tmp_path, [[0, 65535, 32768]], maxval=65535)
    assert load_map_server_yaml(path).data.tolist() == [[100, 0, -1]]


@pytest.mark.parametrize('content, fragment', [
    (b'P6\n1 1\n255\n\x00\x00\x00', 'not a greyscale PGM'),
    (b'P5\n2 2\n255\n\x00\x00\x00', 'too short'),
    (b'P5\n2 x\n255\n\x00\x00', 'height must be an integer'),
    (b'P5\n0 2\n255\n', 'width must be > 0'),
    (b'P5\n1 1\n70000\n\x00\x00', 'maxval'),
    (b'P5\n1 1', 'truncated'),
    (b'P2\n2 1\n10\n3 11\n', 'exceeds maxval'),
    (b'P2\n2 1\n10\n3\n', 'too short'),
    (b'P2\n2 1\n10\n3 x\n', 'integers'),
])
def test_bad_pgm_is_an_invalid_map(tmp_path, content, fragment):
    path = tmp_path / 'bad.pgm'
    path.write_bytes(content)
    with pytest.raises(InvalidMapError, match=fragment):
        read_pgm(path)


def test_max_cells_is_checked_from_the_header(tmp_path):
    path = write_map(tmp_path, np.zeros((4, 5), dtype=int))
    with pytest.raises(InvalidMapError, match='exceeds max_map_cells'):
        load_map_server_yaml(path, max_cells=19)
    assert load_map_server_yaml(path, max_cells=20).data.shape == (4, 5)


# ---------------------------------------------------------------------------
# YAML errors


def test_missing_files(tmp_path):
    with pytest.raises(InvalidMapError, match='map YAML not found'):
        load_map_server_yaml(tmp_path / 'nope.yaml')
    path = write_map(tmp_path, [[0]])
    (tmp_path / 'm.pgm').unlink()
    with pytest.raises(InvalidMapError, match='map image not found'):
        load_map_server_yaml(path)


@pytest.mark.parametrize('key', ['image', 'resolution', 'origin', 'occupied_thresh',
                                 'free_thresh', 'negate'])
def test_missing_key_is_named(tmp_path, key):
    path = write_map(tmp_path, [[0]], **{key: 'DROP'})
    with pytest.raises(InvalidMapError, match=f'missing key.*{key}'):
        load_map_server_yaml(path)


@pytest.mark.parametrize('keys, fragment', [
    ({'resolution': 'abc'}, 'resolution must be a number'),
    ({'resolution': '0'}, 'resolution must be > 0'),
    ({'resolution': 'nan'}, 'resolution must be finite'),
    ({'origin': '[1, 2]'}, 'origin must be a list'),
    ({'origin': '5'}, 'origin must be a list'),
    ({'origin': '[1, b, 0]'}, 'origin must be a number'),
    ({'occupied_thresh': '1.5'}, r'occupied_thresh must be in \[0, 1\]'),
    ({'free_thresh': '0.7'}, 'free_thresh = 0.7 must be <= occupied_thresh'),
    ({'negate': 'maybe'}, 'negate must be'),
    ({'mode': 'fancy'}, 'mode must be one of'),
    ({'mode': 'scale', 'free_thresh': '0.65'}, 'scale mode needs'),
    ({'image': '""'}, 'image must be a non-empty'),
])
def test_bad_yaml_values_are_named(tmp_path, keys, fragment):
    path = write_map(tmp_path, [[0]], **keys)
    with pytest.raises(InvalidMapError, match=fragment):
        load_map_server_yaml(path)


# ---------------------------------------------------------------------------
# Moving AI


MOVINGAI_TEXT = """type octile
height 3
width 4
map
.@T.
GSOW
....
"""


def test_movingai_map_terrain_and_row_convention(tmp_path):
    path = tmp_path / 'small.map'
    path.write_text(MOVINGAI_TEXT)
    grid = load_movingai_map(path)
    assert grid.shape == (3, 4)
    assert (grid.resolution_m, grid.origin_x_m, grid.origin_y_m) == (1.0, 0.0, 0.0)
    # Row = Moving AI y from the top (no flip): the file's first line is row 0.
    assert grid.blocked.tolist() == [[False, True, True, False],
                                     [False, False, True, True],
                                     [False, False, False, False]]


def test_movingai_windows_line_endings(tmp_path):
    path = tmp_path / 'crlf.map'
    path.write_bytes(MOVINGAI_TEXT.replace('\n', '\r\n').encode())
    assert load_movingai_map(path).blocked[0].tolist() == [False, True, True, False]


@pytest.mark.parametrize('text, fragment', [
    (MOVINGAI_TEXT.replace('GSOW', 'GSOX'), "unknown terrain character 'X' at x=3, y=1"),
    (MOVINGAI_TEXT.replace('GSOW', 'GSO'), 'row y=1 has 3 characters'),
    (MOVINGAI_TEXT.replace('height 3', 'height 4'), '3 map rows, header says height 4'),
    (MOVINGAI_TEXT.replace('width 4', 'width four'), 'width must be an integer'),
    (MOVINGAI_TEXT.replace('height 3\n', ''), 'missing "height"'),
    (MOVINGAI_TEXT.replace('map\n', ''), 'no "map" line'),
    (MOVINGAI_TEXT + '....\n', 'after the 3 map rows'),
])
def test_bad_movingai_map(tmp_path, text, fragment):
    path = tmp_path / 'bad.map'
    path.write_text(text)
    with pytest.raises(InvalidMapError, match=fragment):
        load_movingai_map(path)


def test_movingai_missing_file(tmp_path):
    with pytest.raises(InvalidMapError, match='not found'):
        load_movingai_map(tmp_path / 'none.map')
    with pytest.raises(InvalidMapError, match='not found'):
        load_movingai_scenarios(tmp_path / 'none.scen')


def test_movingai_scenarios(tmp_path):
    path = tmp_path / 's.scen'
    path.write_text('version 1\n0\tsmall.map\t4\t3\t0\t0\t3\t2\t3.82842712\n'
                    '1\tsmall.map\t4\t3\t3\t0\t0\t2\t4.5\n\n')
    scenarios = load_movingai_scenarios(path)
    assert len(scenarios) == 2
    first = scenarios[0]
    assert first.map_name == 'small.map'
    assert (first.bucket, first.width, first.height) == (0, 4, 3)
    assert (first.start_x, first.start_y, first.goal_x, first.goal_y) == (0, 0, 3, 2)
    assert first.optimal_length == pytest.approx(3.82842712)
    assert scenarios[1].start_x == 3 and scenarios[1].optimal_length == 4.5
    bad = tmp_path / 'bad.scen'
    bad.write_text('version 1\n0\tsmall.map\t4\t3\t0\t0\t3\n')
    with pytest.raises(InvalidMapError, match='line 2: expected 9 fields'):
        load_movingai_scenarios(bad)
    bad.write_text('version 1\n0\tsmall.map\t4\t3\t0\tx\t3\t2\t1.0\n')
    with pytest.raises(InvalidMapError, match='line 2: bad number'):
        load_movingai_scenarios(bad)


# ---------------------------------------------------------------------------
# bundled map


def test_bundled_warehouse_map():
    path = bundled_map_path()
    assert path.name == 'warehouse.yaml' and path.is_file()
    assert (path.parent / 'warehouse.pgm').is_file()
    assert (path.parent / 'LICENSE-warehouse.md').is_file()
    assert 'Apache' in (path.parent / 'LICENSE-warehouse.md').read_text()
    loaded = load_map_server_yaml(path)
    assert (loaded.width, loaded.height, loaded.resolution_m) == (1006, 1674, 0.03)
    assert (loaded.origin_x_m, loaded.origin_y_m) == (-15.1, -25.0)
    shared = ROS_MAPS / 'nav2_bringup'
    if shared.is_dir():
        assert (path.parent / 'warehouse.pgm').read_bytes() == \
            (shared / 'warehouse.pgm').read_bytes()


@pytest.mark.parametrize('name', ['nope', '../core/maps', ''])
def test_bundled_map_unknown_name(name):
    with pytest.raises(FileNotFoundError):
        bundled_map_path(name)


# ---------------------------------------------------------------------------
# real third-party maps (skipped, saying where to get them, when absent)


@pytest.mark.skipif(NO_ROS_MAPS is not None, reason=str(NO_ROS_MAPS))
@pytest.mark.parametrize('relative, width, height, resolution', ROS_MAP_TABLE)
def test_real_map_server_maps(relative, width, height, resolution):
    path = ROS_MAPS / relative
    loaded = load_map_server_yaml(path)
    assert (loaded.width, loaded.height) == (width, height)
    assert loaded.resolution_m == resolution
    assert set(np.unique(loaded.data).tolist()) <= {-1, 0, 100}
    # Cross-check against the scalar rule on the raw pixels, flipped.
    pixels, maxval = read_pgm(loaded.image_path)
    lut = {int(v): reference_cell(int(v), maxval, loaded.mode, loaded.negate,
                                  loaded.occupied_thresh, loaded.free_thresh)
           for v in np.unique(pixels)}
    expected = np.vectorize(lut.__getitem__, otypes=[np.int8])(pixels)[::-1]
    assert np.array_equal(loaded.data, expected)
    grid = loaded.to_grid()
    assert grid.shape == (height, width)
    assert 0.0 < grid.blocked.mean() < 1.0


@pytest.mark.skipif(NO_ROS_MAPS is not None, reason=str(NO_ROS_MAPS))
def test_depot_grey_loads_as_free():
    # SOURCES.md: depot's free_thresh 0.25 makes its grey free, so nothing is unknown.
    loaded = load_map_server_yaml(ROS_MAPS / 'nav2_bringup' / 'depot.yaml')
    assert loaded.free_thresh == 0.25
    assert not (loaded.data == -1).any()


@pytest.mark.skipif(NO_MOVINGAI_MAPS is not None, reason=str(NO_MOVINGAI_MAPS))
@pytest.mark.parametrize('name, width, height', MOVINGAI_TABLE)
def test_real_movingai_maps_and_scenarios(name, width, height):
    grid = load_movingai_map(MOVINGAI_MAPS / f'{name}.map')
    assert (grid.width, grid.height) == (width, height)
    assert grid.blocked.any() and not grid.blocked.all()
    scen_files = sorted(MOVINGAI_MAPS.glob(f'{name}-*.scen'))
    assert scen_files
    for scen in scen_files:
        scenarios = load_movingai_scenarios(scen)
        assert scenarios
        for s in scenarios:
            assert s.map_name == f'{name}.map'
            assert (s.width, s.height) == (width, height)
            # (x, y) of a scenario is the free cell (row=y, col=x).
            assert grid.is_free(s.start_y, s.start_x)
            assert grid.is_free(s.goal_y, s.goal_x)
            assert s.optimal_length >= math.dist((s.start_x, s.start_y),
                                                 (s.goal_x, s.goal_y)) - 1e-6


# ---------------------------------------------------------------------------
# the one lookup of the third-party maps (issue 13, item 2)


def test_third_party_maps_dir_from_the_environment_or_beside_the_checkout(monkeypatch, tmp_path):
    monkeypatch.setenv('AACO_MAPS_DIR', str(tmp_path))
    assert third_party_maps_dir() == tmp_path.resolve()
    assert missing_maps_reason() is None
    reason = missing_maps_reason('movingai')
    assert str(tmp_path / 'movingai') in reason and 'AACO_MAPS_DIR' in reason
    assert 'movingai.com' in reason  # says where to get them
    monkeypatch.delenv('AACO_MAPS_DIR')
    checkout = Path(__file__).resolve().parents[1]
    assert third_party_maps_dir() == (checkout.parent / 'shared' / 'maps').resolve()


def test_no_other_file_derives_the_maps_folder_or_names_a_machine_path():
    # test/test_maps.py once fell back to an absolute machine path, which silently turned
    # skips into passes on one machine; four files re-derived ../shared/maps.
    checkout = Path(__file__).resolve().parents[1]
    offenders = []
    for folder in ('test', 'benchmarks', 'aaco_planner'):
        for path in (checkout / folder).rglob('*.py'):
            text = path.read_text(encoding='utf-8')
            if path.name == 'maps.py' and path.parent.name == 'core':
                continue
            for needle in ("'shared' / 'maps'", '/work/shared', "'shared', 'maps'"):
                if needle in text and path.name != 'test_maps.py':
                    offenders.append(f'{path.relative_to(checkout)}: {needle}')
    assert offenders == []
    own = Path(__file__).read_text(encoding='utf-8').split('# the one lookup')[0]
    assert '/work/' not in own and "'shared' / 'maps'" not in own
