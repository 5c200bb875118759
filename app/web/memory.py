"""Give memory back after a tab's session is freed, so a server's RSS follows its tabs.

A session leaves reference cycles (viser handles and their callbacks) that only a full
collection frees, and its thread's allocations sit in one of glibc's per-thread malloc
arenas, which keep freed pages unless asked to trim. With tabs coming and going all day,
both add up (``rlpr-lab bench --only soak``): :func:`release_memory` runs a full collection
and ``malloc_trim(0)`` (glibc; elsewhere only the collection).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
from functools import cache
from typing import Any


@cache
def _libc() -> Any:
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    return libc if libc is not None and hasattr(libc, "malloc_trim") else None


def release_memory() -> None:
    """A full garbage collection, then hand free heap pages back to the system."""
    gc.collect()
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)
