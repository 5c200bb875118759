"""Files the whole test session shares: made once, whichever pytest-xdist worker asks first.

``made_once(factory, "name.npz", make)`` returns the path of a file that ``make(path)`` writes.
The first worker to ask makes it under a lock; the others wait for it and reuse it. The folder
is the session's base temporary folder, shared by the workers of one run (the recipe of
pytest-xdist's docs), so a run never reuses a file of an earlier one.
"""

from __future__ import annotations

import fcntl
from collections.abc import Callable
from pathlib import Path

import pytest


def made_once(factory: pytest.TempPathFactory, name: str,
              make: Callable[[Path], None]) -> Path:
    """The shared file ``name``, made by ``make`` (which must write its path) at first use."""
    base = factory.getbasetemp()
    root = base.parent if base.name.startswith("popen-gw") else base  # one run's workers
    folder = root / "made-once"
    folder.mkdir(exist_ok=True)
    path = folder / name
    with (folder / f"{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            make(path)
            if not path.exists():
                raise AssertionError(f"made_once: {make!r} did not write {path}")
    return path
