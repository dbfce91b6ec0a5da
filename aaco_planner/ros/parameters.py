"""
The node's parameter descriptors, built from the one parameter table.

The table, its checks and the docs are rclpy-free, in
:mod:`aaco_planner.core.parameters`; the settings snapshot a plan runs with
is :mod:`aaco_planner.core.settings`.  This module turns the rows into what
``Node.declare_parameters`` takes: :func:`declarations` gives
``(name, default, ParameterDescriptor)`` per row, with
``FloatingPointRange``/``IntegerRange`` (``step`` 0) and the choices, strict
bounds and mutability in ``additional_constraints``.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import ParameterType

from aaco_planner.core.parameters import constraints_text
from aaco_planner.core.parameters import PARAMETERS
from aaco_planner.core.parameters import ParameterSpec

__all__ = ['declarations', 'descriptor']

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """
    Return a fresh ``ParameterDescriptor`` for ``spec``.

    Ranges are inclusive ``FloatingPointRange``/``IntegerRange`` with ``step``
    0; a strict lower bound is stated in ``additional_constraints`` and
    enforced by :func:`aaco_planner.core.parameters.value_problem`.
    """
    desc = ParameterDescriptor(name=spec.name, type=_TYPES[spec.type],
                               description=spec.description,
                               additional_constraints=constraints_text(spec),
                               read_only=spec.read_only)
    if spec.type is float and spec.min is not None and spec.max is not None:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min), to_value=float(spec.max), step=0.0)]
    elif spec.type is int and spec.min is not None and spec.max is not None:
        desc.integer_range = [IntegerRange(
            from_value=int(spec.min), to_value=int(spec.max), step=0)]
    return desc


def declarations() -> list[tuple[str, Any, ParameterDescriptor]]:
    """Return ``[(name, default, ParameterDescriptor), ...]`` for ``declare_parameters``."""
    return [(spec.name, spec.default, descriptor(spec)) for spec in PARAMETERS]
