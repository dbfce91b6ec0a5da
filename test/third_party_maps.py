"""
Where the third-party maps of the tests and benchmarks are.

The maps that do not ship with the package (Nav2 and AWS warehouses,
turtlebot3, Moving AI) are found in one place: ``$AACO_MAPS_DIR`` when set,
else ``shared/maps`` beside the source checkout.  The tests import this
module; the benchmarks import it too (``benchmarks/suite_real.py``).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ['MAPS_DIR_ENV', 'MAPS_HELP', 'missing_maps_reason', 'third_party_maps_dir']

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
    checkout = Path(__file__).resolve().parents[1]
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
