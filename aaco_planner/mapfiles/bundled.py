"""The maps that ship with the package (``aaco_planner/maps``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
import re

__all__ = ['bundled_map_path']

_MAP_NAME_RE = re.compile(r'^[A-Za-z0-9_\-]+$')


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
