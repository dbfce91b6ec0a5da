"""
map_server's per-pixel rule written out one pixel at a time, for the map tests.

A scalar restatement of ``nav2_map_server`` ``map_io.cpp`` (Jazzy, 1.3.7 and
later), independent of the loader's vectorised code: GraphicsMagick's grey
value of a pixel, then the mode's rule in single precision.
"""

from __future__ import annotations

import math

import numpy as np


def grey_of_rgb(red: int, green: int, blue: int) -> int:
    """Return GraphicsMagick's (Q16) 8-bit grey of an 8-bit colour: Rec. 601 luma."""
    red16, green16, blue16 = 257 * red, 257 * green, 257 * blue
    luma16 = (306 * red16 + 601 * green16 + 117 * blue16) >> 10
    return luma16 // 257


def grey_of_16bit(value: int) -> int:
    """Return GraphicsMagick's (Q16) 8-bit grey of a 16-bit grey sample."""
    return value // 257


def map_server_cell(grey: int, alpha: int = 255, *, mode: str = 'trinary',
                    negate: bool = False, occupied_thresh: float = 0.65,
                    free_thresh: float = 0.196) -> int:
    """Return the occupancy value map_server gives a pixel of this grey and alpha."""
    if mode == 'raw':
        return grey if grey <= 100 else -1
    if alpha < 255:
        return -1
    shade = np.float32(grey) / np.float32(255.0)
    occ = shade if negate else np.float32(1.0) - shade
    occ_t, free_t = np.float32(occupied_thresh), np.float32(free_thresh)
    value = -1
    if occ >= occ_t:
        value = 100
    if occ <= free_t:
        value = 0
    if mode == 'scale' and free_t < occ < occ_t:
        scaled = float((occ - free_t) / np.float32(occupied_thresh - free_thresh)
                       * np.float32(100.0))
        value = math.floor(scaled) + (1 if scaled - math.floor(scaled) >= 0.5 else 0)
    return value
