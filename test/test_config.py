"""Tests of aaco_planner.core.config: the field table, validation, presets."""

from __future__ import annotations

import dataclasses

import pytest

from aaco_planner.core.config import (ALGORITHMS, CONFIG_FIELDS, HEURISTICS, PlannerConfig,
                                      PRESETS, SMOOTHING_MODES, validation_problems)
from aaco_planner.core.errors import InvalidConfigError, PlanningError

NUMERIC = [f for f in CONFIG_FIELDS if f.type in (int, float)]


def test_table_and_dataclass_agree():
    names = [f.name for f in dataclasses.fields(PlannerConfig)]
    assert names == [f.name for f in CONFIG_FIELDS]
    default = PlannerConfig()
    for spec in CONFIG_FIELDS:
        assert getattr(default, spec.name) == spec.default, spec.name
        assert type(getattr(default, spec.name)) is spec.type, spec.name
        assert spec.description
        if spec.choices is not None:
            assert spec.default in spec.choices
        if spec.min is not None and spec.type in (int, float):
            assert spec.default >= spec.min
        if spec.max is not None and spec.type in (int, float):
            assert spec.default <= spec.max
    assert validation_problems({}) == []


def test_choice_tables():
    by_name = {f.name: f for f in CONFIG_FIELDS}
    assert by_name['algorithm'].choices == ALGORITHMS == ('aaco', 'aco', 'astar')
    assert set(by_name['heuristic'].choices) == set(HEURISTICS) == {
        'goal', 'bidirectional', 'bidirectional_enhanced', 'detour'}
    assert set(by_name['smoothing'].choices) == set(SMOOTHING_MODES) == {
        'exact', 'sampled', 'none'}


def test_paper_parameters_by_default_and_the_paper_preset():
    cfg = PlannerConfig()
    # The paper's colony parameters, 20 ants (measured as short, and faster).
    assert (cfg.alpha, cfg.beta, cfg.rho, cfg.q, cfg.ant_count, cfg.max_iterations) == \
        (1.0, 7.0, 0.9, 1.0, 20, 100)
    assert (cfg.astar_connectivity, cfg.shortcut) == (16, 'optimal')
    assert (cfg.tau_base, cfg.tau_astar, cfg.elite_weight, cfg.pruning_k) == (2.0, 15.0, 2.0, 5)
    assert cfg.algorithm == 'aaco' and cfg.smoothing == 'exact' and cfg.astar_init
    # The default heuristic is ours (the paper's dies on large maps); the paper
    # preset has the paper's rules.
    assert cfg.heuristic == 'detour'
    paper = PlannerConfig.preset('paper')
    assert (paper.heuristic, paper.astar_connectivity, paper.shortcut, paper.deposit_length,
            paper.ant_count) == ('bidirectional_enhanced', 8, 'greedy', 'raw', 50)
    assert PlannerConfig.preset('default') == cfg


def test_preset_names_have_one_meaning():
    # 'aaco' is an algorithm (the default preset runs it), not a preset.
    assert set(PRESETS) == {'default', 'paper', 'traditional'}
    with pytest.raises(InvalidConfigError, match="unknown preset 'aaco'"):
        PlannerConfig.preset('aaco')
    assert PlannerConfig.preset('default').algorithm == 'aaco'
    assert PlannerConfig.preset('paper').algorithm == 'aaco'
    assert PlannerConfig.preset('traditional').algorithm == 'aco'


@pytest.mark.parametrize('name', sorted(set(PRESETS) - {'default'}))
def test_presets_keep_paper_parameters(name):
    cfg = PlannerConfig.preset(name)
    assert (cfg.alpha, cfg.beta, cfg.rho, cfg.q, cfg.ant_count, cfg.max_iterations) == \
        (1.0, 7.0, 0.9, 1.0, 50, 100)


def test_traditional_preset_switches_everything_off():
    cfg = PlannerConfig.preset('traditional')
    assert cfg.algorithm == 'aco'
    assert cfg.astar_init is False
    assert cfg.heuristic == 'goal'
    assert cfg.elite_weight == 0.0
    assert cfg.pruning_k == 8
    assert cfg.stagnation_limit == 0
    assert cfg.smoothing == 'none'


def test_preset_overrides_and_unknown_preset():
    cfg = PlannerConfig.preset('traditional', ant_count=7, seed=3)
    assert (cfg.ant_count, cfg.seed, cfg.pruning_k) == (7, 3, 8)
    with pytest.raises(InvalidConfigError, match='unknown preset'):
        PlannerConfig.preset('fastest')


def test_frozen_and_replace():
    cfg = PlannerConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.beta = 3.0
    other = cfg.replace(beta=3.0)
    assert other.beta == 3.0 and cfg.beta == 7.0
    with pytest.raises(InvalidConfigError, match='unknown configuration field'):
        cfg.replace(betta=3.0)
    with pytest.raises(InvalidConfigError, match='beta'):
        cfg.replace(beta=-1.0)


def test_as_dict_round_trip():
    cfg = PlannerConfig(beta=5.0, seed=4, smoothing='sampled')
    assert PlannerConfig(**cfg.as_dict()) == cfg
    assert set(cfg.as_dict()) == {f.name for f in CONFIG_FIELDS}


@pytest.mark.parametrize('spec', NUMERIC, ids=lambda s: s.name)
def test_range_boundaries(spec):
    """The table's bounds are the ones enforced, inclusive unless ``min_exclusive``."""
    step = 1 if spec.type is int else 1e-6 * max(1.0, abs(spec.max or 1.0))
    base = {}
    if spec.name == 'stagnation_limit':
        base['max_iterations'] = 10000
    if spec.name == 'max_iterations':
        base['stagnation_limit'] = 0
    if spec.name in ('tau_base', 'tau_astar'):
        base['astar_init'] = False
    if spec.name in ('w_start', 'w_goal', 'heuristic_epsilon'):
        base['heuristic'] = 'goal'
    if spec.min is not None:
        low = spec.type(spec.min)
        if spec.min_exclusive:
            with pytest.raises(InvalidConfigError, match=spec.name):
                PlannerConfig(**base, **{spec.name: low})
            PlannerConfig(**base, **{spec.name: spec.type(spec.min + step)})
        else:
            assert getattr(PlannerConfig(**base, **{spec.name: low}), spec.name) == low
            with pytest.raises(InvalidConfigError, match=spec.name):
                PlannerConfig(**base, **{spec.name: spec.type(spec.min - step)})
        assert validation_problems({**base, spec.name: spec.min - step})
    if spec.max is not None:
        high = spec.type(spec.max)
        assert getattr(PlannerConfig(**base, **{spec.name: high}), spec.name) == high
        with pytest.raises(InvalidConfigError, match=spec.name):
            PlannerConfig(**base, **{spec.name: spec.type(spec.max + step)})


@pytest.mark.parametrize('spec', [f for f in NUMERIC if f.type is float], ids=lambda s: s.name)
@pytest.mark.parametrize('value', [float('nan'), float('inf'), -float('inf')])
def test_non_finite_floats_refused(spec, value):
    with pytest.raises(InvalidConfigError, match=spec.name):
        PlannerConfig(**{spec.name: value})


@pytest.mark.parametrize('name, value', [('algorithm', 'dijkstra'), ('heuristic', 'manhattan'),
                                         ('smoothing', 'bezier'), ('algorithm', 'AACO')])
def test_bad_choices(name, value):
    with pytest.raises(InvalidConfigError, match=name) as info:
        PlannerConfig(**{name: value})
    assert value in str(info.value)
    assert isinstance(info.value, PlanningError) and info.value.code == 'invalid_config'


@pytest.mark.parametrize('name, value', [('ant_count', 2.5), ('ant_count', '5'),
                                         ('ant_count', True), ('beta', '7'), ('beta', None),
                                         ('astar_init', 1), ('astar_init', 'true'),
                                         ('algorithm', 1), ('seed', 1.5)])
def test_wrong_types_refused(name, value):
    with pytest.raises(InvalidConfigError, match=name):
        PlannerConfig(**{name: value})


def test_lossless_coercion():
    cfg = PlannerConfig(ant_count=5.0, beta=3, seed=7.0)
    assert cfg.ant_count == 5 and type(cfg.ant_count) is int
    assert cfg.beta == 3.0 and type(cfg.beta) is float
    assert cfg.seed == 7 and type(cfg.seed) is int
    import numpy as np
    cfg = PlannerConfig(ant_count=np.int64(6), beta=np.float32(2.5))
    assert (cfg.ant_count, cfg.beta) == (6, 2.5)
    assert type(cfg.ant_count) is int and type(cfg.beta) is float


def test_defaults_are_the_tables_but_for_the_time_budget():
    from aaco_planner.core.parameters import CONFIG_DEFAULT_CHANGES, PARAMETERS
    config = PlannerConfig()
    for spec in PARAMETERS:
        if spec.core_field is None:
            continue
        expected = CONFIG_DEFAULT_CHANGES.get(spec.core_field, spec.default)
        assert getattr(config, spec.core_field) == expected, spec.name
    # No time budget by default: a seeded plan does not depend on the machine's speed.
    assert config.max_planning_time_s == 0.0


def test_cross_field_tau():
    with pytest.raises(InvalidConfigError, match='tau_astar'):
        PlannerConfig(tau_base=20.0, tau_astar=15.0)
    assert PlannerConfig(tau_base=20.0, tau_astar=15.0, astar_init=False).tau_base == 20.0
    assert PlannerConfig(tau_base=15.0, tau_astar=15.0).tau_astar == 15.0


def test_cross_field_enhanced_heuristic():
    enhanced = 'bidirectional_enhanced'
    with pytest.raises(InvalidConfigError, match='w_start'):
        PlannerConfig(w_start=0.0, w_goal=0.0, heuristic=enhanced)
    with pytest.raises(InvalidConfigError, match='heuristic_epsilon'):
        PlannerConfig(w_start=0.0, heuristic_epsilon=0.0, heuristic=enhanced)
    assert PlannerConfig(w_start=0.0, w_goal=0.0, heuristic='goal').w_goal == 0.0
    assert PlannerConfig(w_start=0.5, heuristic_epsilon=0.0).heuristic_epsilon == 0.0


def test_astar_connectivity_is_8_or_16():
    assert PlannerConfig(astar_connectivity=16).astar_connectivity == 16
    for bad in (9, 12, 15):
        with pytest.raises(InvalidConfigError, match='astar_connectivity = .* must be 8 or 16'):
            PlannerConfig(astar_connectivity=bad)
    assert validation_problems({'astar_connectivity': 12}) == [
        'astar_connectivity = 12 must be 8 or 16']


def test_cross_field_stagnation():
    with pytest.raises(InvalidConfigError, match='stagnation_limit'):
        PlannerConfig(max_iterations=5, stagnation_limit=6)
    assert PlannerConfig(max_iterations=5, stagnation_limit=5).stagnation_limit == 5
    assert PlannerConfig(max_iterations=5, stagnation_limit=0).stagnation_limit == 0


def test_validation_problems_lists_every_problem():
    problems = validation_problems({'beta': -1.0, 'rho': 2.0, 'algorithm': 'x',
                                    'max_iterations': 3, 'stagnation_limit': 4})
    text = ' | '.join(problems)
    assert len(problems) == 4
    for name in ('beta', 'rho', 'algorithm', 'stagnation_limit'):
        assert name in text
    with pytest.raises(InvalidConfigError) as info:
        PlannerConfig(beta=-1.0, rho=2.0)
    assert 'beta' in str(info.value) and 'rho' in str(info.value)
