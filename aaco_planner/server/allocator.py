"""
Allocator tuning for a long-running planner process (glibc only; a no-op elsewhere).

A plan allocates map-sized arrays and frees them at its end.  glibc keeps
such memory in the heap unless told otherwise, so a planner that served one
large map would keep its peak for good.  :func:`tune` (called once by a
program's ``main()``, never at import) fixes the mmap threshold, and
:func:`release_memory` gives the freed heap back after each plan.
"""

from __future__ import annotations

import ctypes

__all__ = ['release_memory', 'tune']

#: glibc's M_MMAP_THRESHOLD: allocations above it are mapped, and unmapped when freed.
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 256 * 1024

_libc = None


def tune() -> bool:
    """
    Fix glibc's mmap threshold so that large plan arrays go back to the system when freed.

    Returns
    -------
    bool
        True if glibc was found and tuned, False otherwise (nothing changes).

    """
    global _libc
    try:
        libc = ctypes.CDLL('libc.so.6')
        libc.malloc_trim.argtypes = [ctypes.c_size_t]
        libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
        # A fixed threshold: glibc otherwise raises it to the size of each large block freed
        # (up to 32 MB), so a plan's map-sized arrays come from the heap and stay there.
        libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)
    except (OSError, AttributeError):  # not glibc: nothing to tune or trim
        return False
    _libc = libc
    return True


def release_memory() -> None:
    """Give the freed heap of a plan back to the system (after :func:`tune`; else nothing)."""
    if _libc is not None:
        _libc.malloc_trim(0)
