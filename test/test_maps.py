"""Tests of aaco_planner.mapfiles: map_server YAML + image and Moving AI loaders."""

from __future__ import annotations

import math
from pathlib import Path

from map_server_rule import grey_of_16bit, map_server_cell
import numpy as np
from PIL import Image
from PIL import ImageFile
import pytest
from third_party_maps import missing_maps_reason, third_party_maps_dir
import yaml

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.mapfiles import (bundled_map_path, load_map_server_yaml, load_movingai_map,
                                   load_movingai_scenarios, MAP_MODES, MapServerMap,
                                   occupancy_from_grey)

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


def write_yaml(tmp_path: Path, image_name: str, name: str = 'm', **keys) -> Path:
    """Write a map YAML naming ``image_name``; ``keys`` override it (``'DROP'`` drops one)."""
    values = {'image': image_name, 'resolution': '0.05', 'origin': '[-1.0, 2.5, 0.0]',
              'negate': '0', 'occupied_thresh': '0.65', 'free_thresh': '0.196'}
    values.update({k: str(v) for k, v in keys.items()})
    path = tmp_path / f'{name}.yaml'
    path.write_text(''.join(f'{k}: {v}\n' for k, v in values.items() if v != 'DROP'))
    return path


def write_map(tmp_path: Path, pixels, *, maxval: int = 255, name: str = 'm', **keys) -> Path:
    """Write a PGM and a YAML naming it; ``keys`` override the YAML values."""
    write_pgm(tmp_path / f'{name}.pgm', pixels, maxval)
    return write_yaml(tmp_path, f'{name}.pgm', name, **keys)


def float32_occ(grey: int) -> float:
    """Return ``1 - grey / 255`` in single precision, as a double that holds it exactly."""
    return float(np.float32(1.0) - np.float32(grey) / np.float32(255.0))


# ---------------------------------------------------------------------------
# map_server semantics (nav2_map_server map_io.cpp, Jazzy 1.3.7 and later)


def test_trinary_thresholds_are_inclusive_like_map_server(tmp_path):
    # The thresholds sit exactly on the single-precision p of grey 51 and 204.
    occ_t, free_t = float32_occ(51), float32_occ(204)
    path = write_map(tmp_path, [[0, 51, 52, 203, 204, 255]], occupied_thresh=repr(occ_t),
                     free_thresh=repr(free_t))
    loaded = load_map_server_yaml(path)
    assert loaded.data.tolist() == [[100, 100, -1, -1, 0, 0]]
    assert loaded.data.dtype == np.int8
    assert loaded.mode == 'trinary'


def test_negate_swaps_black_and_white(tmp_path):
    pixels = [[0, 40, 128, 210, 255]]
    path = write_map(tmp_path, pixels, negate=1)
    assert load_map_server_yaml(path).data.tolist() == [[0, 0, -1, 100, 100]]
    for name, word in (('a', 'true'), ('b', 'yes'), ('c', 'y'), ('d', '"1"')):
        loaded = load_map_server_yaml(write_map(tmp_path, pixels, name=name, negate=word))
        assert loaded.negate is True, word
        assert loaded.data.tolist() == [[0, 0, -1, 100, 100]]
    for name, word in (('e', 'false'), ('f', 'no'), ('g', 'n'), ('h', '0')):
        loaded = load_map_server_yaml(write_map(tmp_path, pixels, name=name, negate=word))
        assert loaded.negate is False, word
        assert loaded.data.tolist() == [[100, 100, -1, 0, 0]]


def test_typical_map_saver_values(tmp_path):
    # map_saver writes 0 occupied, 254 free, 205 unknown.
    path = write_map(tmp_path, [[0, 254, 205, 255]])
    assert load_map_server_yaml(path).data.tolist() == [[100, 0, -1, 0]]


def test_scale_mode_maps_linearly_between_thresholds(tmp_path):
    # p = 1 - grey / 255: 0.84 -> 100; 0.6 -> (0.6 - 0.2) / 0.6 = 66.7 -> 67; 0.502 -> 50.3
    # -> 50; 0.4 -> 33.3 -> 33; 0.176 -> 0.
    path = write_map(tmp_path, [[0, 40, 102, 127, 153, 210, 255]], mode='scale',
                     occupied_thresh=0.8, free_thresh=0.2)
    assert load_map_server_yaml(path).data.tolist() == [[100, 100, 67, 50, 33, 0, 0]]


def test_scale_mode_rounds_half_away_from_zero(tmp_path):
    # occupied 0.75, free 0.25: grey 0 .. 255 give (p - 0.25) / 0.5 * 100; find a grey whose
    # single-precision value is exactly halfway and check it rounds up, unlike rint.
    grey = np.arange(256, dtype=np.uint8)
    got = occupancy_from_grey(grey, mode='scale', occupied_thresh=0.75, free_thresh=0.25)
    expected = [map_server_cell(int(g), mode='scale', occupied_thresh=0.75, free_thresh=0.25)
                for g in grey]
    assert got.tolist() == expected
    p = np.float32(1.0) - grey.astype(np.float32) / np.float32(255.0)
    scaled = (p - np.float32(0.25)) / np.float32(0.5) * np.float32(100.0)
    halfway = [int(g) for g, s in zip(grey, scaled)
               if 0 < s < 100 and s - np.floor(s) == np.float32(0.5)]
    for g in halfway:
        assert got[g] == int(np.floor(scaled[g])) + 1


def test_raw_mode_keeps_grey_values_and_ignores_negate(tmp_path):
    path = write_map(tmp_path, [[0, 50, 100, 101, 255]], mode='raw', negate=1)
    assert load_map_server_yaml(path).data.tolist() == [[0, 50, 100, -1, -1]]


def test_mode_is_case_insensitive_like_map_server(tmp_path):
    loaded = load_map_server_yaml(write_map(tmp_path, [[0, 50]], mode='Raw'))
    assert loaded.mode == 'raw' and loaded.data.tolist() == [[0, 50]]
    assert MAP_MODES == ('trinary', 'scale', 'raw')


@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('negate', [0, 1])
def test_every_8bit_value_matches_the_scalar_rule(tmp_path, mode, negate):
    pixels = np.arange(256).reshape(16, 16)
    path = write_map(tmp_path, pixels, mode=mode, negate=negate, occupied_thresh=0.65,
                     free_thresh=0.196)
    loaded = load_map_server_yaml(path)
    expected = [[map_server_cell(int(v), mode=mode, negate=bool(negate)) for v in row]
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
    path = write_map(tmp_path, [[102, 127]], mode='scale', occupied_thresh=0.8,
                     free_thresh=0.2)
    loaded = load_map_server_yaml(path)  # values 67 and 50
    assert loaded.data.tolist() == [[67, 50]]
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


def test_yaml_path_with_a_leading_tilde_is_expanded_like_map_server(tmp_path, monkeypatch):
    monkeypatch.setenv('HOME', str(tmp_path))
    write_map(tmp_path, [[0, 254]])
    assert load_map_server_yaml('~/m.yaml').data.tolist() == [[100, 0]]


# ---------------------------------------------------------------------------
# YAML as PyYAML reads it


def test_yaml_comments_document_marker_quotes_and_numbers_as_strings(tmp_path):
    write_pgm(tmp_path / 'my map #1.pgm', [[0, 254]])
    (tmp_path / 'm.yaml').write_text(
        '# header comment\n---\nimage: "my map #1.pgm"  # trailing\n'
        "mode: 'trinary'\norigin: [ -1.5 , 2,0 ]\n\nresolution: 5e-2\n"
        "negate: 0\noccupied_thresh: '0.65'\nfree_thresh: 0.196\n")
    loaded = load_map_server_yaml(tmp_path / 'm.yaml')
    # PyYAML leaves 5e-2 and the quoted threshold as strings; yaml-cpp converts them.
    assert (loaded.resolution_m, loaded.occupied_thresh) == (0.05, 0.65)
    assert (loaded.origin_x_m, loaded.origin_y_m) == (-1.5, 2.0)
    assert loaded.data.tolist() == [[100, 0]]


def test_warehouse_yaml_written_back_by_safe_dump_loads_the_same(tmp_path):
    # safe_dump writes origin as a block list ("- -15.1"), which the hand-written parser refused.
    source = bundled_map_path()
    values = yaml.safe_load(source.read_text())
    values['image'] = str(source.parent / values['image'])
    text = yaml.safe_dump(values)
    assert '- -15.1' in text
    (tmp_path / 'dumped.yaml').write_text(text)
    original, dumped = load_map_server_yaml(source), load_map_server_yaml(tmp_path / 'dumped.yaml')
    assert np.array_equal(original.data, dumped.data)
    assert (dumped.resolution_m, dumped.origin_x_m, dumped.origin_y_m, dumped.origin_yaw_rad) \
        == (original.resolution_m, original.origin_x_m, original.origin_y_m,
            original.origin_yaw_rad)
    assert np.array_equal(original.to_grid().blocked, dumped.to_grid().blocked)


# ---------------------------------------------------------------------------
# PGM images (read by Pillow)


def test_pgm_header_comments_binary_and_ascii(tmp_path):
    pixels = np.array([[0, 10, 20], [200, 254, 255]])
    for binary in (True, False):
        write_pgm(tmp_path / f'c{binary}.pgm', pixels, binary=binary, comments=True)
        path = write_yaml(tmp_path, f'c{binary}.pgm', mode='raw')
        assert load_map_server_yaml(path).data.tolist() == [[-1, -1, -1], [0, 10, 20]]


def test_16bit_pgm_is_reduced_like_graphicsmagick(tmp_path):
    # v // 257: 13106 is grey 50 (rounding would give 51); 65535 white, 32768 grey 127.
    values = [0, 13106, 257 * 50, 32768, 65535]
    path = write_map(tmp_path, [values], maxval=65535, mode='raw')
    assert load_map_server_yaml(path).data.tolist() == [[0, 50, 50, -1, -1]]
    assert [grey_of_16bit(v) for v in values] == [0, 50, 50, 127, 255]
    path = write_map(tmp_path, [values], maxval=65535, name='t')
    assert load_map_server_yaml(path).data.tolist() == [
        [map_server_cell(grey_of_16bit(v)) for v in values]]


def test_max_cells_is_checked_from_the_header(tmp_path):
    path = write_map(tmp_path, np.zeros((4, 5), dtype=int))
    with pytest.raises(InvalidMapError, match='exceeds max_map_cells'):
        load_map_server_yaml(path, max_cells=19)
    assert load_map_server_yaml(path, max_cells=20).data.shape == (4, 5)


def test_an_image_over_the_cell_limit_is_refused_before_its_pixels_are_decoded(
        tmp_path, monkeypatch):
    # A PGM header that claims 3000 x 3000 pixels with none behind it: decoding would fail
    # with "truncated"; the size check must refuse it first, and nothing is decoded.
    (tmp_path / 'm.pgm').write_bytes(b'P5\n3000 3000\n255\n\x00\x00')
    path = write_yaml(tmp_path, 'm.pgm')
    decoded = []
    original_load = ImageFile.ImageFile.load
    monkeypatch.setattr(ImageFile.ImageFile, 'load',
                        lambda self: decoded.append(self) or original_load(self))
    with pytest.raises(InvalidMapError, match='3000 x 3000 = 9000000 cells exceeds '
                       'max_map_cells = 8999999'):
        load_map_server_yaml(path, max_cells=8_999_999)
    assert decoded == []
    # The spy sees decoding: with room for the cells, the empty pixels are decoded and refused.
    with pytest.raises(InvalidMapError, match='truncated'):
        load_map_server_yaml(path, max_cells=9_000_000)
    assert len(decoded) == 1


# ---------------------------------------------------------------------------
# errors


def test_missing_files(tmp_path):
    with pytest.raises(InvalidMapError, match='map YAML not found'):
        load_map_server_yaml(tmp_path / 'nope.yaml')
    path = write_map(tmp_path, [[0]])
    (tmp_path / 'm.pgm').unlink()
    with pytest.raises(InvalidMapError, match='map image not found: .*m.pgm'):
        load_map_server_yaml(path)


@pytest.mark.parametrize('key', ['image', 'resolution', 'origin', 'occupied_thresh',
                                 'free_thresh', 'negate'])
def test_missing_key_is_named(tmp_path, key):
    path = write_map(tmp_path, [[0]], **{key: 'DROP'})
    with pytest.raises(InvalidMapError, match=f'missing key.*{key}'):
        load_map_server_yaml(path)


@pytest.mark.parametrize('keys, fragment', [
    ({'resolution': 'abc'}, 'resolution must be a number'),
    ({'resolution': 'true'}, 'resolution must be a number'),
    ({'resolution': '0'}, 'resolution must be > 0'),
    ({'resolution': 'nan'}, 'resolution must be finite'),
    ({'resolution': '.inf'}, 'resolution must be finite'),
    ({'origin': '[1, 2]'}, 'origin must be a list'),
    ({'origin': '5'}, 'origin must be a list'),
    ({'origin': '[1, b, 0]'}, 'origin must be a number'),
    ({'occupied_thresh': '1.5'}, r'occupied_thresh must be in \[0, 1\]'),
    ({'free_thresh': '0.7'}, 'free_thresh = 0.7 must be <= occupied_thresh'),
    ({'negate': 'maybe'}, 'negate must be'),
    ({'negate': '0.5'}, 'negate must be'),
    ({'mode': 'fancy'}, 'mode must be one of'),
    ({'image': '""'}, 'image must be a non-empty'),
    ({'image': ''}, 'image must be a non-empty'),
])
def test_bad_yaml_values_are_named(tmp_path, keys, fragment):
    path = write_map(tmp_path, [[0]], **keys)
    with pytest.raises(InvalidMapError, match=fragment):
        load_map_server_yaml(path)


@pytest.mark.parametrize('text, fragment', [
    ('image: [unclosed\n', 'not valid YAML'),
    ('- image\n- m.pgm\n', 'expected a mapping'),
    ('', 'expected a mapping'),
])
def test_yaml_that_is_not_a_map_file(tmp_path, text, fragment):
    (tmp_path / 'm.yaml').write_text(text)
    with pytest.raises(InvalidMapError, match=fragment):
        load_map_server_yaml(tmp_path / 'm.yaml')


@pytest.mark.parametrize('content, fragment', [
    (b'P5\n2 2\n255\n\x00\x00\x00', 'cannot decode the PPM image'),   # one pixel short
    (b'P5\n2 x\n255\n\x00\x00', 'damaged or truncated PGM'),
    (b'P5\n1 1', 'damaged or truncated PGM'),
    (b'GIF89a....', 'not an image format Pillow can read'),
    (b'just text', 'not an image format Pillow can read'),
])
def test_bad_image_is_an_invalid_map(tmp_path, content, fragment):
    (tmp_path / 'bad.pgm').write_bytes(content)
    path = write_yaml(tmp_path, 'bad.pgm')
    with pytest.raises(InvalidMapError, match=fragment) as info:
        load_map_server_yaml(path)
    assert 'bad.pgm' in str(info.value)


def test_truncated_image_is_refused(tmp_path):
    data = write_pgm(tmp_path / 'full.pgm', np.full((40, 50), 254)).read_bytes()
    (tmp_path / 'm.pgm').write_bytes(data[:len(data) // 2])
    with pytest.raises(InvalidMapError, match='cannot decode .* truncated'):
        load_map_server_yaml(write_yaml(tmp_path, 'm.pgm'))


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
    # Cross-check against the scalar rule on the image's grey values, flipped.
    with Image.open(loaded.image_path) as image:
        assert image.mode == 'L'
        pixels = np.asarray(image)
    lut = {int(v): map_server_cell(int(v), mode=loaded.mode, negate=loaded.negate,
                                   occupied_thresh=loaded.occupied_thresh,
                                   free_thresh=loaded.free_thresh)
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
# the one lookup of the third-party maps (test/third_party_maps.py)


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


def test_the_installed_package_has_no_test_helpers():
    import aaco_planner.mapfiles as mapfiles
    for name in ('third_party_maps_dir', 'missing_maps_reason', 'MAPS_DIR_ENV', 'MAPS_HELP'):
        assert not hasattr(mapfiles, name)
    assert not (Path(mapfiles.__file__).parents[1] / 'core' / 'maps.py').exists()


def test_no_other_file_derives_the_maps_folder_or_names_a_machine_path(monkeypatch):
    # A test once fell back to an absolute machine path, which silently turned skips into
    # passes on one machine; four files re-derived ../shared/maps.  The machine paths are
    # this machine's own, found at run time: the checkout and the default maps folder.
    monkeypatch.delenv('AACO_MAPS_DIR', raising=False)
    checkout = Path(__file__).resolve().parents[1]
    maps_dir = third_party_maps_dir()
    machine_paths = {str(checkout), str(maps_dir), str(maps_dir.parent)}
    derivations = ("'shared' / 'maps'", "'shared', 'maps'")
    lookup = checkout / 'test' / 'third_party_maps.py'
    offenders = []
    for folder in ('test', 'benchmarks', 'aaco_planner'):
        for path in (checkout / folder).rglob('*.py'):
            text = path.read_text(encoding='utf-8')
            for needle in machine_paths:
                if needle in text:
                    offenders.append(f'{path.relative_to(checkout)}: {needle}')
            if path not in (lookup, Path(__file__).resolve()):
                offenders += [f'{path.relative_to(checkout)}: {needle}'
                              for needle in derivations if needle in text]
    assert offenders == []
