"""
Map files: readers that turn map files into the core's :class:`GridMap`.

Kept out of :mod:`aaco_planner.core`, which plans on arrays and reads no
files.

map_server (:mod:`.map_server`)
    :func:`load_map_server_yaml` reads a Nav2 map_server YAML with PyYAML
    and its image with Pillow, and converts the pixels exactly as
    ``nav2_map_server`` does (modes trinary, scale and raw).
Moving AI (:mod:`.movingai`)
    :func:`load_movingai_map` and :func:`load_movingai_scenarios` read the
    grid benchmark's ``.map`` and ``.scen`` files.
Bundled maps (:mod:`.bundled`)
    :func:`bundled_map_path` finds a map shipped with the package.
"""

from .bundled import bundled_map_path
from .map_server import load_map_server_yaml, MAP_MODES, MapServerMap, occupancy_from_grey
from .movingai import (load_movingai_map, load_movingai_scenarios, MOVINGAI_BLOCKED,
                       MOVINGAI_PASSABLE, Scenario)

__all__ = [
    'MAP_MODES', 'MOVINGAI_BLOCKED', 'MOVINGAI_PASSABLE', 'MapServerMap', 'Scenario',
    'bundled_map_path', 'load_map_server_yaml', 'load_movingai_map', 'load_movingai_scenarios',
    'occupancy_from_grey',
]
