"""Silencing what Bullet's C code prints to stdout (its build time, URDF inertia warnings)."""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Send everything written to file descriptor 1 (C's stdout) to /dev/null for a while.

    Bullet prints URDF warnings with ``printf``; flushing C's buffer before restoring the
    descriptor keeps them from surfacing later. The descriptor is process-wide: do not print
    from other threads meanwhile.
    """
    libc = _libc()
    sys.stdout.flush()
    if libc is not None:
        libc.fflush(None)
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        if libc is not None:
            libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """The C library the process runs with, for ``fflush``; None where there is no handle."""
    try:
        return ctypes.CDLL(None)
    except (OSError, TypeError):  # pragma: no cover - not on Linux or macOS
        return None
