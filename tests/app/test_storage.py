"""The data folder: safe names, built-ins read-only, and atomic writes that survive SIGKILL."""

from __future__ import annotations

import io
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from app.storage import Storage
from app.storage_rules import AlreadyExists, BadName, NotFound, ReadOnly, check_name
from sim.loading import parse_world
from tests.support.api import REPO, npz, policy_file, world_json


@pytest.mark.parametrize("name", ["a", "office-2", "x_y", "0" * 64, "9lives"])
def test_good_names(name: str) -> None:
    assert check_name(name) == name


@pytest.mark.parametrize(
    "name",
    ["", ".", "..", "../x", "a/b", "a\\b", "x" * 65, "A", "a.json", " a", "a\n", "\u00e9",
     "\u0430", "a\u0301", "\uff41", "-a", "_a", "a\x00"],
)
def test_bad_names(name: str) -> None:
    with pytest.raises(BadName, match="expected 1 to 64 characters"):
        check_name(name)


def test_reserved_names() -> None:
    for name in ("schema", "con", "nul", "com1"):
        with pytest.raises(AlreadyExists, match="reserved"):
            check_name(name)


def test_user_worlds_round_trip_and_never_shadow_built_ins(tmp_path: Path) -> None:
    storage = Storage(tmp_path)
    world = parse_world(json.dumps(world_json("mine")).encode(), "test")
    entry, created = storage.save_world(world, create=True)
    assert created and entry.path == tmp_path / "worlds" / "mine.json"
    assert storage.read_world("mine") == world
    assert storage.world_source("mine") == str(entry.path)
    assert storage.world_source("office") == "office"
    assert storage.world_source("some/file.json") == "some/file.json"
    office = world.model_copy(update={"name": "office"})
    with pytest.raises(ReadOnly):
        storage.save_world(office, create=False)
    with pytest.raises(AlreadyExists):
        storage.save_world(office, create=True)
    (tmp_path / "worlds" / "office.json").write_text("{}")  # placed by hand: still hidden
    assert [e.origin for e in storage.list_worlds() if e.name == "office"] == ["built-in"]
    with pytest.raises(ReadOnly):
        storage.delete_world("office")
    storage.delete_world("mine")
    with pytest.raises(NotFound):
        storage.read_world("mine")


_WRITER = textwrap.dedent("""
    import sys
    from pathlib import Path
    from app.storage import Storage
    storage = Storage(Path(sys.argv[1]))
    contents = [Path(sys.argv[2]).read_bytes(), Path(sys.argv[3]).read_bytes()]
    storage.save_policy("warm-up", contents[0], create=False)  # numba loads its cache once
    print("ready", flush=True)
    i = 0
    while True:
        storage.save_policy("big", contents[i % 2], create=False)
        i += 1
""")


def _padded(policy: bytes, seed: int) -> bytes:
    """``policy`` plus 24 MiB of random bytes in an extra array the loader does not read, so
    that a save spends most of its time writing (where a kill can do harm)."""
    with np.load(io.BytesIO(policy), allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    padding = np.random.default_rng(seed).integers(0, 255, 24 * 2**20, dtype=np.uint8)
    return npz(**arrays, padding=padding)


@pytest.mark.slow(seconds=25)
def test_a_writer_killed_mid_save_leaves_the_old_or_the_new_file(tmp_path: Path) -> None:
    """A subprocess saves two large policies in turn through Storage.save_policy; SIGKILL at
    random moments; the stored file must always be one of the two, whole. Kills that landed
    inside the final write (its temporary file is left behind) are counted: at least a few
    must have, or the test did not test anything."""
    old, new = _padded(policy_file(rows=2000, seed=1), 1), _padded(policy_file(seed=2), 2)
    (tmp_path / "old.npz").write_bytes(old)
    (tmp_path / "new.npz").write_bytes(new)
    data = tmp_path / "data"
    Storage(data).save_policy("big", old, create=True)
    target = data / "policies" / "big.npz"
    rng = random.Random(6)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    mid_write = kills = 0
    deadline = time.monotonic() + 90
    while (mid_write < 3 or kills < 12) and time.monotonic() < deadline:
        writer = subprocess.Popen(
            [sys.executable, "-c", _WRITER, str(data), str(tmp_path / "old.npz"),
             str(tmp_path / "new.npz")], stdout=subprocess.PIPE, env=env)
        assert writer.stdout is not None and writer.stdout.readline() == b"ready\n"
        time.sleep(rng.uniform(0.0, 0.4))
        writer.send_signal(signal.SIGKILL)
        writer.wait()
        writer.stdout.close()
        kills += 1
        content = target.read_bytes()
        assert content in (old, new), f"kill {kills}: a partial file of {len(content)} bytes"
        leftovers = list((data / "policies").glob(".big.npz.*.tmp"))
        if leftovers:
            mid_write += 1
            for leftover in leftovers:
                leftover.unlink()
    assert mid_write >= 3, f"only {mid_write} of {kills} kills landed inside the final write"


def test_what_killed_writes_left_is_removed_after_an_hour_only(tmp_path: Path) -> None:
    """A server killed mid-upload left its staged copy (3.5 MB each) for good."""
    storage = Storage(tmp_path)
    (tmp_path / "policies").mkdir()
    (tmp_path / "runs" / "r1" / "checkpoints").mkdir(parents=True)
    old = [tmp_path / "policies" / ".upload-victim-19266-1.tmp",
           tmp_path / "runs" / "r1" / "checkpoints" / ".policy-0000100.npz.x1y2.tmp"]
    young = tmp_path / "policies" / ".upload-busy-1-2.tmp"  # a write in progress
    kept = [young, tmp_path / "policies" / "p.npz", tmp_path / "policies" / "old.tmp"]
    for path in old + kept:
        path.write_bytes(b"x")
    hour_ago = time.time() - 3700
    for path in [*old, kept[1], kept[2]]:
        os.utime(path, (hour_ago, hour_ago))
    assert sorted(storage.remove_stale_temp_files()) == sorted(old)
    assert all(p.exists() for p in kept) and not any(p.exists() for p in old)


def test_reading_the_umask_leaves_it_alone(monkeypatch: pytest.MonkeyPatch,
                                           tmp_path: Path) -> None:
    """``os.umask`` reads the mask only by setting it: a file another thread made meanwhile got
    mode 0666. Atomic writes read it from /proc instead, never setting it."""
    from sim import atomic

    before = os.umask(0o027)
    try:
        def no_setting(_mask: int) -> int:
            raise AssertionError("the umask was set")

        monkeypatch.setattr(atomic.os, "umask", no_setting)
        assert atomic.process_umask() == 0o027
        atomic.atomic_write_bytes(tmp_path / "probe", b"x")
        assert (tmp_path / "probe").stat().st_mode & 0o777 == 0o640
    finally:
        monkeypatch.undo()
        os.umask(before)
