"""
The node's life as a program: signals, the spin loop, the drain on the way out.

rclpy's own signal handlers would shut the context down at once, before the
waiting callers get their answers; :func:`stop_on_signals` catches SIGINT and
SIGTERM into an event instead, :func:`spin_until` spins until it is set, and
:func:`drain` answers every request while the executor still sends answers.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from typing import Iterator

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import Executor
from rclpy.node import Node

from aaco_planner.ros.interface import ANSWER_WAIT_S
from aaco_planner.ros.interface import STOP_WAIT_S
from aaco_planner.server.scheduler import Scheduler

__all__ = ['close', 'drain', 'spin_until', 'startup_message', 'stop_on_signals']


@contextlib.contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """Set the yielded event on SIGINT or SIGTERM (a second signal changes nothing)."""
    stop = threading.Event()

    def on_signal(signum, frame) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def spin_until(executor: Executor, stop: threading.Event) -> None:
    """Spin ``executor`` until ``stop`` is set or the context shuts down."""
    while not stop.is_set() and rclpy.ok():
        # A bounded wait: the Python signal handler runs between two waits.
        executor.spin_once(timeout_sec=0.1)


def _spin_for(executor: Executor, seconds: float, while_true=lambda: True) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and while_true():
        executor.spin_once(timeout_sec=0.01)


def drain(node: Node, scheduler: Scheduler, executor: Executor) -> None:
    """Answer every request on the way out while the executor still sends the answers."""
    state = scheduler.state()
    node.get_logger().info(f'shutting down: {state.queued} queued and {state.running} running '
                           'requests are answered with an empty plan (cancelled)')
    scheduler.cancel_all()
    # Keep spinning: answers leave from executor threads, and a call arriving now is
    # refused (cancelled) instead of waiting for a node that is gone.
    _spin_for(executor, STOP_WAIT_S, scheduler.running)
    scheduler.finish_running(0.0)
    _spin_for(executor, ANSWER_WAIT_S, scheduler.open_calls)
    # Give the last replies a moment on the wire (reliable, but sent asynchronously).
    _spin_for(executor, 0.05)


def close(node, executor: Executor | None) -> None:
    """Answer what is left, silence and destroy the node, and shut ROS down."""
    if node is not None:
        node.cancel_all()  # nothing may keep a caller waiting now
        node.quiet()
    if executor is not None:
        executor.shutdown(timeout_sec=1.0)
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()


def startup_message(exc: Exception) -> str:
    """Return why the node refuses to start, with a hint for the common type mistake."""
    text = str(exc)
    if isinstance(exc, InvalidParameterTypeException) and "of type 'INTEGER'" in text \
            and "expecting type 'DOUBLE'" in text:
        text += ' (write a double with a decimal point, e.g. 5.0 instead of 5)'
    return text
