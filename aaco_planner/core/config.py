"""
Planner configuration: one table of fields, one validation routine, presets.

:data:`CONFIG_FIELDS` is the single source of every tunable value (type,
default, range, description).  :class:`PlannerConfig` is built from it, and
the ROS layer builds its parameter descriptors from it too.
"""

from __future__ import annotations

from dataclasses import field as dataclass_field
from dataclasses import fields, make_dataclass, replace
import math
from typing import Any, NamedTuple

from .errors import InvalidConfigError

__all__ = ['ConfigField', 'CONFIG_FIELDS', 'PlannerConfig', 'PRESETS', 'ALGORITHMS',
           'HEURISTICS', 'SMOOTHING_MODES', 'SHORTCUT_MODES', 'DEPOSIT_LENGTHS', 'range_problem',
           'validation_problems']

ALGORITHMS = ('aaco', 'aco', 'astar')
HEURISTICS = ('goal', 'bidirectional', 'bidirectional_enhanced', 'detour')
SMOOTHING_MODES = ('exact', 'sampled', 'none')
SHORTCUT_MODES = ('greedy', 'optimal')
DEPOSIT_LENGTHS = ('raw', 'smoothed')


class ConfigField(NamedTuple):
    """One tunable value: its type, default, inclusive range and meaning."""

    name: str
    type: type
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    #: True when ``min`` itself is not allowed (a strict lower bound).
    min_exclusive: bool = False


CONFIG_FIELDS: tuple[ConfigField, ...] = (
    ConfigField('algorithm', str, 'aaco',
                'aaco (A*-guided ACO), aco (traditional ACO) or astar (A* + smoothing only)',
                choices=ALGORITHMS),
    ConfigField('alpha', float, 1.0, 'pheromone exponent alpha', 0.0, 10.0),
    ConfigField('beta', float, 7.0, 'heuristic exponent beta', 0.0, 20.0),
    ConfigField('rho', float, 0.9, 'pheromone evaporation rate rho', 0.0, 1.0),
    ConfigField('q', float, 1.0, 'pheromone deposit constant Q', 0.0, 1e6, min_exclusive=True),
    ConfigField('ant_count', int, 20,
                'ants per iteration M (the paper: 50; 20 measured as short and faster with '
                'the detour heuristic)', 1, 1000),
    ConfigField('max_iterations', int, 100, 'iteration limit', 1, 10000),
    ConfigField('astar_connectivity', int, 16,
                'moves of the guide (A* or the cost-to-go field it walks down): 8 (the paper) '
                'or 16 (ours: knight moves too, each crossing only free cells; paths nearer '
                'straight lines, which smooth shorter)',
                8, 16),
    ConfigField('astar_init', bool, True,
                'improvement 1: seed pheromone on the A* path (tau_astar) over tau_base'),
    ConfigField('tau_base', float, 2.0, 'initial pheromone tau_0 on every edge',
                0.0, 1e6, min_exclusive=True),
    ConfigField('tau_astar', float, 15.0, 'initial pheromone on A* path edges (tau_0 + dtau_A)',
                0.0, 1e6, min_exclusive=True),
    ConfigField('heuristic', str, 'detour',
                'improvement 2: the paper\'s goal = 1/d(j,E), bidirectional = 1/(d(S,j)+d(j,E)), '
                'bidirectional_enhanced = 1/(w_start d(S,j) + w_goal d(j,E) + epsilon)^gamma; '
                'or detour (ours) = 1/(1 + c_ij + D_j - D_i)^beta with D the exact cost-to-go '
                'to the goal, which keeps ants alive on large maps; pruning keeps the K moves '
                'nearest the goal (the paper) or with the smallest detour',
                choices=HEURISTICS),
    ConfigField('w_start', float, 0.1, 'enhanced heuristic weight w1 on d(S,j)', 0.0, 100.0),
    ConfigField('w_goal', float, 1.0, 'enhanced heuristic weight w2 on d(j,E)', 0.0, 100.0),
    ConfigField('heuristic_epsilon', float, 1.0, 'enhanced heuristic offset epsilon [cells]',
                0.0, 1e6),
    ConfigField('gamma', float, 3.0, 'enhanced heuristic exponent gamma', 0.0, 10.0,
                min_exclusive=True),
    ConfigField('elite_weight', float, 2.0,
                'improvement 4: elite deposit e*Q/L_best on the best path; 0 is off', 0.0, 1e3),
    ConfigField('pruning_k', int, 5,
                'improvement 5: keep the K allowed neighbours nearest the goal; 8 is off', 1, 8),
    ConfigField('stagnation_limit', int, 3,
                'stop after this many iterations without a shorter best path; 0 is off',
                0, 10000),
    ConfigField('smoothing', str, 'exact',
                'improvement 3: line-of-sight shortcutting with the exact (every touched cell) '
                'or the paper\'s sampled test, or none', choices=SMOOTHING_MODES),
    ConfigField('shortcut', str, 'optimal',
                'how smoothing picks shortcuts: greedy (the paper: farthest visible point) or '
                'optimal (ours: the shortest chain of mutually visible path points, for the '
                'guide and the colony path that smooths shortest greedily)',
                choices=SHORTCUT_MODES),
    ConfigField('deposit_length', str, 'raw',
                'the length that scores an ant (deposit, iteration best, elite, stagnation): '
                'raw (the paper: its 8-connected length) or smoothed (ours: after greedy '
                'shortcutting with the smoothing test; shorter paths, several times slower)',
                choices=DEPOSIT_LENGTHS),
    ConfigField('los_sample_step', float, 0.5,
                'sample spacing delta of the sampled line-of-sight test [cells]',
                0.01, 10.0),
    ConfigField('goal_tolerance_m', float, 0.5,
                'a blocked goal moves to the nearest free cell within this distance [m]',
                0.0, 1e3),
    ConfigField('start_escape_m', float, 0.5,
                'a blocked start (e.g. inside inflation) escapes to the nearest free cell '
                'within this distance [m]', 0.0, 1e3),
    ConfigField('max_planning_time_s', float, 0.0,
                'planning time budget [s] for the colony; when it runs out the best path so '
                'far (A*\'s at least, which always completes) is returned; 0 is no budget',
                0.0, 3600.0),
    ConfigField('seed', int, -1, 'random seed; -1 draws a fresh one per plan', -1, 2**31 - 1),
    ConfigField('downsample_factor', int, 1,
                'plan on a grid coarser by this odd factor (a coarse cell is blocked '
                'when any of its cells is); 1 is off', 1, 15),
    ConfigField('warm_start', bool, False,
                'ours: a replan to a goal whose state is cached (Planner with a replan '
                'cache, the node) starts the colony from that plan\'s pheromone (its pattern '
                'scaled onto tau_base..tau_astar) as well as the A* seeding'),
    ConfigField('replan_iterations', int, 0,
                'ours: colony iterations of a replan that reuses the cached state of its '
                'goal (the guide is a walk down the cached field and the rest of the last path '
                'to it is a candidate; with warm_start the ants start from that goal\'s '
                'pheromone); 0 smooths those candidates without a colony', 0, 10000),
    ConfigField('region_detour', float, 0.1,
                'ours, with the detour heuristic: the ants may use the cells j with '
                'octile(S, j) + D_j <= (1 + region_detour) D_S, so every path at most that '
                'fraction longer than the optimum stays open and the pheromone covers no more',
                0.0, 100.0),
    ConfigField('cost_weight', float, 0.0,
                'ours: weight of the cost layer (grid.cost, in [0, 1)) in the objective '
                'J = length + cost_weight * integral of cost ds + turn_weight * turning; a '
                'step of length L between cells a and b costs L * (1 + cost_weight * '
                '(cost_a + cost_b) / 2) to the guide and the ants (a knight move: the mean '
                'over the four cells it passes), and smoothing takes a shortcut only when it '
                'does not raise length + cost_weight * cost; 0 is length-only planning (no '
                'effect without a cost layer)', 0.0, 1000.0),
    ConfigField('turn_weight', float, 0.0,
                'ours: weight of turning in the objective J [m/rad]: the sum of |heading '
                'changes| of the smoothed path, which ranks the ants (deposit_length = '
                'smoothed) and the final candidates; 0 is off', 0.0, 1000.0),
    ConfigField('corridor_radius_cells', int, 0,
                'restrict the colony to cells within this distance of the A* path '
                '[planning cells]; 0 is the whole map', 0, 100000),
)

_FIELD_BY_NAME = {f.name: f for f in CONFIG_FIELDS}


class _ConfigMethods:
    """Validation, conversion and presets of :class:`PlannerConfig`."""

    def __post_init__(self) -> None:
        for f in fields(self):
            spec = _FIELD_BY_NAME[f.name]
            object.__setattr__(self, f.name, _coerce(spec, getattr(self, f.name)))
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
        paper's A*-ACO rules (``'aaco'`` is the same), ``'traditional'`` the
        paper's baseline ACO.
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

    Examples
    --------
    >>> PlannerConfig.preset('traditional').pruning_k
    8
    >>> PlannerConfig(beta=5.0).beta
    5.0

    """


def _coerce(spec: ConfigField, value: Any) -> Any:
    """Return ``value`` as the field's type, refusing lossy or wrong-typed values."""
    if spec.type is bool:
        if isinstance(value, bool):
            return value
        raise InvalidConfigError(f'{spec.name} must be a bool, got {value!r}')
    if spec.type is str:
        if isinstance(value, str):
            return value
        raise InvalidConfigError(f'{spec.name} must be a string, got {value!r}')
    if isinstance(value, bool) or isinstance(value, str):
        raise InvalidConfigError(f'{spec.name} must be a number, got {value!r}')
    if spec.type is int:
        if hasattr(value, '__index__'):
            return int(value)
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise InvalidConfigError(f'{spec.name} must be an integer, got {value!r}')
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidConfigError(f'{spec.name} must be a number, got {value!r}') from None


def range_problem(spec: Any, value: Any) -> str | None:
    """
    Return why ``value`` breaks ``spec``'s choices or range, or None when it fits.

    ``spec`` is a :class:`ConfigField` or anything with the same ``name``,
    ``type``, ``min``, ``max``, ``min_exclusive`` and ``choices`` (the ROS
    parameter table uses it too, so both say the same thing).  Types are not
    checked here.
    """
    if spec.choices is not None:
        if value in spec.choices:
            return None
        return f'{spec.name} = {value!r} is not one of {", ".join(spec.choices)}'
    if spec.type not in (int, float) or isinstance(value, bool):
        return None
    number = float(value)
    if not math.isfinite(number):
        return f'{spec.name} = {value} must be finite'
    if spec.min is not None:
        if spec.min_exclusive and number <= spec.min:
            return f'{spec.name} = {value} must be > {spec.min:g}'
        if number < spec.min:
            return f'{spec.name} = {value} must be >= {spec.min:g}'
    if spec.max is not None and number > spec.max:
        return f'{spec.name} = {value} must be <= {spec.max:g}'
    return None


def validation_problems(values: dict[str, Any]) -> list[str]:
    """
    Return every range and cross-field problem of a ``{name: value}`` dict.

    Missing names take their defaults, so a partial dict can be checked.  An
    empty list means the values are valid.  The ROS layer calls this for
    ``ros2 param set`` and start-up parameters.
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

PRESETS: dict[str, dict[str, Any]] = {
    'default': {},
    'paper': dict(_PAPER),
    'aaco': dict(_PAPER),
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
