"""
The planner's configuration: :class:`PlannerConfig`, its rules and the presets.

:class:`PlannerConfig` is made from the rows of the one parameter table
(:data:`aaco_planner.core.parameters.PARAMETERS`) of the groups algorithm and
paper / ablation; :data:`CONFIG_FIELDS` is those rows under their field
names, with ``PlannerConfig``'s defaults (the table's, but for
:data:`~aaco_planner.core.parameters.CONFIG_DEFAULT_CHANGES`).
:func:`validation_problems` checks ranges and the cross-field rules.

Presets (:data:`PRESETS`): ``default`` (the measured best, the table's
defaults), ``paper`` (the paper's A*-ACO rules) and ``traditional`` (the
paper's baseline ACO).
"""

from __future__ import annotations

from dataclasses import field as dataclass_field
from dataclasses import fields, make_dataclass, replace
from typing import Any

from .errors import InvalidConfigError
from .parameters import (ALGORITHMS, coerce, CONFIG_DEFAULT_CHANGES, CONFIG_GROUPS,
                         DEPOSIT_LENGTHS, HEURISTICS, PARAMETERS, ParameterSpec, range_problem,
                         SHORTCUT_MODES, SMOOTHING_MODES)

__all__ = ['CONFIG_FIELDS', 'PlannerConfig', 'PRESETS', 'ALGORITHMS', 'HEURISTICS',
           'SMOOTHING_MODES', 'SHORTCUT_MODES', 'DEPOSIT_LENGTHS', 'range_problem',
           'validation_problems']

#: The table's PlannerConfig rows, named by their field, with PlannerConfig's defaults.
CONFIG_FIELDS: tuple[ParameterSpec, ...] = tuple(
    spec._replace(name=spec.field,
                  default=CONFIG_DEFAULT_CHANGES.get(spec.field, spec.default))
    for spec in PARAMETERS if spec.group in CONFIG_GROUPS)

_FIELD_BY_NAME = {f.name: f for f in CONFIG_FIELDS}


class _ConfigMethods:
    """Validation, conversion and presets of :class:`PlannerConfig`."""

    def __post_init__(self) -> None:
        for f in fields(self):
            spec = _FIELD_BY_NAME[f.name]
            object.__setattr__(self, f.name, coerce(spec, getattr(self, f.name),
                                                    strict=False))
        self.validate()

    def validate(self) -> None:
        """
        Check every range and the cross-field rules.

        Raises
        ------
        InvalidConfigError
            Naming the field, its value and the rule it breaks.

        """
        problems = validation_problems(self.as_dict())
        if problems:
            raise InvalidConfigError('; '.join(problems))

    def as_dict(self) -> dict[str, Any]:
        """Return the configuration as a plain ``{name: value}`` dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def replace(self, **changes: Any):
        """Return a validated copy with ``changes`` applied."""
        unknown = sorted(set(changes) - set(_FIELD_BY_NAME))
        if unknown:
            raise InvalidConfigError(f'unknown configuration field(s): {", ".join(unknown)}')
        return replace(self, **changes)

    @classmethod
    def preset(cls, name: str, **overrides: Any):
        """
        Return a configuration of :data:`PRESETS` with ``overrides`` applied.

        ``'default'`` is the measured best configuration, ``'paper'`` the
        paper's A*-ACO rules, ``'traditional'`` the paper's baseline ACO.
        """
        if name not in PRESETS:
            raise InvalidConfigError(
                f'unknown preset {name!r}; choose one of {", ".join(sorted(PRESETS))}')
        return cls(**{**PRESETS[name], **overrides})


# The dataclass is made from the table, so every default is written once.
PlannerConfig = make_dataclass(
    'PlannerConfig', [(f.name, f.type, dataclass_field(default=f.default))
                      for f in CONFIG_FIELDS],
    bases=(_ConfigMethods,), frozen=True, eq=True, namespace={'__module__': __name__})
PlannerConfig.__doc__ = """
    An immutable, validated planner configuration.

    Every field, with its default and range, is described in
    :data:`CONFIG_FIELDS`, from which this class is made.  Build one with
    keyword arguments or from a preset with :meth:`preset`; both validate the
    whole configuration and raise :class:`InvalidConfigError` with the reason.
    Values convert losslessly (``beta=5`` is 5.0, ``ant_count=5.0`` is 5);
    a bool or a string never becomes a number.  The defaults are the node's
    but for ``max_planning_time_s`` 0, no time budget, so that a seeded plan
    is reproducible (see :mod:`aaco_planner.core.parameters`, Defaults).

    Examples
    --------
    >>> PlannerConfig.preset('traditional').pruning_k
    8
    >>> PlannerConfig(beta=5.0).beta
    5.0

    """


def validation_problems(values: dict[str, Any]) -> list[str]:
    """
    Return every range and cross-field problem of a ``{field: value}`` dict.

    Keys are PlannerConfig field names.  Missing names take their defaults,
    so a partial dict can be checked.  An empty list means the values are
    valid.  :func:`aaco_planner.core.settings.validation_problems` checks a
    set of parameter names (the node's sets, parameter files) with it.
    """
    merged = {f.name: f.default for f in CONFIG_FIELDS}
    merged.update(values)
    problems = [problem for spec in CONFIG_FIELDS
                if (problem := range_problem(spec, merged[spec.name])) is not None]
    # Cross-field rules.
    if merged['astar_init'] and not merged['tau_astar'] >= merged['tau_base']:
        problems.append(f'tau_astar = {merged["tau_astar"]} must be >= tau_base = '
                        f'{merged["tau_base"]} (the A* path is reinforced, not penalised)')
    if merged['heuristic'] == 'bidirectional_enhanced':
        if merged['w_start'] + merged['w_goal'] <= 0.0:
            problems.append('w_start + w_goal must be > 0 for bidirectional_enhanced')
        if merged['heuristic_epsilon'] == 0.0 and merged['w_start'] == 0.0:
            problems.append('heuristic_epsilon must be > 0 when w_start = 0 '
                            '(eta would be infinite at the goal)')
    connectivity = merged['astar_connectivity']
    if isinstance(connectivity, int) and connectivity not in (8, 16):
        problems.append(f'astar_connectivity = {connectivity} must be 8 or 16')
    factor = merged['downsample_factor']
    if isinstance(factor, int) and factor > 1 and factor % 2 == 0:
        problems.append(f'downsample_factor = {factor} must be odd (1, 3, 5, ...) so that coarse '
                        f'cell centres are cell centres of the map')
    if (merged['stagnation_limit'] and merged['max_iterations']
            and merged['stagnation_limit'] > merged['max_iterations']):
        problems.append(f'stagnation_limit = {merged["stagnation_limit"]} must be <= '
                        f'max_iterations = {merged["max_iterations"]}')
    return problems


#: The paper's A*-ACO rules (its heuristic, pruning, greedy shortcuts, 8-connected A*).
_PAPER = {
    'heuristic': 'bidirectional_enhanced',
    'shortcut': 'greedy',
    'astar_connectivity': 8,
    'deposit_length': 'raw',
    'ant_count': 50,
}

#: The configurations by name; ``PlannerConfig.preset(name)``, ``aaco_plan --preset``.
PRESETS: dict[str, dict[str, Any]] = {
    'default': {},
    'paper': dict(_PAPER),
    'traditional': {
        **_PAPER,
        'algorithm': 'aco',
        'astar_init': False,
        'heuristic': 'goal',
        'elite_weight': 0.0,
        'pruning_k': 8,
        'stagnation_limit': 0,
        'smoothing': 'none',
    },
}
