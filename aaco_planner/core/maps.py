"""
Map loaders: ROS map_server YAML + PGM/PNG and Moving AI ``.map`` / ``.scen``.

numpy and the standard library only (no PyYAML, no image library: PNG is
decoded with ``zlib``).

map_server maps
    :func:`load_map_server_yaml` reads the flat ``key: value`` YAML that
    ``map_saver`` writes and the PGM or PNG image it names, and converts the
    pixels the way ``nav2_map_server`` (``map_io.cpp``, ``loadMapFromFile``)
    does, so the result equals the ``OccupancyGrid`` that map_server would
    publish.  Row 0 of the image is the top of the map (largest y); row 0 of
    the returned data is the bottom, as in ``OccupancyGrid``.

Third-party maps
    :func:`third_party_maps_dir` is the one place that says where the maps
    that do not ship with the package (Nav2, AWS and Moving AI, used by tests
    and benchmarks) are: ``$AACO_MAPS_DIR``, else ``../shared/maps`` beside
    the source checkout.

Moving AI maps
    :func:`load_movingai_map` keeps the benchmark's own indexing: grid row =
    Moving AI ``y`` (counted from the *top* line of the file), grid column =
    Moving AI ``x``, resolution 1 m/cell and origin (0, 0).  The rows are not
    flipped, so a ``.scen`` line's ``(x, y)`` is cell ``(row=y, col=x)`` and
    the scenario files can be used as they are.  In world coordinates such a
    map appears mirrored top to bottom when drawn with y up; lengths and
    paths are unaffected.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
import math
import os
from pathlib import Path
import re
from typing import NamedTuple
import zlib

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidMapError
from .grid import DEFAULT_MAX_MAP_CELLS, DEFAULT_OCCUPIED_THRESHOLD, GridMap

__all__ = [
    'MAP_MODES',
    'MAPS_DIR_ENV',
    'MAPS_HELP',
    'MapServerMap',
    'Scenario',
    'bundled_map_path',
    'load_map_server_yaml',
    'load_movingai_map',
    'load_movingai_scenarios',
    'missing_maps_reason',
    'occupancy_from_pixels',
    'parse_map_yaml',
    'read_pgm',
    'read_png',
    'third_party_maps_dir',
]

#: The ``mode`` values map_server understands; ``trinary`` is its default.
MAP_MODES = ('trinary', 'scale', 'raw')

#: Moving AI terrain: passable characters ('.' ground, 'G' ground, 'S' swamp).
MOVINGAI_PASSABLE = frozenset('.GS')
#: Moving AI terrain: blocked characters ('@'/'O' out of bounds, 'T' trees, 'W' water).
MOVINGAI_BLOCKED = frozenset('@OTW')

_REQUIRED_KEYS = ('image', 'resolution', 'origin', 'occupied_thresh', 'free_thresh', 'negate')
_TRUE_WORDS = frozenset({'true', 'yes', 'on'})
_FALSE_WORDS = frozenset({'false', 'no', 'off'})
_MAP_NAME_RE = re.compile(r'^[A-Za-z0-9_\-]+$')


@dataclass(frozen=True, eq=False)
class MapServerMap:
    """
    A map_server map as the ``OccupancyGrid`` map_server would publish.

    Attributes
    ----------
    data : ndarray of int8, shape (height, width)
        Occupancy values (``-1`` unknown, ``0..100``), row 0 at the bottom
        (smallest y).  Read-only.
    resolution_m : float
        Cell size [m/cell].
    origin_x_m, origin_y_m : float
        World position [m] of the lower-left corner of cell (0, 0).
    origin_yaw_rad : float
        Map rotation [rad] as given in the YAML; :meth:`to_grid` refuses a
        non-zero yaw.
    image_path : pathlib.Path
        The PGM or PNG that was read.
    mode : str
        ``'trinary'``, ``'scale'`` or ``'raw'``.
    negate : bool
        Whether white means occupied.
    occupied_thresh, free_thresh : float
        The YAML's probability thresholds.

    """

    data: NDArray[np.int8]
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    origin_yaw_rad: float
    image_path: Path
    mode: str = 'trinary'
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196

    @property
    def height(self) -> int:
        """Return the number of rows (y) [cells]."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Return the number of columns (x) [cells]."""
        return int(self.data.shape[1])

    def to_grid(self, occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                allow_unknown: bool = False) -> GridMap:
        """
        Return the blocked/free :class:`GridMap` of this map.

        Parameters
        ----------
        occupied_threshold : int
            Values ``>= occupied_threshold`` are blocked (1..100).
        allow_unknown : bool
            Treat unknown (``-1``) cells as free.

        Raises
        ------
        InvalidMapError
            If the origin yaw is not zero or the threshold is out of range.

        """
        return GridMap.from_occupancy(
            self.data.reshape(-1), self.width, self.height, self.resolution_m,
            self.origin_x_m, self.origin_y_m, self.origin_yaw_rad,
            occupied_threshold=occupied_threshold, allow_unknown=allow_unknown,
            max_cells=max(self.data.size, 1))


class Scenario(NamedTuple):
    """
    One line of a Moving AI ``.scen`` file.

    ``x`` is the column and ``y`` the row counted from the top of the map,
    which is the ``(row=y, col=x)`` cell of :func:`load_movingai_map`'s grid.
    ``optimal_length`` is the 8-connected optimum (1 per straight step,
    sqrt(2) per diagonal, no corner cutting) [cells].
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start_x: int
    start_y: int
    goal_x: int
    goal_y: int
    optimal_length: float


def _read_file(path: str | Path, missing_what: str, read_what: str,
               encoding: str | None = None) -> str | bytes:
    """
    Return a file's text (or bytes without ``encoding``), or raise InvalidMapError.

    The messages name the file: ``'<missing_what> not found: <path>'`` and
    ``'cannot read <read_what> <path>: <reason>'``.
    """
    source = str(path)
    try:
        if encoding is None:
            return Path(path).read_bytes()
        return Path(path).read_text(encoding=encoding)
    except FileNotFoundError:
        raise InvalidMapError(f'{missing_what} not found: {source}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidMapError(f'cannot read {read_what} {source}: {exc}') from None


# ---------------------------------------------------------------------------
# map_server YAML


def _strip_comment(line: str) -> str:
    """Remove a ``#`` comment that is not inside quotes."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in ('"', "'"):
            quote = ch
        elif ch == '#' and (i == 0 or line[i - 1] in ' \t'):
            return line[:i]
    return line


def _unquote(text: str, where: str) -> str:
    """Return ``text`` without surrounding quotes (YAML single or double)."""
    if len(text) >= 2 and text[0] == text[-1] and text[0] in ('"', "'"):
        inner = text[1:-1]
        if text[0] == "'":
            return inner.replace("''", "'")
        return inner.replace('\\"', '"').replace('\\\\', '\\')
    if text[:1] in ('"', "'"):
        raise InvalidMapError(f'{where}: unterminated quoted string {text!r}')
    return text


def parse_map_yaml(text: str, source: str = '<yaml>') -> dict[str, str | list[str]]:
    r"""
    Parse the flat ``key: value`` YAML of a map_server map.

    Supports comments, blank lines, a leading ``---``, quoted or plain scalars
    and one-line flow lists (``origin: [x, y, yaw]``).  Values stay strings
    (lists of strings); the caller converts them.  Nested mappings and block
    lists are refused, since map_server maps never use them.

    Parameters
    ----------
    text : str
        The YAML document.
    source : str
        Name used in error messages.

    Returns
    -------
    dict
        ``{key: value}`` with ``value`` a ``str`` or a ``list`` of ``str``.

    Raises
    ------
    InvalidMapError
        On a line that is not ``key: value`` or a repeated key.

    Examples
    --------
    >>> parse_map_yaml('image: m.pgm  # the picture\norigin: [-1.5, 2, 0]\n')
    {'image': 'm.pgm', 'origin': ['-1.5', '2', '0']}

    """
    result: dict[str, str | list[str]] = {}
    for number, raw_line in enumerate(text.splitlines(), start=1):
        where = f'{source} line {number}'
        line = _strip_comment(raw_line).rstrip()
        if not line.strip() or line.strip() in ('---', '...'):
            continue
        if line[0] in ' \t':
            raise InvalidMapError(
                f'{where}: indented line {raw_line.strip()!r}; only flat "key: value" '
                'map YAML is supported')
        key, sep, value = line.partition(':')
        key = key.strip()
        if not sep or not key or (value and value[0] not in ' \t'):
            raise InvalidMapError(f'{where}: expected "key: value", got {raw_line.strip()!r}')
        key = _unquote(key, where)
        if key in result:
            raise InvalidMapError(f'{where}: key {key!r} appears twice')
        value = value.strip()
        if value.startswith('['):
            if not value.endswith(']'):
                raise InvalidMapError(f'{where}: unterminated list for {key!r}: {value!r}')
            inner = value[1:-1].strip()
            items = [_unquote(item.strip(), where) for item in inner.split(',')] if inner else []
            if any(item == '' for item in items):
                raise InvalidMapError(f'{where}: empty list item in {key!r}: {value!r}')
            result[key] = items
        else:
            result[key] = _unquote(value, where)
    return result


def _number(values: dict, key: str, source: str) -> float:
    """Return ``values[key]`` as a finite float."""
    value = values[key]
    try:
        if isinstance(value, list):
            raise ValueError
        number = float(value)
    except ValueError:
        raise InvalidMapError(f'{source}: {key} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise InvalidMapError(f'{source}: {key} must be finite, got {value!r}')
    return number


def _negate(value: str | list[str], source: str) -> bool:
    """Read ``negate`` like map_server: an integer (non-zero is true) or a YAML bool."""
    if isinstance(value, str):
        try:
            return int(value) != 0
        except ValueError:
            pass
        if value.lower() in _TRUE_WORDS:
            return True
        if value.lower() in _FALSE_WORDS:
            return False
    raise InvalidMapError(f'{source}: negate must be 0, 1, true or false, got {value!r}')


def load_map_server_yaml(path: str | os.PathLike, *,
                         max_cells: int = DEFAULT_MAX_MAP_CELLS) -> MapServerMap:
    """
    Load a map_server map (YAML + PGM or PNG) as map_server would publish it.

    Parameters
    ----------
    path : str or path-like
        The YAML file.  Its ``image`` is read relative to the YAML's folder
        unless it is absolute.
    max_cells : int
        Largest accepted image (width x height); checked from the image
        header before the pixels are read.

    Returns
    -------
    MapServerMap
        The occupancy values (row 0 at the bottom) and the map geometry.

    Raises
    ------
    InvalidMapError
        On a missing or unreadable file, a missing key, a bad number, an
        unknown mode or a malformed image, naming the file and the value.

    Notes
    -----
    The keys and conversion follow ``nav2_map_server``'s ``map_io.cpp``:
    required ``image``, ``resolution``, ``origin`` (three numbers),
    ``occupied_thresh``, ``free_thresh`` and ``negate`` (integer, non-zero is
    true, or a bool); optional ``mode`` (default ``trinary``).  Other keys are
    ignored.  For a pixel value ``v`` with PGM maximum ``maxval``::

        shade = v / maxval              # 0 black .. 1 white
        p = shade if negate else 1 - shade

    trinary
        ``occupied_thresh < p`` -> 100, else ``p < free_thresh`` -> 0, else
        -1.  Both comparisons are *strict*, as in map_server's code (the
        ROS 1 header comment says ``>=`` / ``<=``, the code does not), so a
        pixel exactly on a threshold is unknown.
    scale
        Like trinary outside the thresholds; in between
        ``rint((p - free_thresh) / (occupied_thresh - free_thresh) * 100)``
        (round half to even, like ``std::rint``).  A pixel that is not fully
        opaque (PNG alpha or ``tRNS``) is unknown.
    raw
        ``round(shade * 255)`` when it is in 0..100, else -1; ``negate`` and
        the thresholds are not used.

    PNG images (see :func:`read_png`): ``shade`` is the mean of the red,
    green and blue values (grey counts three times), as map_server's
    GraphicsMagick reads them; in trinary mode an image with alpha adds its
    alpha (255 opaque) to that mean as a fourth channel, as map_server does.

    """
    yaml_path = Path(path)
    source = str(yaml_path)
    text = _read_file(yaml_path, 'map YAML', 'map YAML', 'utf-8')
    values = parse_map_yaml(text, source)
    missing = [key for key in _REQUIRED_KEYS if key not in values]
    if missing:
        raise InvalidMapError(f'{source}: missing key(s) {", ".join(missing)}')

    image = values['image']
    if not isinstance(image, str) or not image:
        raise InvalidMapError(f'{source}: image must be a non-empty file name, got {image!r}')
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path

    resolution_m = _number(values, 'resolution', source)
    if resolution_m <= 0.0:
        raise InvalidMapError(f'{source}: resolution must be > 0, got {resolution_m}')
    origin = values['origin']
    if not isinstance(origin, list) or len(origin) != 3:
        raise InvalidMapError(
            f'{source}: origin must be a list [x, y, yaw] of 3 numbers, got {origin!r}')
    origin_xyz = [_number({'origin': item}, 'origin', source) for item in origin]
    occupied_thresh = _number(values, 'occupied_thresh', source)
    free_thresh = _number(values, 'free_thresh', source)
    for key, value in (('occupied_thresh', occupied_thresh), ('free_thresh', free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise InvalidMapError(f'{source}: {key} must be in [0, 1], got {value}')
    if free_thresh > occupied_thresh:
        raise InvalidMapError(
            f'{source}: free_thresh = {free_thresh} must be <= occupied_thresh = '
            f'{occupied_thresh}')
    negate = _negate(values['negate'], source)
    mode = values.get('mode', 'trinary')
    if mode not in MAP_MODES:
        raise InvalidMapError(
            f'{source}: mode must be one of {", ".join(MAP_MODES)}, got {mode!r}')
    if mode == 'scale' and not free_thresh < occupied_thresh:
        raise InvalidMapError(
            f'{source}: scale mode needs free_thresh < occupied_thresh, got '
            f'{free_thresh} and {occupied_thresh}')

    pixels, maxval, opaque = _read_map_image(image_path, mode, max_cells)
    data = occupancy_from_pixels(pixels, maxval, mode=mode, negate=negate,
                                 occupied_thresh=occupied_thresh, free_thresh=free_thresh,
                                 opaque=opaque)
    data = np.ascontiguousarray(data[::-1])
    data.setflags(write=False)
    return MapServerMap(data=data, resolution_m=resolution_m, origin_x_m=origin_xyz[0],
                        origin_y_m=origin_xyz[1], origin_yaw_rad=origin_xyz[2],
                        image_path=image_path, mode=mode, negate=negate,
                        occupied_thresh=occupied_thresh, free_thresh=free_thresh)


def occupancy_from_pixels(pixels: NDArray[np.number], maxval: int, *, mode: str = 'trinary',
                          negate: bool = False, occupied_thresh: float = 0.65,
                          free_thresh: float = 0.196,
                          opaque: NDArray[np.bool_] | None = None) -> NDArray[np.int8]:
    """
    Convert grey pixel values to occupancy values with map_server's rules.

    Parameters
    ----------
    pixels : ndarray of int or float
        Grey values ``0..maxval`` (any shape; a PNG's channel means are
        fractional).  Not modified.
    maxval : int
        The image's white value (255 for 8-bit PGM and PNG).
    mode, negate, occupied_thresh, free_thresh
        As in the map YAML; see :func:`load_map_server_yaml` for the rules.
    opaque : ndarray of bool, optional
        False where a pixel is not fully opaque; such pixels are unknown in
        ``scale`` mode.  None: every pixel is opaque (PGM).

    Returns
    -------
    ndarray of int8
        ``-1`` or ``0..100``, same shape and row order as ``pixels``.

    Examples
    --------
    >>> occupancy_from_pixels(np.array([0, 128, 254, 255]), 255).tolist()
    [100, -1, 0, 0]

    """
    if mode not in MAP_MODES:
        raise InvalidMapError(f'mode must be one of {", ".join(MAP_MODES)}, got {mode!r}')
    shade = np.asarray(pixels, dtype=np.float64) / float(maxval)
    out = np.full(shade.shape, -1, dtype=np.int8)
    if mode == 'raw':
        value = np.floor(shade * 255.0 + 0.5)  # std::round on values >= 0
        inside = (value >= 0.0) & (value <= 100.0)
        out[inside] = value[inside].astype(np.int8)
        return out
    occ = shade if negate else 1.0 - shade
    occupied = occupied_thresh < occ
    free = ~occupied & (occ < free_thresh)
    out[occupied] = 100
    out[free] = 0
    if mode == 'scale':
        middle = ~occupied & ~free
        scaled = np.rint((occ[middle] - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
        out[middle] = scaled.astype(np.int8)
        if opaque is not None:
            out[~np.asarray(opaque, dtype=bool)] = -1
    return out


_PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _read_map_image(path: Path, mode: str, max_cells: int):
    """
    Return ``(pixels, maxval, opaque)`` of a PGM or PNG map image for map_server's rules.

    The format comes from the file's first bytes, as GraphicsMagick decides
    it, not from the name.  ``opaque`` is None for images without alpha.
    """
    head = _read_file(path, 'map image', 'map image')[:8]
    if head == _PNG_SIGNATURE:
        rgba, has_alpha = read_png(path, max_cells=max_cells)
        rgb = rgba[..., :3].astype(np.float64)
        if mode == 'trinary' and has_alpha:
            # map_server averages alpha in as a fourth channel in trinary mode only.
            pixels = (rgb.sum(axis=-1) + rgba[..., 3]) / 4.0
        else:
            pixels = rgb.sum(axis=-1) / 3.0
        opaque = rgba[..., 3] == 255 if has_alpha else None
        return pixels, 255, opaque
    if head[:2] in (b'P5', b'P2'):
        pixels, maxval = read_pgm(path, max_cells=max_cells)
        return pixels, maxval, None
    raise InvalidMapError(
        f'{path}: not a map image this loader reads (first bytes {head[:8]!r}); '
        'use a greyscale PGM (P5 or P2) or an 8-bit PNG')


# ---------------------------------------------------------------------------
# PGM


def _pgm_tokens(data: bytes, count: int, start: int, source: str) -> tuple[list[bytes], int]:
    """Read ``count`` whitespace-separated header tokens, skipping ``#`` comments."""
    tokens: list[bytes] = []
    pos = start
    size = len(data)
    while len(tokens) < count:
        while pos < size and data[pos] in b' \t\r\n\v\f':
            pos += 1
        if pos >= size:
            raise InvalidMapError(f'{source}: truncated PGM header')
        if data[pos] == ord('#'):
            while pos < size and data[pos] not in b'\r\n':
                pos += 1
            continue
        end = pos
        while end < size and data[end] not in b' \t\r\n\v\f#':
            end += 1
        tokens.append(data[pos:end])
        pos = end
    return tokens, pos


def _header_int(token: bytes, name: str, source: str) -> int:
    """Return a positive PGM header integer."""
    try:
        value = int(token.decode('ascii'))
    except (UnicodeDecodeError, ValueError):
        raise InvalidMapError(f'{source}: PGM {name} must be an integer, got {token!r}') from None
    if value <= 0:
        raise InvalidMapError(f'{source}: PGM {name} must be > 0, got {value}')
    return value


def read_pgm(path: str | os.PathLike, *,
             max_cells: int = DEFAULT_MAX_MAP_CELLS) -> tuple[NDArray[np.uint16], int]:
    """
    Read a greyscale PGM image, binary (``P5``) or ASCII (``P2``).

    Parameters
    ----------
    path : str or path-like
        The image file.
    max_cells : int
        Largest accepted width x height, checked before the pixels are read.

    Returns
    -------
    pixels : ndarray of uint16, shape (height, width)
        Grey values in file order (row 0 is the top of the picture).
    maxval : int
        The white value from the header (1..65535); 16-bit binary samples are
        big-endian, as the PGM format defines.

    Raises
    ------
    InvalidMapError
        On a missing file, a bad header, short data or a value above maxval.

    """
    source = str(path)
    data = _read_file(path, 'map image', 'map image')
    magic = data[:2]
    if magic not in (b'P5', b'P2'):
        raise InvalidMapError(
            f'{source}: not a greyscale PGM (magic {magic!r}, expected P5 or P2)')
    tokens, pos = _pgm_tokens(data, 3, 2, source)
    width = _header_int(tokens[0], 'width', source)
    height = _header_int(tokens[1], 'height', source)
    maxval = _header_int(tokens[2], 'maxval', source)
    if maxval > 65535:
        raise InvalidMapError(f'{source}: PGM maxval must be <= 65535, got {maxval}')
    if width * height > max_cells:
        raise InvalidMapError(
            f'{source}: image of {width} x {height} = {width * height} cells exceeds '
            f'max_map_cells = {max_cells}')
    count = width * height
    if magic == b'P5':
        if pos >= len(data) or data[pos] not in b' \t\r\n\v\f':
            raise InvalidMapError(f'{source}: missing whitespace after the PGM header')
        pos += 1
        dtype = np.dtype('>u2') if maxval > 255 else np.dtype(np.uint8)
        needed = count * dtype.itemsize
        if len(data) - pos < needed:
            raise InvalidMapError(
                f'{source}: PGM data too short: {len(data) - pos} bytes for '
                f'{width} x {height} pixels of {dtype.itemsize} byte(s)')
        pixels = np.frombuffer(data, dtype=dtype, count=count, offset=pos).astype(np.uint16)
    else:
        text = re.sub(rb'#[^\r\n]*', b' ', data[pos:])
        fields = text.split()
        if len(fields) < count:
            raise InvalidMapError(
                f'{source}: PGM data too short: {len(fields)} values for '
                f'{width} x {height} pixels')
        try:
            values = np.array([int(f) for f in fields[:count]], dtype=np.int64)
        except ValueError:
            raise InvalidMapError(f'{source}: ASCII PGM values must be integers') from None
        if values.min() < 0:
            raise InvalidMapError(f'{source}: negative PGM value {int(values.min())}')
        pixels = values
    if int(pixels.max()) > maxval:
        raise InvalidMapError(
            f'{source}: PGM value {int(pixels.max())} exceeds maxval {maxval}')
    return pixels.astype(np.uint16).reshape(height, width), maxval


# ---------------------------------------------------------------------------
# PNG

#: PNG colour types -> (name, samples per pixel).
_PNG_COLOUR_TYPES = {0: ('grey', 1), 2: ('RGB', 3), 3: ('palette', 1), 4: ('grey+alpha', 2),
                     6: ('RGBA', 4)}


def _png_chunks(data: bytes, source: str):
    """Yield ``(type, payload)`` of every chunk, checking lengths and CRCs."""
    pos = len(_PNG_SIGNATURE)
    while True:
        if pos + 8 > len(data):
            raise InvalidMapError(f'{source}: PNG truncated (no IEND chunk)')
        length = int.from_bytes(data[pos:pos + 4], 'big')
        kind = data[pos + 4:pos + 8]
        end = pos + 8 + length
        if end + 4 > len(data):
            raise InvalidMapError(f'{source}: PNG chunk {kind!r} truncated')
        payload = data[pos + 8:end]
        if zlib.crc32(kind + payload) != int.from_bytes(data[end:end + 4], 'big'):
            raise InvalidMapError(f'{source}: PNG chunk {kind!r} has a bad CRC (damaged file)')
        yield kind, payload
        if kind == b'IEND':
            return
        pos = end + 4


def _paeth_row(line: bytearray, prior: bytes, bpp: int) -> None:
    """Undo the Paeth filter of one row in place (each byte needs its left neighbour)."""
    for i in range(len(line)):
        a = line[i - bpp] if i >= bpp else 0
        b = prior[i]
        c = prior[i - bpp] if i >= bpp else 0
        p = a + b - c
        pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
        predictor = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
        line[i] = (line[i] + predictor) & 0xFF


def _average_row(line: bytearray, prior: bytes, bpp: int) -> None:
    """Undo the Average filter of one row in place."""
    for i in range(len(line)):
        a = line[i - bpp] if i >= bpp else 0
        line[i] = (line[i] + ((a + prior[i]) >> 1)) & 0xFF


def _unfilter(raw: bytes, height: int, stride: int, bpp: int, source: str) -> NDArray[np.uint8]:
    """Return the ``(height, stride)`` bytes of a non-interlaced image with the filters undone."""
    if len(raw) < height * (stride + 1):
        raise InvalidMapError(
            f'{source}: PNG image data too short: {len(raw)} bytes for {height} rows of '
            f'{stride} bytes')
    out = np.zeros((height, stride), dtype=np.uint8)
    prior = np.zeros(stride, dtype=np.uint8)
    for y in range(height):
        start = y * (stride + 1)
        kind = raw[start]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=start + 1)
        if kind == 0:       # None
            row = line.copy()
        elif kind == 1:     # Sub: a running sum per channel, modulo 256
            row = (np.cumsum(line.reshape(-1, bpp), axis=0, dtype=np.uint64) & 0xFF) \
                .astype(np.uint8).reshape(-1)
        elif kind == 2:     # Up
            row = line + prior
        elif kind in (3, 4):
            work = bytearray(line.tobytes())
            (_average_row if kind == 3 else _paeth_row)(work, prior.tobytes(), bpp)
            row = np.frombuffer(bytes(work), dtype=np.uint8)
        else:
            raise InvalidMapError(f'{source}: PNG row {y} has unknown filter type {kind}')
        out[y] = row
        prior = out[y]
    return out


def read_png(path: str | os.PathLike, *,
             max_cells: int = DEFAULT_MAX_MAP_CELLS) -> tuple[NDArray[np.uint8], bool]:
    """
    Read an 8-bit, non-interlaced PNG image as RGBA.

    Parameters
    ----------
    path : str or path-like
        The image file: grey, grey+alpha, RGB, RGBA or palette (colour
        types 0, 2, 3, 4, 6), bit depth 8, any of the five row filters; a
        ``tRNS`` chunk gives palette entries (or one grey/RGB colour) alpha.
    max_cells : int
        Largest accepted width x height, checked before the data is inflated.

    Returns
    -------
    rgba : ndarray of uint8, shape (height, width, 4)
        Red, green, blue, alpha; grey is copied to all three colours and
        alpha is 255 where the image has none.  Row 0 is the top.
    has_alpha : bool
        Whether the image has an alpha channel or a ``tRNS`` chunk (what
        map_server calls ``matte``).

    Raises
    ------
    InvalidMapError
        On a missing file, a bad signature, chunk or CRC, an unsupported
        bit depth or interlacing, short data or a palette index without an
        entry.

    """
    source = str(path)
    data = _read_file(path, 'map image', 'map image')
    if data[:8] != _PNG_SIGNATURE:
        raise InvalidMapError(f'{source}: not a PNG (bad signature)')
    header = palette = transparency = None
    idat = []
    for kind, payload in _png_chunks(data, source):
        if kind == b'IHDR':
            if len(payload) != 13:
                raise InvalidMapError(f'{source}: PNG IHDR has {len(payload)} bytes, not 13')
            header = payload
        elif kind == b'PLTE':
            palette = payload
        elif kind == b'tRNS':
            transparency = payload
        elif kind == b'IDAT':
            idat.append(payload)
    if header is None:
        raise InvalidMapError(f'{source}: PNG without IHDR chunk')
    width = int.from_bytes(header[0:4], 'big')
    height = int.from_bytes(header[4:8], 'big')
    depth, colour, compression, filtering, interlace = header[8:13]
    if width <= 0 or height <= 0:
        raise InvalidMapError(f'{source}: PNG size must be > 0, got {width} x {height}')
    if colour not in _PNG_COLOUR_TYPES:
        raise InvalidMapError(f'{source}: PNG colour type {colour} is not valid')
    name, samples = _PNG_COLOUR_TYPES[colour]
    if depth != 8:
        raise InvalidMapError(
            f'{source}: PNG bit depth {depth} ({name}) is not supported; save the map as '
            '8-bit PNG or PGM')
    if compression != 0 or filtering != 0:
        raise InvalidMapError(f'{source}: unknown PNG compression or filter method')
    if interlace != 0:
        raise InvalidMapError(f'{source}: interlaced PNG is not supported; save it without '
                              'interlacing')
    if width * height > max_cells:
        raise InvalidMapError(
            f'{source}: image of {width} x {height} = {width * height} cells exceeds '
            f'max_map_cells = {max_cells}')
    stride = width * samples
    try:
        # Never inflate more than the image can hold: a zip bomb stops here.
        inflater = zlib.decompressobj()
        raw = inflater.decompress(b''.join(idat), height * (stride + 1))
    except zlib.error as exc:
        raise InvalidMapError(f'{source}: PNG image data is damaged: {exc}') from None
    rows = _unfilter(raw, height, stride, samples, source).reshape(height, width, samples)
    rgba = np.empty((height, width, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    has_alpha = samples in (2, 4) or transparency is not None
    if colour == 3:
        if palette is None or len(palette) % 3 or not palette:
            raise InvalidMapError(f'{source}: palette PNG without a valid PLTE chunk')
        table = np.full((256, 4), 255, dtype=np.uint8)
        entries = len(palette) // 3
        table[:entries, :3] = np.frombuffer(palette, dtype=np.uint8).reshape(-1, 3)
        if transparency is not None:
            alphas = np.frombuffer(transparency, dtype=np.uint8)[:entries]
            table[:len(alphas), 3] = alphas
        index = rows[..., 0]
        if int(index.max()) >= entries:
            raise InvalidMapError(
                f'{source}: PNG palette index {int(index.max())} has no entry '
                f'({entries} entries)')
        rgba[:] = table[index]
        return rgba, has_alpha
    colours = rows[..., :samples - 1] if samples in (2, 4) else rows
    rgba[..., :3] = colours if colours.shape[-1] == 3 else colours[..., :1]
    if samples in (2, 4):
        rgba[..., 3] = rows[..., -1]
    elif transparency is not None:
        # One colour (16-bit samples, the low byte counts at depth 8) is transparent.
        key = np.frombuffer(transparency, dtype='>u2').astype(np.uint8)
        if len(key) != (1 if colour == 0 else 3):
            raise InvalidMapError(f'{source}: PNG tRNS chunk of the wrong size')
        rgba[np.all(rows == key, axis=-1), 3] = 0
    return rgba, has_alpha


# ---------------------------------------------------------------------------
# Moving AI


def load_movingai_map(path: str | os.PathLike, *,
                      max_cells: int = DEFAULT_MAX_MAP_CELLS) -> GridMap:
    """
    Load a Moving AI benchmark ``.map`` file.

    Parameters
    ----------
    path : str or path-like
        The ``.map`` file (``type octile``, ``height H``, ``width W``,
        ``map``, then H lines of W characters).
    max_cells : int
        Largest accepted width x height.

    Returns
    -------
    GridMap
        Resolution 1 m/cell, origin (0, 0).  Grid row = Moving AI ``y`` (the
        line of the file, from the top), column = ``x``; rows are *not*
        flipped, so a ``.scen`` point ``(x, y)`` is cell ``(row=y, col=x)``.

    Raises
    ------
    InvalidMapError
        On a missing file, a bad header, a wrong row length or an unknown
        terrain character.

    Notes
    -----
    Terrain per the Moving AI format description: ``.``, ``G`` (ground) and
    ``S`` (swamp) are passable; ``@``, ``O`` (out of bounds), ``T`` (trees)
    and ``W`` (water) are blocked.

    """
    source = str(path)
    text = _read_file(path, 'Moving AI map', 'Moving AI map', 'ascii')
    lines = text.splitlines()
    header: dict[str, str] = {}
    index = 0
    while index < len(lines):
        line = lines[index].strip()
        index += 1
        if not line:
            continue
        if line == 'map':
            break
        key, _, value = line.partition(' ')
        header[key] = value.strip()
    else:
        raise InvalidMapError(f'{source}: no "map" line in the Moving AI header')
    sizes = {}
    for key in ('height', 'width'):
        if key not in header:
            raise InvalidMapError(f'{source}: missing "{key}" in the Moving AI header')
        try:
            sizes[key] = int(header[key])
        except ValueError:
            raise InvalidMapError(
                f'{source}: {key} must be an integer, got {header[key]!r}') from None
        if sizes[key] <= 0:
            raise InvalidMapError(f'{source}: {key} must be > 0, got {sizes[key]}')
    height, width = sizes['height'], sizes['width']
    if height * width > max_cells:
        raise InvalidMapError(
            f'{source}: map of {width} x {height} = {width * height} cells exceeds '
            f'max_map_cells = {max_cells}')
    rows = lines[index:index + height]
    if len(rows) < height:
        raise InvalidMapError(f'{source}: {len(rows)} map rows, header says height {height}')
    extra = [line for line in lines[index + height:] if line.strip()]
    if extra:
        raise InvalidMapError(
            f'{source}: {len(extra)} non-empty line(s) after the {height} map rows')
    for y, row in enumerate(rows):
        if len(row) != width:
            raise InvalidMapError(
                f'{source}: map row y={y} has {len(row)} characters, width is {width}')
    chars = np.frombuffer(''.join(rows).encode('ascii'), dtype=np.uint8).reshape(height, width)
    known = np.zeros(256, dtype=bool)
    blocked_lut = np.zeros(256, dtype=bool)
    for ch in MOVINGAI_PASSABLE | MOVINGAI_BLOCKED:
        known[ord(ch)] = True
    for ch in MOVINGAI_BLOCKED:
        blocked_lut[ord(ch)] = True
    unknown = ~known[chars]
    if unknown.any():
        y, x = (int(v) for v in np.argwhere(unknown)[0])
        raise InvalidMapError(
            f'{source}: unknown terrain character {chr(chars[y, x])!r} at x={x}, y={y}')
    return GridMap(blocked_lut[chars], 1.0, 0.0, 0.0)


def load_movingai_scenarios(path: str | os.PathLike) -> list[Scenario]:
    """
    Load a Moving AI ``.scen`` scenario file.

    Parameters
    ----------
    path : str or path-like
        ``version 1`` (optional) then one line per problem: ``bucket map
        width height start_x start_y goal_x goal_y optimal_length``,
        tab-separated (runs of spaces are accepted too).

    Returns
    -------
    list of Scenario
        In file order.

    Raises
    ------
    InvalidMapError
        On a missing file or a malformed line (with its line number).

    """
    source = str(path)
    text = _read_file(path, 'Moving AI scenario file', 'Moving AI scenarios', 'utf-8')
    scenarios = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        if number == 1 and line.split()[0] == 'version':
            continue
        fields = line.rstrip('\r\n').split('\t') if '\t' in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 9:
            raise InvalidMapError(
                f'{source} line {number}: expected 9 fields, got {len(fields)}: {line!r}')
        try:
            ints = [int(fields[i]) for i in (0, 2, 3, 4, 5, 6, 7)]
            optimal = float(fields[8])
        except ValueError:
            raise InvalidMapError(f'{source} line {number}: bad number in {line!r}') from None
        bucket, width, height, sx, sy, gx, gy = ints
        scenarios.append(Scenario(bucket, fields[1], width, height, sx, sy, gx, gy, optimal))
    return scenarios


# ---------------------------------------------------------------------------
# Bundled maps


def bundled_map_path(name: str = 'warehouse') -> Path:
    """
    Return the path of a map_server YAML shipped with the package.

    Parameters
    ----------
    name : str
        Map name without extension; ``'warehouse'`` is Nav2's warehouse map
        (Apache-2.0, see ``aaco_planner/maps/LICENSE-warehouse.md``).

    Returns
    -------
    pathlib.Path
        The YAML file; its PGM lies next to it.

    Raises
    ------
    FileNotFoundError
        If no bundled map has that name (the message lists those that exist).

    """
    maps = resources.files('aaco_planner').joinpath('maps')
    if not isinstance(name, str) or not _MAP_NAME_RE.match(name):
        raise FileNotFoundError(f'bad bundled map name {name!r}')
    candidate = maps.joinpath(f'{name}.yaml')
    if not candidate.is_file():
        names = sorted(entry.name[:-5] for entry in maps.iterdir()
                       if entry.name.endswith('.yaml')) if maps.is_dir() else []
        raise FileNotFoundError(
            f'no bundled map named {name!r}; available: {", ".join(names) or "none"}')
    return Path(str(candidate))


# ---------------------------------------------------------------------------
# Third-party maps (tests and benchmarks)

#: The environment variable that names the folder of the third-party maps.
MAPS_DIR_ENV = 'AACO_MAPS_DIR'

#: Where to get the third-party maps, for skip messages and the benchmark's notes.
MAPS_HELP = (
    f'set {MAPS_DIR_ENV} to a folder with ros/ (map_server maps: Nav2 nav2_bringup/maps '
    'warehouse, depot, tb3_sandbox from github.com/ros-navigation/navigation2; turtlebot3 '
    'from github.com/ROBOTIS-GIT/turtlebot3; aws_small_warehouse from '
    'github.com/aws-robotics/aws-robomaker-small-warehouse-world maps/002) and movingai/ '
    '(.map and -even-1.scen files from movingai.com/benchmarks), or put that folder at '
    '../shared/maps beside the checkout')


def third_party_maps_dir() -> Path:
    """
    Return the folder of the maps that do not ship with the package.

    ``$AACO_MAPS_DIR`` when set, else ``shared/maps`` next to the source
    checkout (``<checkout>/../shared/maps``).  The folder may not exist; see
    :func:`missing_maps_reason`.  Layout: ``ros/<set>/<map>.yaml`` and
    ``movingai/<map>.map`` with its ``.scen`` files.

    Returns
    -------
    pathlib.Path
        The folder (absolute).

    """
    explicit = os.environ.get(MAPS_DIR_ENV)
    if explicit:
        return Path(explicit).expanduser().resolve()
    checkout = Path(__file__).resolve().parents[2]
    return (checkout.parent / 'shared' / 'maps').resolve()


def missing_maps_reason(*parts: str) -> str | None:
    """
    Return why ``third_party_maps_dir() / parts`` cannot be used, or None when it exists.

    Parameters
    ----------
    *parts : str
        A path below the maps folder, e.g. ``'movingai'`` or
        ``'ros', 'nav2_bringup', 'warehouse.yaml'``.

    Returns
    -------
    str or None
        A message naming the missing path and how to get the maps (a
        pytest skip reason), or None.

    """
    target = third_party_maps_dir().joinpath(*parts)
    if target.exists():
        return None
    return f'third-party maps not found: {target} does not exist; {MAPS_HELP}'
