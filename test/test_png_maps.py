"""
PNG map images read as map_server reads them (issue 13, item 5).

The PNGs are written here: by a small encoder that applies each of the five
row filters on purpose, and by Pillow (when installed) as an independent
encoder.  The expected occupancy comes from map_server's rule written out per
pixel: the mean of R, G, B (plus alpha in trinary mode when the image has
alpha), then the thresholds.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.maps import load_map_server_yaml
from aaco_planner.core.maps import read_png

COLOUR_TYPES = {'grey': (0, 1), 'rgb': (2, 3), 'palette': (3, 1), 'grey_alpha': (4, 2),
                'rgba': (6, 4)}


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return (struct.pack('>I', len(payload)) + kind + payload
            + struct.pack('>I', zlib.crc32(kind + payload)))


def _paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def _filter_row(kind: int, row: bytes, prior: bytes, bpp: int) -> bytes:
    out = bytearray()
    for i, value in enumerate(row):
        a = row[i - bpp] if i >= bpp else 0
        b = prior[i]
        c = prior[i - bpp] if i >= bpp else 0
        predictor = (0, a, b, (a + b) // 2, _paeth(a, b, c))[kind]
        out.append((value - predictor) % 256)
    return bytes(out)


def encode_png(samples: np.ndarray, colour: str, *, palette=None, trns: bytes | None = None,
               filters=(0, 1, 2, 3, 4)) -> bytes:
    """Return PNG bytes of ``samples`` (H, W, channels) uint8; row y uses filters[y % 5]."""
    code, channels = COLOUR_TYPES[colour]
    samples = np.asarray(samples, dtype=np.uint8).reshape(samples.shape[0], samples.shape[1],
                                                          channels)
    height, width = samples.shape[:2]
    raw = bytearray()
    prior = bytes(width * channels)
    for y in range(height):
        row = samples[y].tobytes()
        kind = filters[y % len(filters)]
        raw.append(kind)
        raw += _filter_row(kind, row, prior, channels)
        prior = row
    header = struct.pack('>IIBBBBB', width, height, 8, code, 0, 0, 0)
    out = b'\x89PNG\r\n\x1a\n' + _chunk(b'IHDR', header)
    if palette is not None:
        out += _chunk(b'PLTE', np.asarray(palette, dtype=np.uint8).tobytes())
    if trns is not None:
        out += _chunk(b'tRNS', trns)
    compressed = zlib.compress(bytes(raw), 9)
    # Two IDAT chunks: the decoder must join them.
    half = len(compressed) // 2
    return (out + _chunk(b'IDAT', compressed[:half]) + _chunk(b'IDAT', compressed[half:])
            + _chunk(b'IEND', b''))


def map_server_cell(rgba, has_alpha: bool, mode: str, negate=False, occ_t=0.65,
                    free_t=0.196) -> int:
    """map_server's per-pixel rule (nav2 map_io.cpp), written out for one pixel."""
    r, g, b, a = (float(v) for v in rgba)
    channels = [r, g, b] + ([a] if mode == 'trinary' and has_alpha else [])
    shade = sum(channels) / len(channels) / 255.0
    occ = shade if negate else 1.0 - shade
    if mode == 'raw':
        value = round(shade * 255.0)
        return int(value) if 0 <= value <= 100 else -1
    if mode == 'scale' and has_alpha and a != 255:
        return -1
    if occ_t < occ:
        return 100
    if occ < free_t:
        return 0
    if mode == 'trinary':
        return -1
    return int(np.rint((occ - free_t) / (occ_t - free_t) * 100.0))


def write_png_map(folder, png: bytes, mode: str = 'trinary', negate: int = 0):
    (folder / 'm.png').write_bytes(png)
    yaml = folder / 'm.yaml'
    yaml.write_text(f'image: m.png\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n'
                    f'negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n'
                    f'mode: {mode}\n')
    return yaml


def _random_samples(rng, colour: str, height=7, width=9) -> np.ndarray:
    channels = COLOUR_TYPES[colour][1]
    # Values that sit on every side of the thresholds: black, white, greys, near-threshold.
    choices = np.array([0, 1, 50, 89, 90, 100, 128, 204, 205, 250, 254, 255], dtype=np.uint8)
    return choices[rng.integers(0, len(choices), size=(height, width, channels))]


@pytest.mark.parametrize('colour', ['grey', 'rgb', 'grey_alpha', 'rgba'])
@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
def test_png_maps_load_like_map_server(tmp_path, colour, mode):
    rng = np.random.default_rng(hash((colour, mode)) % 2**32)
    samples = _random_samples(rng, colour)
    yaml = write_png_map(tmp_path, encode_png(samples, colour), mode)
    loaded = load_map_server_yaml(yaml)
    channels = samples.shape[-1]
    has_alpha = channels in (2, 4)
    expected = np.empty(samples.shape[:2], dtype=np.int8)
    for (y, x), _ in np.ndenumerate(expected):
        px = samples[y, x]
        rgb = [px[0]] * 3 if channels <= 2 else list(px[:3])
        alpha = px[-1] if has_alpha else 255
        expected[y, x] = map_server_cell(rgb + [alpha], has_alpha, mode)
    assert np.array_equal(loaded.data, expected[::-1])  # image top row = largest y
    assert loaded.image_path.suffix == '.png'


def test_every_filter_round_trips_exactly(tmp_path):
    rng = np.random.default_rng(7)
    samples = rng.integers(0, 256, size=(10, 13, 4), dtype=np.uint8)
    for filters in ((0,), (1,), (2,), (3,), (4,), (4, 3, 2, 1, 0)):
        path = tmp_path / f'f{"".join(map(str, filters))}.png'
        path.write_bytes(encode_png(samples, 'rgba', filters=filters))
        rgba, has_alpha = read_png(path)
        assert has_alpha and np.array_equal(rgba, samples), filters


def test_palette_png_with_transparency(tmp_path):
    palette = [(0, 0, 0), (255, 255, 255), (128, 128, 128), (255, 0, 0)]
    index = np.array([[0, 1, 2, 3], [3, 2, 1, 0]], dtype=np.uint8)
    path = tmp_path / 'p.png'
    path.write_bytes(encode_png(index[..., None], 'palette', palette=palette,
                                trns=bytes([255, 0])))
    rgba, has_alpha = read_png(path)
    assert has_alpha
    assert rgba[0, 0].tolist() == [0, 0, 0, 255]
    assert rgba[0, 1].tolist() == [255, 255, 255, 0]   # entry 1 is transparent
    assert rgba[0, 3].tolist() == [255, 0, 0, 255]     # entries beyond tRNS are opaque
    yaml = write_png_map(tmp_path, path.read_bytes(), 'trinary')
    data = load_map_server_yaml(yaml).data[::-1]       # back to image order
    # Red: mean (255 + 0 + 0 + 255) / 4 = 127.5 -> unknown; transparent white:
    # (255 * 3 + 0) / 4 = 191.25 -> occ 0.25 -> unknown; black opaque: 63.75 -> occupied.
    assert data.tolist() == [[100, -1, -1, -1], [-1, -1, -1, 100]]


def test_rgb_is_averaged_not_taken_from_one_channel(tmp_path):
    # Pure red, green and blue each average to 85 (occ 0.67 > 0.65): occupied.
    samples = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]],
                       dtype=np.uint8)
    yaml = write_png_map(tmp_path, encode_png(samples, 'rgb'))
    assert load_map_server_yaml(yaml).data.tolist() == [[100, 100, 100, 0]]


def test_pillow_written_pngs_match(tmp_path):
    image_module = pytest.importorskip('PIL.Image')
    rng = np.random.default_rng(11)
    grey = rng.integers(0, 256, size=(40, 57), dtype=np.uint8)
    grey[::7] = 255
    for mode_name, array in (('L', grey), ('RGB', np.stack([grey] * 3, axis=-1)),
                             ('RGBA', np.dstack([grey, grey, grey, grey])),
                             ('LA', np.dstack([grey, 255 - grey]))):
        path = tmp_path / f'{mode_name}.png'
        image_module.fromarray(array, mode_name).save(path, optimize=True)
        rgba, _ = read_png(path)
        expected = image_module.open(path).convert('RGBA')
        assert np.array_equal(rgba, np.asarray(expected)), mode_name
    path = tmp_path / 'P.png'
    image_module.fromarray(grey, 'L').convert('P').save(path)
    assert np.array_equal(read_png(path)[0], np.asarray(image_module.open(path)
                                                        .convert('RGBA')))


@pytest.mark.parametrize('damage, fragment', [
    (lambda png: png[:8] + png[8:20] + b'x' + png[21:], 'bad CRC'),
    (lambda png: png[:40], 'truncated'),
    (lambda png: png.replace(b'IHDR' + png[16:24] + b'\x08', b'IHDR' + png[16:24] + b'\x10'),
     'bad CRC'),
])
def test_damaged_png_is_an_invalid_map(tmp_path, damage, fragment):
    png = encode_png(np.zeros((3, 3, 1), dtype=np.uint8), 'grey')
    yaml = write_png_map(tmp_path, damage(png))
    with pytest.raises(InvalidMapError, match=fragment):
        load_map_server_yaml(yaml)


def test_unsupported_png_says_why_and_never_says_pgm(tmp_path):
    header = struct.pack('>IIBBBBB', 2, 2, 16, 0, 0, 0, 0)
    png = (b'\x89PNG\r\n\x1a\n' + _chunk(b'IHDR', header)
           + _chunk(b'IDAT', zlib.compress(bytes(10))) + _chunk(b'IEND', b''))
    yaml = write_png_map(tmp_path, png)
    with pytest.raises(InvalidMapError, match='bit depth 16') as info:
        load_map_server_yaml(yaml)
    assert 'PGM' not in str(info.value).split(';')[0]
    interlaced = png.replace(_chunk(b'IHDR', header),
                             _chunk(b'IHDR', struct.pack('>IIBBBBB', 2, 2, 8, 0, 0, 0, 1)))
    (tmp_path / 'm.png').write_bytes(interlaced)
    with pytest.raises(InvalidMapError, match='interlaced'):
        load_map_server_yaml(yaml)


def test_png_size_is_checked_before_inflating(tmp_path):
    png = encode_png(np.zeros((4, 5, 1), dtype=np.uint8), 'grey')
    yaml = write_png_map(tmp_path, png)
    with pytest.raises(InvalidMapError, match='exceeds max_map_cells'):
        load_map_server_yaml(yaml, max_cells=19)
    assert load_map_server_yaml(yaml, max_cells=20).data.shape == (4, 5)


def test_an_image_that_is_neither_pgm_nor_png(tmp_path):
    (tmp_path / 'm.png').write_bytes(b'GIF89a....')
    yaml = write_png_map(tmp_path, b'GIF89a....')
    with pytest.raises(InvalidMapError, match='PGM .* or an 8-bit PNG'):
        load_map_server_yaml(yaml)
