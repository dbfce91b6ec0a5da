"""
The node's life as a program: signals, the run, the spin loop, the drain on the way out.

rclpy's own signal handlers would shut the context down at once, before the
waiting callers get their answers; :func:`stop_on_signals` catches SIGINT and
SIGTERM into an event instead, :func:`spin_until` spins until it is set, and
:func:`drain` answers every request while the executor still sends answers.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from typing import Iterator

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import Executor
from rclpy.executors import ExternalShutdownException
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from aaco_planner.ros.interface import ANSWER_WAIT_S
from aaco_planner.ros.interface import MAX_ANSWER_WAIT_S
from aaco_planner.ros.interface import ParameterError
from aaco_planner.ros.interface import STOP_WAIT_S
from aaco_planner.server.scheduler import Scheduler

__all__ = ['close', 'drain', 'run_node', 'spin_until', 'startup_message', 'stop_on_signals']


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
    # The answers leave paced (more callers, wider spacing): wait for all of them, so no
    # paced answer is still on its way when the executor goes.
    paced_s = scheduler.open_calls() * scheduler.reply_spacing_now_s()
    _spin_for(executor, min(ANSWER_WAIT_S + paced_s, MAX_ANSWER_WAIT_S), scheduler.open_calls)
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


def run_node(stop: threading.Event, args: list[str] | None = None) -> int:
    """
    Run the node until ``stop`` is set (SIGINT or SIGTERM); return the exit code.

    0 after a clean shutdown (a second signal during it changes nothing), 1
    when the start-up parameters are invalid.  The node handles the signals
    itself (rclpy's handlers would shut the context down at once, before the
    waiting callers get their answers): every queued and running request is
    answered with an empty plan (code ``cancelled``), then the node exits,
    within about a second.  The caller installs the handlers that set
    ``stop`` (:func:`aaco_planner.ros.planner_node.main`).
    """
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: B902 - e.g. a missing --params-file
        sys.stderr.write(f'aaco_planner: cannot initialise ROS: {exc}\n')
        return 1
    from aaco_planner.ros.node import AacoPlannerNode  # the node imports this module
    node = executor = None
    try:
        node = AacoPlannerNode(announce=False)
        if stop.is_set():
            return 0  # SIGINT/SIGTERM arrived while the node was starting: not ready
        node.log_ready()
        executor = MultiThreadedExecutor(num_threads=node.executor_threads())
        executor.add_node(node)
        spin_until(executor, stop)
        if rclpy.ok():
            drain(node, node.scheduler, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's RCLError (a RuntimeError; rclpy has no public name for it) from a wait on
        # a context shut down under us is a clean stop; anything else is not.
        if rclpy.ok():
            raise
    except (ParameterError, InvalidParameterValueException,
            InvalidParameterTypeException) as exc:
        rclpy.logging.get_logger('aaco_planner').error(
            f'refusing to start, invalid parameter: {startup_message(exc)}')
        return 1
    finally:
        close(node, executor)
    return 0
