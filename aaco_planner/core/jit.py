"""
Compiled kernels: one decorator for all of them, a cache a user can write, warm-up.

Every kernel of the core is a numba ``njit`` function made with :func:`kernel`:
``nogil=True`` (two plans run truly in parallel on two threads) and cached on
disk, so a process pays the compile (10-18 s on two cores) once per machine
and afterwards only loads the machine code (about half a second).

The cache lives in ``NUMBA_CACHE_DIR`` when that is set, else in
``$XDG_CACHE_HOME/aaco_planner/numba`` (``~/.cache/...``).  When no writable
folder can be had, kernels are compiled without a cache and a warning says
so: an unwritable cache never breaks an import.

Compilation is lazy; :func:`warm_up` compiles (or loads) every registered
kernel by running it on a tiny input, so that the node and the CLI pay it at
start-up and never inside a plan request.  On a cold cache with two or more
cores, a helper process compiles the smoothing's kernels into the cache while
this one compiles the rest, then this one loads them: compiling is
single-threaded, and the smoothing is about a third of it.
``AACO_WARM_UP_HELPER=0`` turns the helper off.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Callable
import warnings

__all__ = ['CACHE_DIR', 'kernel', 'register_warm_up', 'warm_up', 'is_warm', 'stop_helper']


def _writable_cache_dir() -> str | None:
    """Return a cache folder this user can write, creating it; None when there is none."""
    explicit = os.environ.get('NUMBA_CACHE_DIR')
    if explicit:
        candidate = explicit
    else:
        base = os.environ.get('XDG_CACHE_HOME') or os.path.join(
            os.path.expanduser('~'), '.cache')
        candidate = os.path.join(base, 'aaco_planner', 'numba')
    try:
        os.makedirs(candidate, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=candidate, prefix='.write-test-'):
            pass
    except OSError as exc:
        warnings.warn(f'aaco_planner: kernel cache folder {candidate!r} is not writable '
                      f'({exc}); kernels are compiled at every start (about 10 s)',
                      RuntimeWarning, stacklevel=2)
        return None
    return candidate


#: The folder of the on-disk kernel cache, or None when kernels are not cached.
CACHE_DIR = _writable_cache_dir()
if CACHE_DIR is not None:
    os.environ['NUMBA_CACHE_DIR'] = CACHE_DIR

import numba  # noqa: E402 - must see NUMBA_CACHE_DIR first
from numba.core import config as _numba_config  # noqa: E402

if CACHE_DIR is not None:
    # numba reads the variable at its import, which may have happened before ours.
    _numba_config.CACHE_DIR = CACHE_DIR

_WARM_UPS: list[Callable[[], object]] = []
_warm_lock = threading.Lock()
_warm = False
#: Whether the warm-up of this process had a helper compile part of it.
_helper_used = False
#: The helper process while it compiles (see :func:`stop_helper`).
_running_helper: subprocess.Popen | None = None


def kernel(function=None, **options):
    """
    Compile ``function`` with numba: ``nopython``, ``nogil`` and cached when possible.

    Use as ``@kernel`` or ``@kernel(fastmath=False, ...)``; extra options go to
    ``numba.njit``.
    """
    def decorate(fn):
        settings = {'nogil': True, 'cache': CACHE_DIR is not None, 'error_model': 'numpy'}
        settings.update(options)
        try:
            return numba.njit(**settings)(fn)
        except RuntimeError as exc:  # e.g. "cannot cache function ...: no locator available"
            if not settings.get('cache'):
                raise
            warnings.warn(f'aaco_planner: kernel {fn.__name__} is not cached ({exc})',
                          RuntimeWarning, stacklevel=2)
            settings['cache'] = False
            return numba.njit(**settings)(fn)
    return decorate(function) if function is not None else decorate


def register_warm_up(function: Callable[[], object]) -> Callable[[], object]:
    """Register a no-argument callable that runs some kernels on a tiny input."""
    _WARM_UPS.append(function)
    return function


#: Warm-ups (``module:function``) a helper process runs on a cold cache.
_HELPER_WARM_UPS = ('aaco_planner.core.smoothing:_warm_up', 'aaco_planner.core.objective:_warm_up')
#: A first warm-up slower than this was compiling, not loading: the cache is cold [s].
_COLD_FIRST_S = 0.4
#: How long the helper may take before this process compiles its share itself [s].
_HELPER_TIMEOUT_S = 120.0
_HELPER_SCRIPT = '''
import importlib, sys
sys.path.insert(0, sys.argv[1])
from aaco_planner.core import jit  # noqa: F401 - the cache folder first
for target in sys.argv[2:]:
    module, name = target.split(':')
    getattr(importlib.import_module(module), name)()
'''


def _name(function: Callable[[], object]) -> str:
    return f'{function.__module__}:{function.__name__}'


def _usable_cores() -> int:
    affinity = getattr(os, 'sched_getaffinity', None)
    return len(affinity(0)) if affinity is not None else (os.cpu_count() or 1)


def _start_helper(names: list[str]) -> subprocess.Popen | None:
    """Start a process that compiles the warm-ups ``names`` into the cache (None: not now)."""
    if (not names or CACHE_DIR is None or os.environ.get('AACO_WARM_UP_HELPER') == '0'
            or _usable_cores() < 2):
        return None
    package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
        __file__))))
    try:
        return subprocess.Popen(
            [sys.executable, '-c', _HELPER_SCRIPT, package_parent, *names],
            env={**os.environ, 'NUMBA_CACHE_DIR': CACHE_DIR, 'AACO_WARM_UP_HELPER': '0'},
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None


def warm_up() -> float:
    """
    Compile or load every registered kernel; return the seconds it took.

    Safe to call from several threads and more than once (later calls return
    at once).  Importing the core's planner registers every kernel it uses.
    """
    global _warm, _helper_used, _running_helper
    started = time.perf_counter()
    with _warm_lock:
        if not _warm:
            functions = list(_WARM_UPS)
            helper = None
            deferred: list[Callable[[], object]] = []
            for index, function in enumerate(functions):
                if helper is not None and _name(function) in _HELPER_WARM_UPS:
                    deferred.append(function)
                    continue
                begun = time.perf_counter()
                function()
                if index == 0 and time.perf_counter() - begun > _COLD_FIRST_S:
                    helper = _start_helper([_name(f) for f in functions[1:]
                                            if _name(f) in _HELPER_WARM_UPS])
                    _running_helper = helper
            if helper is not None:
                _helper_used = True
                try:
                    code = helper.wait(timeout=_HELPER_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    helper.kill()
                    helper.wait()
                    code = f'none: stopped after {_HELPER_TIMEOUT_S:g} s'
                _running_helper = None
                if code != 0:
                    warnings.warn(f'aaco_planner: the warm-up helper process failed (exit '
                                  f'code {code}); its kernels are compiled in this process',
                                  RuntimeWarning, stacklevel=2)
            # Loaded from the cache the helper filled; compiled here if it failed.
            for function in deferred:
                function()
            _warm = True
    return time.perf_counter() - started


def stop_helper() -> None:
    """Kill the warm-up's helper process if it runs (the program is ending mid-warm-up)."""
    helper = _running_helper
    if helper is not None and helper.poll() is None:
        try:
            helper.kill()
        except OSError:
            pass


def is_warm() -> bool:
    """Tell whether :func:`warm_up` has run to the end in this process."""
    return _warm
