"""What the data folder accepts and how it refuses: safe names, the upload limit, the errors.

Names follow :data:`sim.world.NAME_PATTERN` (lower-case letters, digits, ``-``, ``_``; at most
64 characters), so a name is never a path: no ``..``, no slash, no dot, nothing outside ASCII;
:data:`RESERVED_NAMES` are refused as well (:func:`check_name`).

Errors are :class:`StorageError` subclasses whose message names the problem; the web API maps
them to 4xx answers, the CLI prints them.
"""

from __future__ import annotations

import re

from sim.world import NAME_PATTERN, Problem

MAX_POLICY_UPLOAD = 64 * 1024 * 1024
"""Largest policy file accepted for upload (64 MiB)."""
RESERVED_NAMES = frozenset(
    {"schema", "con", "prn", "aux", "nul"} | {f"{d}{i}" for d in ("com", "lpt") for i in range(10)}
)
"""Names no user file may take: ``schema`` is the route ``/api/worlds/schema``; the rest are
device names on Windows."""


class StorageError(ValueError):
    """A request the data folder cannot carry out; the message says why."""

    def __init__(self, message: str, problems: list[Problem] | None = None) -> None:
        super().__init__(message)
        self.problems = problems or []


class BadName(StorageError):
    """The name does not follow the safe pattern."""


class NotFound(StorageError):
    """No such world, policy or run."""


class ReadOnly(StorageError):
    """A shipped world: it cannot be changed or deleted."""


class AlreadyExists(StorageError):
    """Creating something under a name that is taken (or reserved, or built-in)."""


class InvalidContent(StorageError):
    """The uploaded world or policy does not load; ``problems`` says where for worlds."""


class TooLarge(StorageError):
    """Larger than the limit for its kind."""


class BrokenFile(StorageError):
    """A file in the data folder that no longer loads (edited by hand, say)."""


def check_name(name: str, kind: str = "name", *, to_read: bool = False) -> str:
    """``name`` when it follows the safe pattern, else :class:`BadName` saying what is wrong.
    A reserved name is :class:`AlreadyExists` for a write, and :class:`NotFound` ``to_read``:
    no file can have it (a GET of ``/api/worlds/con`` answered 409 Conflict)."""
    if not isinstance(name, str) or not name.isascii() or not re.fullmatch(NAME_PATTERN, name):
        shown = repr(name[:80]) + ("..." if len(name) > 80 else "")
        raise BadName(
            f"{kind} {shown}: expected 1 to 64 characters, lower-case letters a-z, digits, "
            "'-' and '_', starting with a letter or digit (no dots, slashes or spaces)"
        )
    if name in RESERVED_NAMES:
        if to_read:
            raise NotFound(f"{kind} {name!r}: no such {kind} (the name is reserved: none has it)")
        raise AlreadyExists(f"{kind} {name!r}: this name is reserved; choose another")
    return name
