"""
``config/aaco_planner.rviz`` shows what the node publishes (issue 13, item 8).

The displays must listen on the node's default topics with QoS that matches
(transient local for the maps and the plan, or RViz shows nothing until the
next message), and the two tools must publish where the node listens.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from aaco_planner.core.parameters import PARAMETER_BY_NAME

yaml = pytest.importorskip('yaml')

RVIZ = Path(__file__).resolve().parents[1] / 'config' / 'aaco_planner.rviz'


def _config() -> dict:
    return yaml.safe_load(RVIZ.read_text(encoding='utf-8'))


def _default(name: str) -> str:
    return '/' + PARAMETER_BY_NAME[name].default


def test_displays_listen_on_the_node_topics_with_matching_qos():
    manager = _config()['Visualization Manager']
    displays = {d['Name']: d for d in manager['Displays']}
    expected = {
        'Map': ('rviz_default_plugins/Map', _default('map_topic')),
        'Inflated map': ('rviz_default_plugins/Map', _default('inflated_map_topic')),
        'Pheromone': ('rviz_default_plugins/Map', _default('pheromone_topic')),
        'Plan': ('rviz_default_plugins/Path', _default('plan_topic')),
        'Tour order': ('rviz_default_plugins/PoseArray', _default('tour_order_topic')),
    }
    assert set(expected) <= set(displays)
    for name, (cls, topic) in expected.items():
        display = displays[name]
        assert display['Class'] == cls, name
        assert display['Topic']['Value'] == topic, name
        assert display['Topic']['Durability Policy'] == 'Transient Local', name
        assert display['Topic']['Reliability Policy'] == 'Reliable', name
    assert manager['Global Options']['Fixed Frame'] == 'map'  # the frame of map and plan


def test_tools_publish_where_the_node_listens():
    tools = {t['Class']: t for t in _config()['Visualization Manager']['Tools']}
    assert tools['rviz_default_plugins/SetInitialPose']['Topic']['Value'] == \
        _default('initial_pose_topic')
    assert tools['rviz_default_plugins/SetGoal']['Topic']['Value'] == _default('goal_topic')
