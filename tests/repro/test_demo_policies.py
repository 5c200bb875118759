"""The shipped demo policies: built under today's simulator defaults, small, the files the
manifest names, and they still drive with the results the manifest (and demos/README.md)
state, re-measured with other seeds (within four standard errors); the build command works
end to end on a tiny spec; pruning to the greedy rows changes no greedy action."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from repro.demo_policies import (
    DEMOS_DIR,
    MAX_TOTAL_BYTES,
    SPECS,
    Measure,
    Measurement,
    PolicySpec,
    build,
    greedy_rows,
    load_manifest,
    measure,
    prune_table,
    readme,
    sim_defaults,
)
from rlpr.evaluation import load_any_policy
from rlpr.qlambda import LearnConfig
from rlpr.training import TrainConfig, new_state, run_training
from sim.loading import load_world

MANIFEST = load_manifest()
REBUILD = "the demo policies were built under other simulator defaults: run 'rlpr-lab demo build'"


def test_they_were_built_under_today_s_simulator_defaults() -> None:
    assert MANIFEST.sim_defaults == sim_defaults(), REBUILD
    assert [p.name for p in MANIFEST.policies] == [s.name for s in SPECS], REBUILD
    for policy, spec in zip(MANIFEST.policies, SPECS, strict=True):
        assert policy.train == spec.train and policy.transfer == spec.transfer, REBUILD


def test_the_files_are_the_manifest_s_and_small() -> None:
    total = 0
    for policy in MANIFEST.policies:
        data = (DEMOS_DIR / policy.file).read_bytes()
        assert len(data) == policy.bytes
        assert hashlib.sha256(data).hexdigest() == policy.sha256
        total += len(data)
    assert total < MAX_TOTAL_BYTES
    assert (DEMOS_DIR / "README.md").read_text() == readme(MANIFEST)


def tolerance(p: float, n1: int, n2: int) -> float:
    """Four standard errors of the difference of two binomial rates (at least 0.03)."""
    p = min(max(p, 0.02), 0.98)
    return max(0.03, 4 * math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2)))


@pytest.mark.parametrize(("name", "wanted"), [
    (p.name, m) for p in MANIFEST.policies for m in p.measurements])
def test_each_drives_as_the_manifest_states(name: str, wanted: Measurement) -> None:
    entry = MANIFEST.entry(name)
    stated, spec = wanted, wanted.measure
    loaded = load_any_policy(DEMOS_DIR / entry.file)
    assert (loaded.kind, loaded.variant, loaded.grlpr) == (entry.kind, entry.variant, entry.grlpr)
    again = measure(loaded, spec.model_copy(update={"seed": spec.seed + 101}),
                    entry.train.near_depth)
    runs = spec.runs
    for rate in ("success_rate", "collision_rate"):
        ours, theirs = getattr(again, rate), getattr(stated, rate)
        if theirs is None:
            assert ours is None
            continue
        assert abs(ours - theirs) <= tolerance(theirs, runs, runs), (name, spec, rate, ours,
                                                                     theirs)


def test_the_same_seed_measures_the_same() -> None:
    entry = MANIFEST.policies[0]
    stated = entry.measurements[0]
    again = measure(load_any_policy(DEMOS_DIR / entry.file), stated.measure,
                    entry.train.near_depth)
    assert again == stated


def test_pruning_to_the_greedy_rows_changes_no_greedy_action() -> None:
    state = new_state(TrainConfig(episodes=300, seed=4, learn=LearnConfig(grlpr=True)),
                      load_world("office"))
    run_training(state)
    table = state.table
    keep = greedy_rows(table)
    assert 0 < keep.sum() < table.num_rows
    pruned = prune_table(table, keep)
    n = table.num_rows
    codes = table.keys[:n, -1].astype(np.int64)
    full = table.values[:n] + table.coarse[codes]
    after = np.where(keep[:, None], full, table.coarse[codes])  # a dropped row reads 0 + coarse
    best = full.max(axis=1)
    single = (full == best[:, None]).sum(axis=1) == 1
    np.testing.assert_array_equal(full[single].argmax(axis=1), after[single].argmax(axis=1))
    assert pruned.num_rows == int(keep.sum())


def test_the_build_command_makes_a_manifest_and_files(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    tiny = PolicySpec(name="tiny", description="a tiny GRLPR run", prune="greedy",
                      train=TrainConfig(episodes=200, test_every=100, seed=0,
                                        learn=LearnConfig(grlpr=True)),
                      measures=(Measure(world="office", runs=8),))
    tiny_eq5 = PolicySpec(name="tiny-eq5", description="its Eq. (5) transfer", transfer="eq5",
                          train=TrainConfig(episodes=200, test_every=100, seed=0),
                          measures=(Measure(world="floor", mode="wander", runs=4),))
    manifest = build(tmp_path, (tiny, tiny_eq5))
    assert load_manifest(tmp_path) == manifest
    assert [p.kind for p in manifest.policies] == ["grlpr", "rlpr-only"]
    assert manifest.policies[0].rows <= manifest.policies[0].trained_rows
    assert (tmp_path / "README.md").read_text() == readme(manifest)
    assert main(["demo", "build", "--only", "nothing", "--out", str(tmp_path)]) == 2
    assert "no demo policy 'nothing'" in capsys.readouterr().err


def test_demo_list_prints_what_the_manifest_measured(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "list"]) == 0
    out = capsys.readouterr().out
    first = MANIFEST.policies[0]
    assert first.name in out and f"{first.measurements[0].success_rate:.1%}" in out


def test_a_broken_manifest_is_named(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text('{"format": "other"}')
    with pytest.raises(ValueError, match=r"manifest\.json: not a demo manifest"):
        load_manifest(tmp_path)
    with pytest.raises(ValueError, match="run 'rlpr-lab demo build'"):
        load_manifest(tmp_path / "missing")
