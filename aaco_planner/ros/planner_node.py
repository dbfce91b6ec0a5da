"""
The ``planner_node`` program: takes SIGINT and SIGTERM first, then starts the node.

The node itself is :class:`aaco_planner.ros.node.AacoPlannerNode` (its names
are importable from here too).  This module imports nothing heavy at its top:
the console script imports it before :func:`main` runs, and a signal must be
taken at any moment of the start-up (issue 20).  :func:`main` installs the
handlers, then imports rclpy, numba and the node and compiles or loads the
kernels on a thread while the main thread waits for either that or a
signal; a signal before the node is ready ends the program at once with exit
code 0 (a numba compile cannot be interrupted, the process can end).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any

# AacoPlannerNode and the node's other names come from aaco_planner.ros.node on first use.
__all__ = ['main']

#: How often the waiting main thread looks at the stop flag during the start-up [s].
_LOOK_S = 0.02


def _is_this_program() -> bool:
    return os.path.basename(sys.argv[0] if sys.argv else '') in ('planner_node',
                                                                 'planner_node.py')


def _take_signals(stop: threading.Event) -> None:
    def on_signal(signum, frame) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)


#: Set by SIGINT or SIGTERM from the moment this program imports this module.
_STOP = threading.Event()
if _is_this_program() and threading.current_thread() is threading.main_thread():
    # The console script (planner_node, ros2 run) imports this module first: take the
    # signals now, before main() is even called.
    _take_signals(_STOP)


def __getattr__(name: str) -> Any:
    """Import the node's names on first use (PEP 562): AacoPlannerNode, CODES, ..."""
    if name.startswith('__'):
        raise AttributeError(name)
    from aaco_planner.ros import node
    try:
        return getattr(node, name)
    except AttributeError:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}') from None


def _exit_now() -> None:
    """End the process at once with code 0 (a signal during the start-up)."""
    # The kernels' module may still be importing (its stop_helper not defined yet).
    stop_helper = getattr(sys.modules.get('aaco_planner.core.jit'), 'stop_helper', None)
    if stop_helper is not None:
        stop_helper()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def main(args: list[str] | None = None) -> int:
    """
    Run the node until SIGINT or SIGTERM; return the exit code.

    0 after a clean shutdown, and at once (within about 0.1 s) for a signal
    during the start-up, the kernels' compile included (nothing is logged
    as ready then); 1 when the start-up parameters are invalid.  See
    :func:`aaco_planner.ros.run.run_node` for the shutdown of a running node.
    """
    stop = _STOP
    if threading.current_thread() is threading.main_thread():
        _take_signals(stop)
    loaded = threading.Event()
    outcome: dict[str, Any] = {}

    def load() -> None:
        try:
            from aaco_planner.ros import node
            node.prepare()
            outcome['node'] = node
        except BaseException as exc:  # noqa: B902 - handed to the main thread
            outcome['error'] = exc
        finally:
            loaded.set()

    threading.Thread(target=load, name='aaco-start', daemon=True).start()
    while not loaded.wait(_LOOK_S):
        if stop.is_set():
            _exit_now()
    if stop.is_set():
        _exit_now()
    if 'error' in outcome:
        raise outcome['error']
    from aaco_planner.ros.run import run_node
    return run_node(stop, args)


if __name__ == '__main__':
    sys.exit(main())
