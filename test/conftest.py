"""
Shared pytest set-up.

Tests marked ``ros`` need rclpy and the message packages; where rclpy is not
installed they are skipped with the reason, not failed.  ROS tests start their
nodes on a ROS_DOMAIN_ID of their own with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (see ``ros_helpers.py``).
"""

from __future__ import annotations

import importlib.util

import pytest

HAVE_RCLPY = importlib.util.find_spec('rclpy') is not None


def pytest_collection_modifyitems(config, items):
    if HAVE_RCLPY:
        return
    skip = pytest.mark.skip(reason='rclpy is not installed (make test installs the ROS 2 '
                            'Jazzy wheels into .venv)')
    for item in items:
        if 'ros' in item.keywords:
            item.add_marker(skip)
