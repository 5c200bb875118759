"""Loading a policy file of the data folder safely: the archive is checked first (members,
encryption, compression, unpacked size), then loaded fully, without pickle, as a policy or an
rlpr-only policy (:func:`load_policy_file`).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import Any

from app.storage_entries import PolicyKind
from app.storage_rules import InvalidContent
from rlpr.policy import MAX_POLICY_ARRAYS_BYTES, load_policy, load_transferred

MAX_POLICY_UNPACKED = MAX_POLICY_ARRAYS_BYTES
"""Largest total the arrays of an uploaded policy may unpack to (no decompression bombs): the
loaders' own limit, checked here before the archive is opened for them."""
MAX_POLICY_MEMBERS = 16


def _check_archive(path: Path) -> set[str]:
    """Refuse archives numpy should not open: too many members, encrypted or unusual
    compression, or arrays unpacking to more than :data:`MAX_POLICY_UNPACKED`. Returns the
    member names. (Whether the arrays make a policy is for :mod:`rlpr.policy` and
    :mod:`rlpr.transfer` to say; these limits are what they do not check.)"""
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
    except zipfile.BadZipFile:
        raise InvalidContent(f"{path}: expected an npz archive (a zip file), found other "
                             "bytes") from None
    except (OSError, ValueError, EOFError) as error:
        raise InvalidContent(f"{path}: not a readable npz archive ({error})") from None
    if len(members) > MAX_POLICY_MEMBERS:
        raise InvalidContent(f"{path}: expected at most {MAX_POLICY_MEMBERS} arrays, "
                             f"found {len(members)}")
    for member in members:
        if member.flag_bits & 0x1:
            raise InvalidContent(f"{path}: {member.filename!r}: expected plain arrays, "
                                 "found an encrypted member")
        if member.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise InvalidContent(f"{path}: {member.filename!r}: expected stored or deflated "
                                 f"arrays, found compression method {member.compress_type}")
    unpacked = sum(member.file_size for member in members)
    if unpacked > MAX_POLICY_UNPACKED:
        raise InvalidContent(f"{path}: arrays unpack to {unpacked} bytes; at most "
                             f"{MAX_POLICY_UNPACKED}")
    return {member.filename for member in members}


# What numpy and zipfile raise for damaged archives besides ValueError (load_policy and
# load_transferred turn most of them into ValueError already).
_ARCHIVE_ERRORS = (ValueError, OSError, EOFError, KeyError, RuntimeError, NotImplementedError,
                   zipfile.BadZipFile, zlib.error, MemoryError, OverflowError)


def load_policy_file(path: Path) -> tuple[PolicyKind, dict[str, Any]]:
    """Load ``path`` fully (no pickle) as a policy, or as an rlpr-only policy when it has
    ``q_rlpr``; returns its kind and meta."""
    members = _check_archive(path)
    try:
        if "q_rlpr.npy" in members:
            _, meta = load_transferred(path)
            return "rlpr-only", meta
        return "policy", load_policy(path).meta
    except _ARCHIVE_ERRORS as error:
        text = str(error) if isinstance(error, ValueError) else \
            f"not a readable npz archive ({type(error).__name__}: {error})"
        raise InvalidContent(text if str(path) in text else f"{path}: {text}") from None
