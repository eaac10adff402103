"""Silencing what Bullet's C code prints (its build time on stderr, URDF inertia warnings on stdout)."""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def c_output_silenced(descriptor: int = 1) -> Iterator[None]:
    """Send everything written to a file descriptor (1, C's stdout, or 2, its stderr) to
    /dev/null for a while.

    Bullet prints URDF warnings with ``printf`` and its build time on stderr when imported;
    flushing C's buffers before restoring the descriptor keeps them from surfacing later. The
    descriptor is process-wide: do not print from other threads meanwhile.
    """
    libc = _libc()
    (sys.stdout if descriptor == 1 else sys.stderr).flush()
    if libc is not None:
        libc.fflush(None)
    saved = os.dup(descriptor)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, descriptor)
        yield
    finally:
        if libc is not None:
            libc.fflush(None)
        os.dup2(saved, descriptor)
        os.close(saved)
        os.close(devnull)


def c_stdout_silenced() -> contextlib.AbstractContextManager[None]:
    return c_output_silenced(1)


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """The C library the process runs with, for ``fflush``; None where there is no handle."""
    try:
        return ctypes.CDLL(None)
    except (OSError, TypeError):  # pragma: no cover - not on Linux or macOS
        return None
