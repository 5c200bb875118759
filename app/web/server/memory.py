"""Give memory back after a tab's session is freed, so a server's RSS follows its tabs, and
keep the collections that do it short.

A session leaves reference cycles (viser handles and their callbacks) that only a full
collection frees, and its thread's allocations sit in one of glibc's per-thread malloc
arenas, which keep freed pages unless asked to trim. With tabs coming and going all day,
both add up (``rlpr-lab bench --only soak``): :func:`release_memory` runs a full collection
and ``malloc_trim(0)`` (glibc; elsewhere only the collection).

A full collection holds the GIL while it walks every tracked object, and every tab of the
process waits for it. Most of those objects are the server's own, built once at startup
(the modules of numpy, numba, shapely, FastAPI, viser, ...; ~200,000 here): walking them
again each time a tab leaves only stalls the others. :func:`freeze_startup_heap` moves
them out of the collector's sight once the server is ready (``gc.freeze``), so a full
collection walks what the tabs made since (docs/web.md, "Tabs leaving").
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


def freeze_startup_heap() -> int:
    """Collect once, then keep every object that survives (the server as started) out of all
    later collections; returns how many that is. For a serving process, once it is ready:
    what it freezes is never freed, which is what a server's startup state is anyway."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def release_memory() -> None:
    """A full garbage collection, then hand free heap pages back to the system."""
    gc.collect()
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)
