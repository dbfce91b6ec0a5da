"""
map_server maps: the YAML file (read with PyYAML) and its image (read with Pillow).

:func:`load_map_server_yaml` returns what Nav2's ``map_server`` would publish
for the same files: ``nav2_map_server`` ``map_io.cpp`` (``loadMapYaml`` and
``loadMapFromFile``) on the Jazzy branch since release 1.3.7, where the image
is reduced to one grey value per pixel and thresholded as below.  Row 0 of
the image is the top of the map (largest y); row 0 of the returned data is
the bottom, as in ``OccupancyGrid``.

Pillow detects the image format from the file's content, not its name, as
GraphicsMagick does for map_server: PGM, PNG (any bit depth, palette, grey
or colour, with or without alpha), JPEG, BMP, TIFF, GIF and the other
formats Pillow reads all load.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import struct
import zlib

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from PIL import UnidentifiedImageError
import yaml

from aaco_planner.core.errors import InvalidMapError
from aaco_planner.core.grid import DEFAULT_MAX_MAP_CELLS, DEFAULT_OCCUPIED_THRESHOLD, GridMap

__all__ = ['MAP_MODES', 'MapServerMap', 'load_map_server_yaml', 'occupancy_from_grey']

#: The ``mode`` values map_server understands (any case); ``trinary`` is its default.
MAP_MODES = ('trinary', 'scale', 'raw')

_REQUIRED_KEYS = ('image', 'resolution', 'origin', 'occupied_thresh', 'free_thresh', 'negate')
# The words yaml-cpp's bool conversion accepts; PyYAML already turns most of them into bools.
_TRUE_WORDS = frozenset({'y', 'Y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'})
_FALSE_WORDS = frozenset({'n', 'N', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off',
                          'OFF'})
# Pillow's single-band modes with more than 8 bits per sample.
_WIDE_GREY_MODES = frozenset({'I', 'I;16', 'I;16B', 'I;16L', 'I;16N', 'F'})
# Signatures of common map formats, to tell a damaged file from one that is no image.
_SIGNATURES = ((b'\x89PNG\r\n\x1a\n', 'PNG'), (b'P5', 'PGM'), (b'P2', 'PGM'),
               (b'\xff\xd8\xff', 'JPEG'), (b'BM', 'BMP'))
# What Pillow raises on a damaged or truncated image while decoding it.
_DECODE_ERRORS = (OSError, SyntaxError, ValueError, EOFError, struct.error, zlib.error)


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
        The image that was read.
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

        Returns
        -------
        GridMap
            The grid, row 0 at the bottom, with this map's geometry.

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


def load_map_server_yaml(path: str | os.PathLike, *,
                         max_cells: int = DEFAULT_MAX_MAP_CELLS) -> MapServerMap:
    """
    Load a map_server map (YAML + image) as map_server would publish it.

    Parameters
    ----------
    path : str or path-like
        The YAML file (a leading ``~/`` is expanded, as map_server does).
        Its ``image`` is read relative to the YAML's folder unless it is
        absolute.
    max_cells : int
        Largest accepted image (width x height); checked from the image
        header before any pixel is decoded.

    Returns
    -------
    MapServerMap
        The occupancy values (row 0 at the bottom) and the map geometry.

    Raises
    ------
    InvalidMapError
        On a missing or unreadable file, YAML that is not a mapping, a
        missing key, a bad value, an image Pillow cannot identify or decode,
        or too many cells; the message names the file and the value.

    Notes
    -----
    Keys, as map_server reads them: required ``image``, ``resolution``,
    ``origin`` (three numbers ``[x, y, yaw]``), ``occupied_thresh``,
    ``free_thresh`` and ``negate`` (an integer, non-zero is true, or a
    bool); optional ``mode`` (default ``trinary``, any case).  Numbers may
    be written as quoted strings (yaml-cpp converts them).  Other keys are
    ignored.  Beyond map_server, the thresholds must lie in [0, 1] with
    ``free_thresh <= occupied_thresh``, and ``resolution`` must be > 0.

    The pixel rules are :func:`occupancy_from_grey`'s.

    """
    yaml_path = Path(path)
    if str(path).startswith('~/'):
        yaml_path = yaml_path.expanduser()
    source = str(yaml_path)
    values = _read_yaml(yaml_path)
    missing = [key for key in _REQUIRED_KEYS if key not in values]
    if missing:
        raise InvalidMapError(f'{source}: missing key(s) {", ".join(missing)}')

    image = values['image']
    if not isinstance(image, str) or not image:
        raise InvalidMapError(f'{source}: image must be a non-empty file name, got {image!r}')
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path

    resolution_m = _number(values['resolution'], 'resolution', source)
    if resolution_m <= 0.0:
        raise InvalidMapError(f'{source}: resolution must be > 0, got {resolution_m}')
    origin = values['origin']
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise InvalidMapError(
            f'{source}: origin must be a list [x, y, yaw] of 3 numbers, got {origin!r}')
    origin_xyz = [_number(item, 'origin', source) for item in origin]
    occupied_thresh = _number(values['occupied_thresh'], 'occupied_thresh', source)
    free_thresh = _number(values['free_thresh'], 'free_thresh', source)
    for key, value in (('occupied_thresh', occupied_thresh), ('free_thresh', free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise InvalidMapError(f'{source}: {key} must be in [0, 1], got {value}')
    if free_thresh > occupied_thresh:
        raise InvalidMapError(
            f'{source}: free_thresh = {free_thresh} must be <= occupied_thresh = '
            f'{occupied_thresh}')
    negate = _negate(values['negate'], source)
    mode = values.get('mode', 'trinary')
    if not isinstance(mode, str) or mode.lower() not in MAP_MODES:
        raise InvalidMapError(
            f'{source}: mode must be one of {", ".join(MAP_MODES)}, got {mode!r}')
    mode = mode.lower()

    grey, alpha = _read_grey_image(image_path, max_cells)
    data = occupancy_from_grey(grey, alpha, mode=mode, negate=negate,
                               occupied_thresh=occupied_thresh, free_thresh=free_thresh)
    data = np.ascontiguousarray(data[::-1])
    data.setflags(write=False)
    return MapServerMap(data=data, resolution_m=resolution_m, origin_x_m=origin_xyz[0],
                        origin_y_m=origin_xyz[1], origin_yaw_rad=origin_xyz[2],
                        image_path=image_path, mode=mode, negate=negate,
                        occupied_thresh=occupied_thresh, free_thresh=free_thresh)


def occupancy_from_grey(grey: NDArray[np.uint8], alpha: NDArray[np.uint8] | None = None, *,
                        mode: str = 'trinary', negate: bool = False,
                        occupied_thresh: float = 0.65,
                        free_thresh: float = 0.196) -> NDArray[np.int8]:
    """
    Convert grey pixel values to occupancy values with map_server's rules.

    Parameters
    ----------
    grey : ndarray of uint8
        One grey value per pixel, 0 black .. 255 white (any shape), as
        map_server reduces the image (see Notes).  Not modified.
    alpha : ndarray of uint8, optional
        The image's alpha (255 opaque), same shape; None when the image has
        no alpha channel and no transparent colour.
    mode : str
        ``'trinary'``, ``'scale'`` or ``'raw'``.
    negate : bool
        White means occupied.
    occupied_thresh, free_thresh : float
        The YAML's thresholds.

    Returns
    -------
    ndarray of int8
        ``-1`` or ``0..100``, same shape and row order as ``grey``.

    Raises
    ------
    InvalidMapError
        On an unknown mode.

    Notes
    -----
    Grey value (how map_server's GraphicsMagick reduces the image, Q16):
    a grey image keeps its values; colour is Rec. 601 luma on 16-bit
    samples, ``((306 R + 601 G + 117 B) * 257 >> 10) // 257`` for 8-bit
    ``R, G, B`` (a palette image by its colours).  16-bit grey ``v`` becomes
    ``v // 257``.  Pillow reduces 16-bit colour to 8 bits per sample and
    scales a PGM whose maxval is not 255 or 65535 to 8 bits itself, which
    can differ from GraphicsMagick by one grey level.

    In single precision, as map_server computes: ``shade = grey / 255``,
    ``p = shade`` if ``negate`` else ``1 - shade``, and the thresholds are
    rounded to single precision.

    trinary
        ``p >= occupied_thresh`` -> 100, ``p <= free_thresh`` -> 0 (this
        test wins when both hold), else -1.  Since Nav2 1.3.7 both tests are
        inclusive (earlier releases compared strictly).
    scale
        As trinary, and a ``p`` strictly between the thresholds becomes
        ``round((p - free_thresh) / (occupied_thresh - free_thresh) * 100)``
        (half away from zero; the difference of the thresholds is taken in
        double precision).
    raw
        ``grey`` itself when it is 0..100, else -1; ``negate``, the
        thresholds and alpha are not used.

    Alpha: in trinary and scale mode, a pixel whose alpha is below 255 is
    unknown (-1).  An image has alpha when it has an alpha channel or a
    transparent colour (PNG ``tRNS``).

    Examples
    --------
    >>> occupancy_from_grey(np.array([0, 128, 254, 255], np.uint8)).tolist()
    [100, -1, 0, 0]

    """
    if mode not in MAP_MODES:
        raise InvalidMapError(f'mode must be one of {", ".join(MAP_MODES)}, got {mode!r}')
    grey = np.asarray(grey, dtype=np.uint8)
    out = np.full(grey.shape, -1, dtype=np.int8)
    if mode == 'raw':
        inside = grey <= 100
        out[inside] = grey[inside].astype(np.int8)
        return out
    shade = grey.astype(np.float32) / np.float32(255.0)
    occ = shade if negate else np.float32(1.0) - shade
    occupied_f = np.float32(occupied_thresh)
    free_f = np.float32(free_thresh)
    out[occ >= occupied_f] = 100
    out[occ <= free_f] = 0
    if mode == 'scale':
        between = (occ > free_f) & (occ < occupied_f)
        if between.any():
            span = np.float32(occupied_thresh - free_thresh)
            scaled = (occ[between] - free_f) / span * np.float32(100.0)
            # std::round: half away from zero (all values here are positive).
            whole = np.floor(scaled)
            out[between] = (whole + (scaled - whole >= np.float32(0.5))).astype(np.int8)
    if alpha is not None:
        out[np.asarray(alpha) < 255] = -1
    return out


def _read_yaml(yaml_path: Path) -> dict:
    """Return the YAML file's top-level mapping, or raise InvalidMapError."""
    source = str(yaml_path)
    try:
        text = yaml_path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise InvalidMapError(f'map YAML not found: {source}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidMapError(f'cannot read map YAML {source}: {exc}') from None
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InvalidMapError(f'{source}: not valid YAML: {exc}') from None
    if not isinstance(values, dict):
        raise InvalidMapError(
            f'{source}: expected a mapping of "key: value" entries, got '
            f'{type(values).__name__} {values!r:.60}')
    return values


def _number(value: object, key: str, source: str) -> float:
    """Return a YAML value as a finite float (a number, or a string holding one)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise InvalidMapError(f'{source}: {key} must be a number, got {value!r}')
    try:
        number = float(value)
    except ValueError:
        raise InvalidMapError(f'{source}: {key} must be a number, got {value!r}') from None
    if not math.isfinite(number):
        raise InvalidMapError(f'{source}: {key} must be finite, got {value!r}')
    return number


def _negate(value: object, source: str) -> bool:
    """Read ``negate`` like map_server: an integer (non-zero is true), else a bool."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value != 0
    if isinstance(value, str):
        text = value.strip()
        try:
            return int(text) != 0
        except ValueError:
            pass
        if text in _TRUE_WORDS:
            return True
        if text in _FALSE_WORDS:
            return False
    raise InvalidMapError(f'{source}: negate must be 0, 1, true or false, got {value!r}')


def _read_grey_image(path: Path, max_cells: int):
    """
    Return ``(grey, alpha)`` of a map image, reduced as map_server reduces it.

    The size is checked from the header (Pillow opens lazily) before any
    pixel is decoded.  ``alpha`` is None for an image without transparency.
    """
    source = str(path)
    try:
        image = Image.open(path)
    except FileNotFoundError:
        raise InvalidMapError(f'map image not found: {source}') from None
    except UnidentifiedImageError:
        known = _format_name(path)
        if known != 'map':
            raise InvalidMapError(
                f'{source}: damaged or truncated {known} image (Pillow cannot read its '
                'header)') from None
        raise InvalidMapError(
            f'{source}: not an image format Pillow can read (first bytes '
            f'{_first_bytes(path)!r})') from None
    except Image.DecompressionBombError as exc:
        raise InvalidMapError(f'{source}: {exc}') from None
    except (SyntaxError, ValueError, EOFError, struct.error) as exc:
        # A plugin recognised the format but could not parse the header.
        raise InvalidMapError(
            f'{source}: damaged or truncated {_format_name(path)} image: {exc}') from None
    except OSError as exc:
        raise InvalidMapError(f'cannot read map image {source}: {exc}') from None
    with image:
        width, height = image.size
        if width <= 0 or height <= 0:
            raise InvalidMapError(f'{source}: image size must be > 0, got {width} x {height}')
        if width * height > max_cells:
            raise InvalidMapError(
                f'{source}: image of {width} x {height} = {width * height} cells exceeds '
                f'max_map_cells = {max_cells}')
        try:
            image.load()
            return _grey_of(image), _alpha_of(image)
        except _DECODE_ERRORS as exc:
            raise InvalidMapError(
                f'{source}: cannot decode the {image.format or "map"} image '
                f'({width} x {height}): {exc}') from None


def _grey_of(image: Image.Image) -> NDArray[np.uint8]:
    """Return map_server's grey value of every pixel (row 0 at the top)."""
    if image.mode in ('L', 'LA'):
        return np.asarray(image.getchannel('L'), dtype=np.uint8)
    if image.mode in _WIDE_GREY_MODES:
        wide = np.clip(np.asarray(image, dtype=np.float64), 0, 65535).astype(np.uint32)
        return (wide // 257).astype(np.uint8)
    if image.mode == '1':
        return np.asarray(image.convert('L'), dtype=np.uint8)
    rgb = np.asarray(image.convert('RGB'), dtype=np.uint32)
    # GraphicsMagick Q16: samples scaled by 257, integer Rec. 601 luma, then back to 8 bits.
    luma16 = (306 * rgb[..., 0] + 601 * rgb[..., 1] + 117 * rgb[..., 2]) * 257 >> 10
    return (luma16 // 257).astype(np.uint8)


def _alpha_of(image: Image.Image) -> NDArray[np.uint8] | None:
    """Return the alpha of every pixel, or None when the image has no transparency."""
    if 'A' in image.getbands():
        return np.asarray(image.getchannel('A'), dtype=np.uint8)
    if 'transparency' not in image.info:
        return None
    if image.mode in _WIDE_GREY_MODES:
        # A transparent 16-bit grey value: Pillow cannot convert these to RGBA.
        key = image.info['transparency']
        return np.where(np.asarray(image) == key, 0, 255).astype(np.uint8)
    return np.asarray(image.convert('RGBA'), dtype=np.uint8)[..., 3]


def _first_bytes(path: Path) -> bytes:
    """Return a file's first 8 bytes for an error message (empty if unreadable)."""
    try:
        with open(path, 'rb') as stream:
            return stream.read(8)
    except OSError:
        return b''


def _format_name(path: Path) -> str:
    """Return the format a file's first bytes announce (PNG, PGM, ...), else ``'map'``."""
    head = _first_bytes(path)
    return next((name for magic, name in _SIGNATURES if head.startswith(magic)), 'map')
