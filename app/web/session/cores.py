"""How a process that serves tabs uses the machine's cores (:func:`tune_interpreter`)."""

from __future__ import annotations

import contextlib
import os
import sys

SWITCH_INTERVAL = 0.001
"""Seconds a thread may hold the GIL while another waits (Python's default: 0.005)."""

ALL_CORES: frozenset[int] | None = None
"""The cores this process could use before :func:`tune_interpreter` pinned it to one (None:
not pinned); background trainings run on all of them (:mod:`app.web.session.job_pool`)."""


def usable_cores() -> list[int]:
    """The cores this process may run on (all of them where affinity is not supported)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def _threads_of_this_process() -> list[int]:
    try:
        return [int(tid) for tid in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def tune_interpreter(core_index: int = 0, *, pin: bool = True) -> None:
    """Settings for a process that serves tabs: ``rlpr-lab serve``, and each worker of
    ``--workers`` with its own ``core_index``. Not done on import: both are global to the
    process.

    * **One core.** The threads of a serving process (the sessions' stepping and painting,
      viser's and uvicorn's event loops) are Python, one at a time under the GIL. Left free
      on two cores they run on both and hand the GIL across cores, which costs far more than
      the work (the classic convoy): measured here, idle, one run each, 20 tabs in one
      process 12.2 frames/s (4.1 ms of server CPU a frame) free, 22.1 (2.1 ms) pinned; 40
      tabs 1.2 against 15.4 (docs/web.md).
      So the process runs on one core (``core_index``-th of those it may use, so the workers
      of ``--workers`` take different ones), every thread it has and will start. Background
      trainings spend their time in compiled kernels that release the GIL; their threads
      go back to every core (:func:`unpin_this_thread`). ``pin=False``: the front process
      of ``--workers``, which only relays, stays on every core (its workers start from it
      and must see them all).
    * **A 1 ms GIL switch interval.** A waiting event loop can otherwise wait 5 ms at each
      of the several hops of a slider move or a frame. One run each, same load: slider
      latency median 226 -> 211 ms, p95 340 -> 275 ms (docs/web.md).
    """
    global ALL_CORES
    sys.setswitchinterval(SWITCH_INTERVAL)
    if not pin or not hasattr(os, "sched_setaffinity"):
        return
    cores = usable_cores()
    if len(cores) < 2:
        return
    ALL_CORES = frozenset(cores)
    one = {cores[core_index % len(cores)]}
    for thread in _threads_of_this_process():
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            os.sched_setaffinity(thread, one)


def unpin_this_thread() -> None:
    """Let the calling thread run on every core the process could use before
    :func:`tune_interpreter` pinned it (a no-op when it did not)."""
    if ALL_CORES is not None:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, ALL_CORES)  # on Linux: this thread only
