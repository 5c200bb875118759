"""Atomic file writes: a reader, or a writer killed mid-save, sees the old file or the new one.

Lives in ``sim/`` because it is the lowest layer: worlds and pictures (sim), policies and
runs (rlpr) and the web app's storage (app) all write through it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

TEMP_SUFFIX = ".tmp"
"""Temp files are ``.<name>.<random>.tmp`` beside their target (hidden, so never listed)."""


def _read_umask_by_setting() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


_UMASK_AT_IMPORT = _read_umask_by_setting()  # at import: before the threads that write files


def process_umask() -> int:
    """The process's umask, read without setting it: ``os.umask`` can only read it by setting
    it, and a file another thread creates in that moment would get mode 0666 (Linux's
    ``/proc/self/status``; elsewhere the umask at import)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return _UMASK_AT_IMPORT


def atomic_write(path: Path | str, write: Callable[[BinaryIO], object]) -> None:
    """Call ``write(file)`` on a temp file in the same folder, fsync it, rename it over ``path``.

    The file gets the permissions a plain ``open`` would give it (``mkstemp`` makes 0600).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMP_SUFFIX)
    try:
        os.fchmod(fd, 0o666 & ~process_umask())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    try:  # make the rename itself durable
        dir_fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


def atomic_write_bytes(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_write`)."""
    atomic_write(path, lambda f: f.write(data))
