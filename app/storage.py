"""The user data folder: saved worlds, policies and training runs (``--data-dir``).

```
DATA_DIR/worlds/<name>.json      worlds made by users (the shipped ones in worlds/ are read-only)
DATA_DIR/policies/<name>.npz     policy files (rlpr/policy.py or rlpr-only, rlpr/transfer.py)
DATA_DIR/runs/<name>/            training runs (config.json, curves.csv, policy.npz, summary.json)
```

Names follow :data:`sim.world.NAME_PATTERN` (:func:`app.storage_rules.check_name`), so a name
is never a path. Every write goes through :func:`rlpr.policy.atomic_write_bytes` (a temporary
file in the same folder, fsync, rename): a writer killed mid-save leaves the old file or the new
one. Uploaded policies are loaded from a temporary file first and never kept when they do not
load (:mod:`app.policy_archive`).

Errors are :class:`~app.storage_rules.StorageError` subclasses whose message names the problem;
the web API maps them to 4xx answers, the CLI prints them. What is listed are the entries of
:mod:`app.storage_entries`.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import platformdirs

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]

from app.policy_archive import load_policy_file
from app.storage_entries import PolicyEntry, PolicyKind, RunDetail, RunEntry, WorldEntry
from app.storage_rules import (
    MAX_POLICY_UPLOAD,
    RESERVED_NAMES,
    AlreadyExists,
    BrokenFile,
    InvalidContent,
    NotFound,
    ReadOnly,
    StorageError,
    TooLarge,
    check_name,
)
from rlpr.policy import atomic_write_bytes
from rlpr.runs import read_config, read_curves
from rlpr.training import TestBlock
from sim.atomic import TEMP_SUFFIX
from sim.loading import WORLDS_DIR, WorldError, load_world, parse_world
from sim.world import NAME_PATTERN, World

STALE_TEMP_SECONDS = 3600.0
"""A hidden ``*.tmp`` file this old is what a write left when its process died (writes take
seconds): :meth:`Storage.remove_stale_temp_files` removes it."""


def default_data_dir() -> Path:
    """The per-user data folder (e.g. ``~/.local/share/rlpr-lab`` on Linux)."""
    return Path(platformdirs.user_data_dir("rlpr-lab", appauthor=False))


class Storage:
    """One data folder. Safe from several threads and several processes (the workers of
    ``rlpr-lab serve --workers``): check-then-write steps hold a thread lock and an
    exclusive ``flock`` on ``DATA_DIR/.lock``; every write is atomic."""

    def __init__(self, root: Path, builtin_worlds: Path = WORLDS_DIR) -> None:
        self.root = Path(root)
        self.builtin_worlds = Path(builtin_worlds)
        self._lock = threading.Lock()
        # policy file -> ((inode, mtime_ns, size), kind, meta, problem): listing the policies
        # loads a file again only when it has changed
        self._policy_cache: dict[Path, tuple[tuple[int, int, int], PolicyKind | None,
                                             dict[str, Any], str | None]] = {}

    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        """The lock of check-then-write steps, across threads and processes."""
        with self._lock:
            if fcntl is None:  # no flock (Windows): one process only
                yield
                return
            self.root.mkdir(parents=True, exist_ok=True)
            with (self.root / ".lock").open("a") as handle:
                fcntl.flock(handle, fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(handle, fcntl.LOCK_UN)

    @property
    def worlds_dir(self) -> Path:
        return self.root / "worlds"

    @property
    def policies_dir(self) -> Path:
        return self.root / "policies"

    @property
    def runs_dir(self) -> Path:
        return self.root / "runs"

    def remove_stale_temp_files(self, older_than: float = STALE_TEMP_SECONDS) -> list[Path]:
        """Remove what writes left half-done when their process was killed (an upload's staged
        copy, an atomic write's temp file: hidden ``*.tmp`` files, never listed, never read)
        if older than ``older_than`` seconds, in the folders this storage writes; a write in
        progress, in this process or another, is younger. Returns what it removed."""
        folders = [self.worlds_dir, self.policies_dir]
        if self.runs_dir.is_dir():
            runs = [p for p in self.runs_dir.iterdir() if p.is_dir()]
            folders += runs + [p / "checkpoints" for p in runs]
        now = time.time()
        removed = []
        for folder in folders:
            if not folder.is_dir():
                continue
            for path in folder.iterdir():
                try:
                    stale = (path.name.startswith(".") and path.name.endswith(TEMP_SUFFIX)
                             and path.is_file() and now - path.stat().st_mtime > older_than)
                    if stale:
                        path.unlink()
                        removed.append(path)
                except OSError:  # gone meanwhile, or not ours to remove: leave it
                    continue
        return removed

    # --- worlds ----------------------------------------------------------------------------

    def _builtin_path(self, name: str) -> Path:
        return self.builtin_worlds / f"{name}.json"

    def builtin_names(self) -> list[str]:
        return sorted(p.stem for p in _named_files(self.builtin_worlds, ".json"))

    def list_worlds(self) -> list[WorldEntry]:
        """The built-in worlds, then the user worlds, each sorted by name."""
        builtin = [WorldEntry(n, "built-in", self._builtin_path(n)) for n in self.builtin_names()]
        taken = {entry.name for entry in builtin}
        user = [
            WorldEntry(p.stem, "user", p)
            for p in _named_files(self.worlds_dir, ".json")
            if p.stem not in taken
        ]
        return builtin + sorted(user, key=lambda entry: entry.name)

    def shadowed_worlds(self) -> list[Path]:
        """User world files named like a shipped world: never listed or loaded, since the
        shipped one comes first (a file put in the folder by hand; saving refuses the name)."""
        taken = set(self.builtin_names())
        return [p for p in _named_files(self.worlds_dir, ".json") if p.stem in taken]

    def find_world(self, name: str) -> WorldEntry:
        check_name(name, "world", to_read=True)
        if self._builtin_path(name).is_file():
            return WorldEntry(name, "built-in", self._builtin_path(name))
        path = self.worlds_dir / f"{name}.json"
        if path.is_file():
            return WorldEntry(name, "user", path)
        raise NotFound(f"world {name!r}: no such world (GET /api/worlds lists them)")

    def read_world(self, name: str) -> World:
        entry = self.find_world(name)
        if entry.origin == "user":
            _refuse_a_link(entry.path, f"world {name!r}", "worlds")
        try:
            return load_world(entry.path)
        except WorldError as error:
            where = _in_data_folder(entry.path, "worlds") if entry.origin == "user" else \
                entry.path.name
            text = str(error).replace(str(entry.path), where)
            raise BrokenFile(f"world {name!r}: the stored file no longer loads: {text}",
                             error.problems) from None

    def parse_world(self, data: bytes) -> World:
        """Parse and validate world JSON as ``rlpr-lab world validate`` does."""
        try:
            return parse_world(data, "world")
        except WorldError as error:
            raise InvalidContent(str(error), error.problems) from None

    def save_world(self, world: World, *, create: bool) -> tuple[WorldEntry, bool]:
        """Save a user world under ``world.name``; ``create`` refuses an existing name.
        Returns the entry and whether it is new."""
        name = check_name(world.name, "world")
        if self._builtin_path(name).is_file():
            error = AlreadyExists if create else ReadOnly
            raise error(f"world {name!r} is a built-in world and read-only; "
                        "save yours under another name")
        path = self.worlds_dir / f"{name}.json"
        data = (world.model_dump_json(indent=2) + "\n").encode()
        with self._writing():
            existed = path.is_file()
            if create and existed:
                raise AlreadyExists(f"world {name!r} exists already; PUT /api/worlds/{name} "
                                    "replaces it")
            atomic_write_bytes(path, data)
        return WorldEntry(name, "user", path), not existed

    def delete_world(self, name: str) -> None:
        entry = self.find_world(name)
        if entry.origin == "built-in":
            raise ReadOnly(f"world {name!r} is a built-in world and cannot be deleted")
        with self._writing():
            _unlink(entry.path, f"world {name!r}")

    def world_source(self, name_or_path: str) -> str:
        """What :func:`sim.loading.load_world` should open for a CLI ``--world`` argument:
        a built-in name as it is, a user world's file, or the argument unchanged (a path)."""
        try:
            entry = self.find_world(name_or_path)
        except StorageError:
            return name_or_path
        return name_or_path if entry.origin == "built-in" else str(entry.path)

    # --- policies --------------------------------------------------------------------------

    def _policy_path(self, name: str, *, to_read: bool = False) -> Path:
        return self.policies_dir / f"{check_name(name, 'policy', to_read=to_read)}.npz"

    def list_policies(self) -> list[PolicyEntry]:
        paths = _named_files(self.policies_dir, ".npz")
        with self._lock:  # forget files that are gone
            for gone in set(self._policy_cache) - set(paths):
                del self._policy_cache[gone]
        return [self._policy_entry(p) for p in paths]

    def find_policy(self, name: str) -> Path:
        path = self._policy_path(name, to_read=True)
        if not path.is_file():
            raise NotFound(f"policy {name!r}: no such policy (GET /api/policies lists them)")
        return path

    def has_policy(self, name: str) -> bool:
        return self._policy_path(name).is_file()

    def policy_entry(self, name: str) -> PolicyEntry:
        return self._policy_entry(self.find_policy(name))

    def policy_to_read(self, name: str) -> Path:
        """The policy's file, to be read or sent: a regular file, not a link."""
        path = self.find_policy(name)
        _refuse_a_link(path, f"policy {name!r}", "policies")
        return path

    def _policy_entry(self, path: Path) -> PolicyEntry:
        """What ``path`` holds; loaded once per version of the file (inode, mtime, size: an
        atomic replace makes a new inode)."""
        stat = path.stat()
        version = (stat.st_ino, stat.st_mtime_ns, stat.st_size)
        cached = self._policy_cache.get(path)
        if cached is not None and cached[0] == version:
            _, kind, meta, problem = cached
        else:
            try:
                _refuse_a_link(path, f"policy {path.stem!r}", "policies")
                kind, meta = load_policy_file(path)
                problem = None
            except (InvalidContent, BrokenFile) as error:
                where = _in_data_folder(path, "policies")
                kind, meta, problem = None, {}, str(error).replace(str(path), where)
            with self._lock:
                self._policy_cache[path] = (version, kind, meta, problem)
        return PolicyEntry(path.stem, kind, stat.st_size, stat.st_mtime, dict(meta), problem)

    def save_policy(self, name: str, data: bytes, *, create: bool) -> tuple[PolicyEntry, bool]:
        """Check ``data`` loads as a policy (from a temporary file), then save it atomically.
        Returns the entry and whether it is new."""
        path = self._policy_path(name)
        if len(data) > MAX_POLICY_UPLOAD:
            raise TooLarge(f"policy {name!r}: {len(data)} bytes; at most {MAX_POLICY_UPLOAD}")
        if create and path.is_file():
            raise AlreadyExists(f"policy {name!r} exists already; PUT replaces it")
        self.policies_dir.mkdir(parents=True, exist_ok=True)
        staged = self.policies_dir / f".upload-{name}-{os.getpid()}-{threading.get_ident()}.tmp"
        try:
            atomic_write_bytes(staged, data)
            try:
                kind, meta = load_policy_file(staged)
            except InvalidContent as error:
                raise InvalidContent(str(error).replace(str(staged), f"policy {name!r}")) from None
            with self._writing():
                existed = path.is_file()
                if create and existed:
                    raise AlreadyExists(f"policy {name!r} exists already; PUT replaces it")
                atomic_write_bytes(path, data)
                stat = path.stat()  # what was just checked is what the listing reports
                version = (stat.st_ino, stat.st_mtime_ns, stat.st_size)
                self._policy_cache[path] = (version, kind, meta, None)
        finally:
            staged.unlink(missing_ok=True)
        return self._policy_entry(path), not existed

    def delete_policy(self, name: str) -> None:
        path = self.find_policy(name)
        with self._writing():
            _unlink(path, f"policy {name!r}")

    # --- runs ------------------------------------------------------------------------------

    def list_runs(self) -> list[RunEntry]:
        if not self.runs_dir.is_dir():
            return []
        folders = sorted(p for p in self.runs_dir.iterdir() if p.is_dir() and _is_name(p.name))
        return [self._run_entry(p) for p in folders]

    def read_run(self, name: str) -> RunDetail:
        folder = self.runs_dir / check_name(name, "run", to_read=True)
        if not folder.is_dir():
            raise NotFound(f"run {name!r}: no such training run (GET /api/runs lists them)")
        problems: list[str] = []
        curves: list[TestBlock] = []
        curves_path = folder / "curves.csv"
        if curves_path.is_file():
            try:
                curves = read_curves(curves_path, non_finite=True)  # rows left out later
            except ValueError as error:
                problems.append(f"curves.csv does not read: {error}")
            except OSError as error:
                problems.append(f"curves.csv does not read: {error.strerror}")
        else:
            problems.append("no curves.csv yet")
        for name in ("config.json", "summary.json"):  # read as {} when broken: say so
            path = folder / name
            if path.is_file() and not _read_json_object(path):
                problems.append(f"{name} does not read as a JSON object (edited by hand?)")
        return RunDetail(self._run_entry(folder), read_config(folder), curves, problems)

    def _run_entry(self, folder: Path) -> RunEntry:
        config = read_config(folder)
        world = config.get("world")
        return RunEntry(
            name=folder.name,
            world=world if isinstance(world, str) else None,
            summary=_read_json_object(folder / "summary.json"),
            has_policy=(folder / "policy.npz").is_file(),
            modified=folder.stat().st_mtime,
        )


# --- helpers -------------------------------------------------------------------------------


def _is_name(text: str) -> bool:
    return text.isascii() and re.fullmatch(NAME_PATTERN, text) is not None


def _named_files(folder: Path, suffix: str) -> list[Path]:
    """Files ``<name><suffix>`` in ``folder`` whose name is a safe one (temp files start
    with a dot and are skipped)."""
    if not folder.is_dir():
        return []
    return sorted(
        p for p in folder.iterdir()
        if p.suffix == suffix and _is_name(p.stem) and p.stem not in RESERVED_NAMES and p.is_file()
    )


def _in_data_folder(path: Path, folder: str) -> str:
    """How a message names a file of the data folder: by its folder there, never by the
    server's absolute path (a REST answer goes to any client)."""
    return f"{folder}/{path.name}"


def _refuse_a_link(path: Path, what: str, folder: str) -> None:
    """The server reads only files that are in its data folder: a symbolic link there
    (put by hand) could make a REST read send any file the server may read."""
    if path.is_symlink():
        raise BrokenFile(f"{what}: {_in_data_folder(path, folder)} is a symbolic link; the "
                         "server reads only regular files in its data folder")


def _unlink(path: Path, what: str) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        raise NotFound(f"{what}: no such file") from None


def _read_json_object(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # RecursionError: nested past the parser's depth
        return {}
    return data if isinstance(data, dict) else {}
