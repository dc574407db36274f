"""Drops numba's on-disk cache of this package when any of its sources changed.

numba keys a cached function on its own file only: an entry point in ``flat.py`` loaded from the
cache keeps the machine code of the ``kernels.py`` functions it was compiled with, even after
those change. So a stamp (hash of every source here) sits beside the cache; a mismatch deletes
the cached functions before any is loaded. Runs at import (a hash of ~100 kB: well under 1 ms).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def cache_dir() -> Path:
    """Where numba caches this package's functions (its default, or under NUMBA_CACHE_DIR)."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return _HERE / "__pycache__"
    # numba mirrors the source directory below NUMBA_CACHE_DIR (without the drive/root)
    return Path(root) / _HERE.relative_to(_HERE.anchor)


def sources_stamp() -> str:
    h = hashlib.sha256()
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:32]


def drop_stale_cache() -> None:
    directory = cache_dir()
    stamp_file = directory / "plansidecar-sources.stamp"
    stamp = sources_stamp()
    try:
        if stamp_file.read_text() == stamp:
            return
    except OSError:
        pass
    try:
        for path in list(directory.glob("*.nbi")) + list(directory.glob("*.nbc")):
            path.unlink(missing_ok=True)
        directory.mkdir(parents=True, exist_ok=True)
        stamp_file.write_text(stamp)
    except OSError:
        pass  # a read-only cache: numba then compiles in memory, still correct


@contextmanager
def exclusive(name: str) -> Iterator[None]:
    """One process at a time (a file lock beside the cache): workers starting together on a
    cold cache then compile or build once while the others wait and load the result, instead of
    all doing the same work on the same cores. No lock when the directory is not writable."""
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock = open(directory / f"plansidecar-{name}.lock", "a+")  # noqa: SIM115 - closed below
    except OSError:
        yield
        return
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield
    finally:
        lock.close()  # releases the lock
