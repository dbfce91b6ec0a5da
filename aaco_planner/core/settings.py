"""
The settings one plan runs with: an immutable snapshot of every parameter.

:func:`settings_from_values` checks a ``{parameter name: value}`` set (types
strictly, ranges, choices and the cross-field rules) and builds a
:class:`PlannerSettings`: the algorithm rows become its
:class:`~aaco_planner.core.config.PlannerConfig`, every other row of the
table (:data:`aaco_planner.core.parameters.PARAMETERS`) an attribute under
its field name.  Nothing is listed here by hand, so a new row of the table is
a new attribute.  The node holds one snapshot per parameter state (each plan
keeps the one it started with); ``aaco_plan`` builds one from its command
line.
"""

from __future__ import annotations

from dataclasses import make_dataclass
from typing import Any, Mapping

from .config import PlannerConfig
from .config import validation_problems as config_validation_problems
from .errors import InvalidConfigError
from .parameters import (default_values, GROUP_MAP, PARAMETER_BY_NAME, PARAMETERS,
                         value_problem)

__all__ = ['PlannerSettings', 'MAP_SETTINGS', 'settings_from_values', 'validation_problems',
           'validation_problems_for_set']

#: The rows that are attributes of the snapshot (map, output, ros), in table order.
_ATTRIBUTE_ROWS = tuple(spec for spec in PARAMETERS if spec.core_field is None)
_MAP_ROWS = tuple(spec for spec in PARAMETERS if spec.group == GROUP_MAP)
#: Parameters that change how a received map becomes the planning grid (the group map).
MAP_SETTINGS = tuple(spec.name for spec in _MAP_ROWS)


class _SettingsMethods:
    """The methods of :class:`PlannerSettings`."""

    def map_key(self) -> tuple:
        """Return the values that decide the planning grid of a map (the group map)."""
        return tuple(getattr(self, spec.field) for spec in _MAP_ROWS)


PlannerSettings = make_dataclass(
    'PlannerSettings',
    [('config', PlannerConfig)] + [(spec.field, spec.type) for spec in _ATTRIBUTE_ROWS]
    + [('values', Mapping[str, Any])],
    bases=(_SettingsMethods,), frozen=True, eq=True, namespace={'__module__': __name__})
PlannerSettings.__doc__ = '\n'.join([
    '',
    '    The immutable settings one plan runs with (built by settings_from_values).',
    '',
    '    Attributes',
    '    ----------',
    '    config : PlannerConfig',
    '        The algorithm configuration (the groups algorithm and paper / ablation).',
    *[f'    {spec.field} : {spec.type.__name__}\n        ``{spec.name}``: {spec.description}'
      for spec in _ATTRIBUTE_ROWS],
    '    values : mapping',
    '        Every parameter value by parameter name (read-only).',
    '',
])


class _FrozenDict(dict):
    """A dict that refuses changes (the snapshot must stay as it was)."""

    def _refuse(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError('parameter snapshots are immutable')

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse


def _config_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """Return the PlannerConfig fields of a ``{parameter name: value}`` set."""
    return {spec.core_field: values[spec.name] for spec in PARAMETERS
            if spec.core_field is not None and spec.name in values}


def validation_problems(values: Mapping[str, Any]) -> list[str]:
    """
    Return every problem of a ``{name: value}`` set (empty when it is valid).

    Names missing from ``values`` take their defaults.  Each value is checked
    with :func:`~aaco_planner.core.parameters.value_problem` (strict types);
    when all pass, the configuration's cross-field rules
    (:func:`aaco_planner.core.config.validation_problems`) are checked too.
    """
    problems = [problem for name, value in values.items()
                if (problem := value_problem(name, value)) is not None]
    if problems:
        return problems
    merged = {**default_values(), **values}
    return config_validation_problems(_config_values(merged))


def validation_problems_for_set(current: Mapping[str, Any], offered: Mapping[str, Any],
                                whole_set: Mapping[str, Any] | None = None) -> list[str]:
    """
    Return the problems of setting ``offered`` on top of ``current`` (empty when fine).

    Parameters
    ----------
    current : mapping
        The values in force.
    offered : mapping
        The values this call sets (one parameter of a non-atomic set, or the
        whole of an atomic one).
    whole_set : mapping, optional
        Every value of the request ``offered`` belongs to.  The cross-field
        rules are checked against the values the whole set leaves: ``current``
        with each of its individually valid values applied, so a legal set
        passes whatever its order, and every member of a set whose result
        breaks a rule is refused with the same reason.

    """
    problems = [problem for name, value in offered.items()
                if (problem := value_problem(name, value)) is not None]
    if problems:
        return problems
    values = dict(current)
    for name, value in (whole_set or {}).items():
        if name in PARAMETER_BY_NAME and value_problem(name, value) is None \
                and not PARAMETER_BY_NAME[name].read_only:
            values[name] = value
    values.update(offered)
    return validation_problems(values)


def settings_from_values(values: Mapping[str, Any]) -> PlannerSettings:
    """
    Build the immutable settings snapshot from ``{name: value}``.

    Missing names take their defaults (the node's).

    Raises
    ------
    aaco_planner.core.errors.InvalidConfigError
        If the values are not valid (see :func:`validation_problems`).

    """
    problems = validation_problems(values)
    if problems:
        raise InvalidConfigError('; '.join(problems))
    merged = {**default_values(), **values}
    return PlannerSettings(
        config=PlannerConfig(**_config_values(merged)),
        **{spec.field: merged[spec.name] for spec in _ATTRIBUTE_ROWS},
        values=_FrozenDict(merged))
