"""
Map images of every format map_server reads, loaded as map_server loads them.

Pillow decodes the images; these tests check that what comes out equals
map_server's rule (``map_server_rule.py``: GraphicsMagick's grey, then the
mode's thresholds, alpha below 255 unknown in trinary and scale mode) for
PNGs of every colour type, bit depth and row filter, palette and
transparency, BMP and JPEG, and for a file whose suffix names another format.
The PNGs are written here by a small encoder that applies each of the five
row filters on purpose, and by Pillow.
"""

from __future__ import annotations

import io
import struct
import zlib

from map_server_rule import grey_of_16bit, grey_of_rgb, map_server_cell
import numpy as np
from PIL import Image
import pytest

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.mapfiles import load_map_server_yaml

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


def write_image_map(folder, image_bytes: bytes, mode: str = 'trinary', negate: int = 0,
                    image_name: str = 'm.png'):
    """Write ``image_bytes`` as ``image_name`` and a map YAML naming it."""
    (folder / image_name).write_bytes(image_bytes)
    yaml = folder / 'm.yaml'
    yaml.write_text(f'image: {image_name}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n'
                    f'negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n'
                    f'mode: {mode}\n')
    return yaml


def pillow_bytes(image: Image.Image, fmt: str, **options) -> bytes:
    """Return ``image`` encoded by Pillow as ``fmt``."""
    buffer = io.BytesIO()
    image.save(buffer, fmt, **options)
    return buffer.getvalue()


def expected_from_samples(samples: np.ndarray, mode: str, negate: bool = False) -> np.ndarray:
    """Apply the per-pixel rule to (H, W, channels) samples: grey, grey+alpha, RGB, RGBA."""
    channels = samples.shape[-1]
    expected = np.empty(samples.shape[:2], dtype=np.int8)
    for (y, x), _ in np.ndenumerate(expected):
        px = [int(v) for v in samples[y, x]]
        grey = px[0] if channels <= 2 else grey_of_rgb(*px[:3])
        alpha = px[-1] if channels in (2, 4) else 255
        expected[y, x] = map_server_cell(grey, alpha, mode=mode, negate=negate)
    return expected[::-1]  # image top row = largest y


def _random_samples(rng, colour: str, height=7, width=9) -> np.ndarray:
    channels = COLOUR_TYPES[colour][1]
    # Values that sit on every side of the thresholds: black, white, greys, near-threshold.
    choices = np.array([0, 1, 50, 89, 90, 100, 128, 204, 205, 250, 254, 255], dtype=np.uint8)
    return choices[rng.integers(0, len(choices), size=(height, width, channels))]


@pytest.mark.parametrize('colour', ['grey', 'rgb', 'grey_alpha', 'rgba'])
@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('negate', [0, 1])
def test_png_maps_load_like_map_server(tmp_path, colour, mode, negate):
    rng = np.random.default_rng(abs(hash((colour, mode, negate))) % 2**32)
    samples = _random_samples(rng, colour)
    yaml = write_image_map(tmp_path, encode_png(samples, colour), mode, negate)
    loaded = load_map_server_yaml(yaml)
    assert np.array_equal(loaded.data, expected_from_samples(samples, mode, bool(negate)))
    assert loaded.image_path.suffix == '.png'


@pytest.mark.parametrize('filters', [(0,), (1,), (2,), (3,), (4,), (4, 3, 2, 1, 0)])
def test_every_png_row_filter_loads(tmp_path, filters):
    rng = np.random.default_rng(7)
    samples = rng.integers(0, 256, size=(10, 13, 4), dtype=np.uint8)
    yaml = write_image_map(tmp_path, encode_png(samples, 'rgba', filters=filters), 'raw')
    assert np.array_equal(load_map_server_yaml(yaml).data, expected_from_samples(samples, 'raw'))


def test_colour_is_reduced_to_luma_not_to_the_mean(tmp_path):
    # Rec. 601 luma: red 76 (p 0.70, occupied), green 149 (p 0.42, unknown), blue 29
    # (occupied), white free.  The mean of the channels (85 each) would make all three occupied.
    samples = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]],
                       dtype=np.uint8)
    assert [grey_of_rgb(*px) for px in samples[0].tolist()] == [76, 149, 29, 255]
    yaml = write_image_map(tmp_path, encode_png(samples, 'rgb'))
    assert load_map_server_yaml(yaml).data.tolist() == [[100, -1, 100, 0]]
    yaml = write_image_map(tmp_path, encode_png(samples, 'rgb'), 'raw')
    assert load_map_server_yaml(yaml).data.tolist() == [[76, -1, 29, -1]]


def test_alpha_makes_a_pixel_unknown_except_in_raw_mode(tmp_path):
    # Grey 0 (occupied) and 254 (free), each opaque, half and fully transparent.
    samples = np.array([[[0, 255], [0, 128], [0, 0], [254, 255], [254, 254], [254, 0]]],
                       dtype=np.uint8)
    png = encode_png(samples, 'grey_alpha')
    for mode, want in (('trinary', [100, -1, -1, 0, -1, -1]),
                       ('scale', [100, -1, -1, 0, -1, -1]),
                       ('raw', [0, 0, 0, -1, -1, -1])):
        loaded = load_map_server_yaml(write_image_map(tmp_path, png, mode))
        assert loaded.data.tolist() == [want], mode


def test_palette_png_with_transparency(tmp_path):
    palette = [(0, 0, 0), (255, 255, 255), (128, 128, 128), (255, 0, 0)]
    index = np.array([[0, 1, 2, 3], [3, 2, 1, 0]], dtype=np.uint8)
    png = encode_png(index[..., None], 'palette', palette=palette, trns=bytes([255, 0]))
    data = load_map_server_yaml(write_image_map(tmp_path, png)).data[::-1]  # image order
    # Black opaque: occupied; entry 1 transparent: unknown; grey 128: unknown; red (luma 76,
    # opaque: entries beyond tRNS are opaque): occupied.
    assert data.tolist() == [[100, -1, -1, 100], [100, -1, -1, 100]]
    data = load_map_server_yaml(write_image_map(tmp_path, png, 'raw')).data[::-1]
    assert data.tolist() == [[0, -1, -1, 76], [76, -1, -1, 0]]


def test_palette_png_written_by_pillow(tmp_path):
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, size=(12, 17, 3), dtype=np.uint8)
    image = Image.fromarray(rgb, 'RGB').quantize(16)
    assert image.mode == 'P'
    colours = np.asarray(image.convert('RGB'))
    for mode in ('trinary', 'scale', 'raw'):
        yaml = write_image_map(tmp_path, pillow_bytes(image, 'PNG'), mode)
        assert np.array_equal(load_map_server_yaml(yaml).data,
                              expected_from_samples(colours, mode)), mode


def test_grey_png_with_a_transparent_grey_value(tmp_path):
    # tRNS on a grey image: that one grey value is transparent (map_server: matte).
    samples = np.array([[[0], [205], [254]]], dtype=np.uint8)
    png = encode_png(samples, 'grey', trns=struct.pack('>H', 254))
    assert load_map_server_yaml(write_image_map(tmp_path, png)).data.tolist() == [[100, -1, -1]]


def test_16bit_grey_png(tmp_path):
    values = np.array([[0, 13106, 257 * 50, 32768, 60000, 65535]], dtype=np.uint16)
    png = pillow_bytes(Image.fromarray(values), 'PNG')
    with Image.open(io.BytesIO(png)) as image:
        assert image.mode.startswith('I')  # really 16 bits per sample
    raw = load_map_server_yaml(write_image_map(tmp_path, png, 'raw')).data
    assert raw.tolist() == [[0, 50, 50, -1, -1, -1]]
    trinary = load_map_server_yaml(write_image_map(tmp_path, png)).data
    assert trinary.tolist() == [[map_server_cell(grey_of_16bit(int(v))) for v in values[0]]]
    assert trinary.tolist() == [[100, 100, 100, -1, 0, 0]]


def test_low_bit_depth_pngs(tmp_path):
    # 1-bit: black and white; 2-bit grey scales 0..3 to 0, 85, 170, 255.
    bits = np.array([[0, 255, 0, 255]], dtype=np.uint8)
    png = pillow_bytes(Image.fromarray(bits).convert('1'), 'PNG')
    assert load_map_server_yaml(write_image_map(tmp_path, png)).data.tolist() == [[100, 0, 100, 0]]
    greys = np.array([[0, 85, 170, 255]], dtype=np.uint8)
    png = pillow_bytes(Image.fromarray(greys), 'PNG', bits=2)
    assert load_map_server_yaml(write_image_map(tmp_path, png, 'raw')).data.tolist() == \
        [[0, 85, -1, -1]]


@pytest.mark.parametrize('pillow_mode', ['L', 'LA', 'RGB', 'RGBA'])
def test_pillow_written_pngs(tmp_path, pillow_mode):
    rng = np.random.default_rng(11)
    grey = rng.integers(0, 256, size=(40, 57), dtype=np.uint8)
    grey[::7] = 255
    arrays = {'L': grey[..., None], 'LA': np.dstack([grey, 255 - grey]),
              'RGB': np.dstack([grey, 255 - grey, grey // 2]),
              'RGBA': np.dstack([grey, grey, 255 - grey, np.where(grey > 128, 255, 7)])}
    samples = arrays[pillow_mode].astype(np.uint8)
    image = Image.fromarray(samples[..., 0] if pillow_mode == 'L' else samples, pillow_mode)
    for mode in ('trinary', 'scale', 'raw'):
        yaml = write_image_map(tmp_path, pillow_bytes(image, 'PNG', optimize=True), mode)
        assert np.array_equal(load_map_server_yaml(yaml).data,
                              expected_from_samples(samples, mode)), mode


@pytest.mark.parametrize('pillow_mode', ['L', 'RGB'])
def test_bmp_maps(tmp_path, pillow_mode):
    rng = np.random.default_rng(5)
    samples = rng.integers(0, 256, size=(9, 11, 3), dtype=np.uint8)
    if pillow_mode == 'L':
        samples = samples[..., :1]
    image = Image.fromarray(samples[..., 0] if pillow_mode == 'L' else samples, pillow_mode)
    bmp = pillow_bytes(image, 'BMP')
    assert bmp[:2] == b'BM'
    for mode in ('trinary', 'raw'):
        yaml = write_image_map(tmp_path, bmp, mode, image_name='m.bmp')
        assert np.array_equal(load_map_server_yaml(yaml).data,
                              expected_from_samples(samples, mode)), mode


def _building_jpeg(pillow_mode: str) -> tuple[bytes, np.ndarray]:
    """Return a JPEG of a walled room (black walls, white floor) and its decoded samples."""
    room = np.full((48, 64), 255, dtype=np.uint8)
    room[:8], room[-8:], room[:, :8], room[:, -8:] = 0, 0, 0, 0
    image = Image.fromarray(room).convert(pillow_mode)
    jpeg = pillow_bytes(image, 'JPEG', quality=90)
    with Image.open(io.BytesIO(jpeg)) as decoded:
        samples = np.asarray(decoded)
    return jpeg, samples if samples.ndim == 3 else samples[..., None]


@pytest.mark.parametrize('pillow_mode', ['L', 'RGB'])
def test_jpeg_maps(tmp_path, pillow_mode):
    jpeg, samples = _building_jpeg(pillow_mode)
    loaded = load_map_server_yaml(write_image_map(tmp_path, jpeg, image_name='m.jpg'))
    assert np.array_equal(loaded.data, expected_from_samples(samples, 'trinary'))
    # JPEG is lossy, but the walls stay walls and the floor stays free.
    assert (loaded.data[:4] == 100).all() and (loaded.data[20:28, 20:44] == 0).all()


@pytest.mark.parametrize('pillow_mode', ['L', 'RGB'])
def test_a_png_that_holds_a_jpeg_loads_as_map_server_loads_it(tmp_path, pillow_mode):
    # A real building map on GitHub has a .png file that holds a JPEG; map_server loads it
    # (GraphicsMagick goes by the content), and so must this loader.
    jpeg, samples = _building_jpeg(pillow_mode)
    assert jpeg[:3] == b'\xff\xd8\xff'
    as_png = load_map_server_yaml(write_image_map(tmp_path, jpeg, image_name='map.png'))
    assert as_png.image_path.name == 'map.png'
    as_jpg = load_map_server_yaml(write_image_map(tmp_path, jpeg, image_name='map.jpg'))
    assert np.array_equal(as_png.data, as_jpg.data)
    assert np.array_equal(as_png.data, expected_from_samples(samples, 'trinary'))


def test_a_pgm_named_png_loads(tmp_path):
    pgm = b'P5\n3 1\n255\n' + bytes([0, 205, 254])
    loaded = load_map_server_yaml(write_image_map(tmp_path, pgm, image_name='m.png'))
    assert loaded.data.tolist() == [[100, -1, 0]]


@pytest.mark.parametrize('damage, fragment', [
    (lambda png: png[:8] + png[8:20] + b'x' + png[21:], 'damaged or truncated PNG'),
    (lambda png: png[:40], 'damaged or truncated PNG|cannot decode the PNG'),
    (lambda png: png[:-30], 'cannot decode the PNG image .* truncated'),
])
def test_damaged_png_is_an_invalid_map(tmp_path, damage, fragment):
    rng = np.random.default_rng(1)
    png = encode_png(rng.integers(0, 256, size=(30, 30, 1), dtype=np.uint8), 'grey')
    yaml = write_image_map(tmp_path, damage(png))
    with pytest.raises(InvalidMapError, match=fragment) as info:
        load_map_server_yaml(yaml)
    assert 'm.png' in str(info.value)


def test_png_size_is_checked_before_decoding(tmp_path):
    png = encode_png(np.zeros((4, 5, 1), dtype=np.uint8), 'grey')
    yaml = write_image_map(tmp_path, png)
    with pytest.raises(InvalidMapError, match='4 = 20 cells exceeds max_map_cells = 19'):
        load_map_server_yaml(yaml, max_cells=19)
    assert load_map_server_yaml(yaml, max_cells=20).data.shape == (4, 5)
    # A header that claims 3000 x 3000 pixels over a few bytes of data is refused by size.
    header = struct.pack('>IIBBBBB', 3000, 3000, 8, 0, 0, 0, 0)
    bomb = (b'\x89PNG\r\n\x1a\n' + _chunk(b'IHDR', header)
            + _chunk(b'IDAT', zlib.compress(bytes(10))) + _chunk(b'IEND', b''))
    with pytest.raises(InvalidMapError, match='exceeds max_map_cells'):
        load_map_server_yaml(write_image_map(tmp_path, bomb), max_cells=1_000_000)


def test_an_image_that_is_no_image(tmp_path):
    yaml = write_image_map(tmp_path, b'<html>not found</html>')
    with pytest.raises(InvalidMapError, match="not an image format Pillow can read "
                       r"\(first bytes b'<html>no'\)"):
        load_map_server_yaml(yaml)
