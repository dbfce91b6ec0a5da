"""
How the node takes its parameters and checks each set against its rules (README "Parameter sets").

A non-atomic set (``SetParameters``: ``ros2 param set``, ``ros2 param
load``) takes each value on its own, but the cross-field rules are checked
against what the whole set leaves.  :class:`WholeSetRequests` makes the whole
request visible to the node's on-set validator; :func:`set_problems` is that
validator's check.
"""

from __future__ import annotations

import threading
from typing import Any, Callable, Mapping

from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.node import Node
from rclpy.parameter import Parameter

from aaco_planner.core.errors import InvalidConfigError
from aaco_planner.ros.interface import ParameterError
from aaco_planner.ros.parameters import declarations
from aaco_planner.core.parameters import PARAMETER_BY_NAME
from aaco_planner.core.parameters import PARAMETERS
from aaco_planner.core.settings import PlannerSettings
from aaco_planner.core.settings import settings_from_values
from aaco_planner.core.settings import validation_problems
from aaco_planner.core.settings import validation_problems_for_set
from aaco_planner.core.parameters import value_problem

__all__ = ['ParameterPart', 'WholeSetRequests', 'change_message', 'set_problems']


class WholeSetRequests:
    """The values of the ``SetParameters`` request each thread is serving (None outside one)."""

    def __init__(self) -> None:
        self._local = threading.local()

    def values(self) -> dict[str, Any] | None:
        """Return every value of the request this thread serves, or None."""
        return getattr(self._local, 'values', None)

    def watch(self, node: Node, after_set: Callable[[], None]) -> None:
        """
        Record the whole request of each ``SetParameters`` call of ``node``.

        ``after_set()`` runs once the whole request is applied.
        """
        # rclpy (7.x, parameter_service.py) serves SetParameters by calling
        # set_parameters_atomically once per parameter, and its pre-set, on-set and post-set
        # callbacks see only that one parameter: no public hook sees the whole request, so
        # its service callback is wrapped here (the only place the node touches rclpy's
        # services).
        for service in node.services:
            if service.srv_name.endswith('/set_parameters'):
                original = service.callback

                def callback(request, response, original=original):
                    self._local.values = {p.name: Parameter.from_parameter_msg(p).value
                                          for p in request.parameters}
                    try:
                        return original(request, response)
                    finally:
                        self._local.values = None
                        after_set()
                service.callback = callback


def set_problems(offered: Mapping[str, Any], current: Mapping[str, Any] | None,
                 whole_set: Mapping[str, Any] | None) -> list[str]:
    """
    Return the problems of setting ``offered`` (empty when fine).

    Parameters
    ----------
    offered : mapping
        The values of the node's table this call sets.
    current : mapping or None
        The values in force; None while the node declares its parameters
        (one value at a time: each is checked alone, the cross-field rules
        run once every value is declared).
    whole_set : mapping or None
        Every value of the non-atomic request ``offered`` belongs to.

    """
    if current is None:
        return [problem for name, value in offered.items()
                if (problem := value_problem(name, value)) is not None]
    return validation_problems_for_set(current, offered, whole_set)


def change_message(parameters: list, old_values: Mapping[str, Any]) -> str | None:
    """Return the log line of the values that changed (None if none did)."""
    changed = [p for p in parameters
               if p.name in PARAMETER_BY_NAME and old_values[p.name] != p.value]
    if not changed:
        return None
    changes = ', '.join(f'{p.name} = {p.value!r}' for p in changed)
    applies = ('max_planning_time applies to running plans too, the others to the next plan'
               if any(p.name == 'max_planning_time' for p in changed)
               else 'they apply to the next plan')
    return f'parameters set: {changes}; {applies}'


class ParameterPart:
    """
    The node's parameter handling (a base of the node class).

    It declares the table, validates every set (rclpy's on-set callback),
    logs each refusal and change once, and keeps ``_settings``, the immutable
    snapshot each plan takes.  After a set that changed the settings it calls
    the node's ``_rebuild_if_needed(old_settings)``; it reads ``_quiet``.
    """

    def _declare_parameters(self) -> PlannerSettings:
        # Non-atomic sets offer their values one by one; the cross-field rules look at what
        # the whole set leaves.
        self._whole_sets = WholeSetRequests()
        self._settings_pending = False
        self._declaring = True
        # The validator goes in before the declarations, so bad start-up values are refused.
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._parameters_changed)
        self.declare_parameters('', declarations())
        self._declaring = False
        values = self._parameter_values()
        problems = validation_problems(values)
        if problems:
            raise ParameterError('; '.join(problems))
        self._whole_sets.watch(self, self._settings_after_set)
        return settings_from_values(values)

    def _parameter_values(self) -> dict[str, Any]:
        return {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}

    def _validate_parameters(self, parameters: list) -> SetParametersResult:
        # Parameters outside the table (e.g. use_sim_time) are rclpy's business.
        offered = {p.name: p.value for p in parameters if p.name in PARAMETER_BY_NAME}
        problems = offered and set_problems(
            offered, None if self._declaring else self._parameter_values(),
            self._whole_sets.values())
        if problems:
            # Logged once, with rclpy's own refusals, by set_parameters_atomically.
            return SetParametersResult(successful=False, reason='; '.join(problems))
        return SetParametersResult(successful=True)

    def set_parameters_atomically(self, parameter_list: list) -> SetParametersResult:
        """Set parameters as rclpy does, and log every refusal once (rclpy's own included)."""
        try:
            result = super().set_parameters_atomically(parameter_list)
        except ParameterNotDeclaredException as exc:
            self._log_refusal(parameter_list, f'undeclared parameter: {exc}')
            raise
        if not result.successful:
            self._log_refusal(parameter_list, result.reason)
        return result

    def _log_refusal(self, parameter_list: list, reason: str) -> None:
        if self._declaring or self._quiet.is_set():
            return
        offered = ', '.join(f'{p.name} = {p.value!r}' for p in parameter_list)
        self.get_logger().warning(f'refused parameter change {offered}: {reason}')

    def _parameters_changed(self, parameters: list) -> None:
        if self._declaring or not any(p.name in PARAMETER_BY_NAME for p in parameters):
            return
        old = self._settings
        message = change_message(parameters, old.values)
        if message:
            self.get_logger().info(message)
        try:
            self._settings = settings_from_values(self._parameter_values())
        except InvalidConfigError:
            # The middle of a non-atomic set (its members arrive one by one): the set was
            # validated as a whole, so the snapshot is taken once its last member is in.
            self._settings_pending = True
            return
        self._settings_pending = False
        self._rebuild_if_needed(old)

    def _settings_after_set(self) -> None:
        if not self._settings_pending:
            return
        old = self._settings
        try:
            self._settings = settings_from_values(self._parameter_values())
        except InvalidConfigError as exc:  # pragma: no cover - the set validation prevents it
            self.get_logger().error(f'the parameters break a rule after a set: {exc}; plans '
                                    'keep the previous settings')
            return
        self._settings_pending = False
        self._rebuild_if_needed(old)
