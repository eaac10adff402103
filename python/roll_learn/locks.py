"""One process at a time for a file that is read, changed and written again.

Several processes may write one folder at once (two `roll observe` into one `--out`, a learner
beside an observer): a file each reads, changes and writes back (`runs.json`, an experience file
rewritten whole, a models folder's history) would keep only the last writer's change. Every such
writer holds `locked(path)` from its read to its write; the lock is `fcntl.flock` on a lock file
beside the file (`.NAME.lock`, left in place: removing it would let a third process lock a new
file while a second holds the old one), released when the process ends however it ends.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def lock_file(path: str | os.PathLike[str]) -> Path:
    """The lock file beside `path`."""
    path = Path(path)
    return path.with_name(f".{path.name}.lock")


@contextmanager
def locked(path: str | os.PathLike[str]) -> Iterator[None]:
    """Holds the lock of `path` (waiting for another process that holds it) while the block runs.

    Not reentrant: the same process locking `path` again inside the block would wait forever
    (flock locks belong to an open file, and each call opens the lock file anew)."""
    handle = os.open(lock_file(path), os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)  # closing releases the lock

