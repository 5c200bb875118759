"""``reproduce transfer-init``: goal-directed learning in loop from scratch vs from Q'."""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from repro import FULL, QUICK, Scale, jobs_for, plans
from repro.configs import RunConfig
from repro.experiments.transfer_init import INITIALISED, SCRATCH, TRANSFER_SOURCE
from repro.jobs import initialise_from_run, train_job
from repro.plans import Series, series_config, series_key
from repro.sweep import job_dir, job_key
from rlpr.policy import Policy, load_policy, load_transferred
from rlpr.qtable import find_or_insert
from rlpr.readings import DEFAULT_READING
from rlpr.runs import read_curves
from rlpr.training import new_state
from rlpr.transfer import vote_transfer
from sim.loading import load_world

TINY = replace(QUICK, name="tiny", episodes=300, checkpoints=3, conf_every=100,
               transfer_episodes=300)


def _series(scale: Scale, label: str) -> Series:
    plan = plans(scale)["transfer-init"]
    return next(s for s in plan.series if s.label == label)


def test_plan_has_the_two_conditions_and_the_dependency() -> None:
    plan = plans(FULL)["transfer-init"]
    fig8 = plans(FULL)["fig8"]
    tabular = next(s for s in fig8.series if s.label == "tabular")  # fig8's Eq. (5) source
    jobs = {j.key: j for j in jobs_for([plan], FULL, [0, 1])}
    assert len(jobs) == 3 * 2  # source, from scratch, initialised; per seed
    for seed in (0, 1):
        source = series_key(fig8, tabular, seed)
        assert series_key(plan, _series(FULL, TRANSFER_SOURCE), seed) == source
        scratch = jobs[series_key(plan, _series(FULL, SCRATCH), seed)]
        init = jobs[series_key(plan, _series(FULL, INITIALISED), seed)]
        assert scratch.depends == () and init.depends == (source,)
        assert init.config["init_from"] == source and "init_from" not in scratch.config
        assert {k: v for k, v in init.config.items() if k != "init_from"} == scratch.config
        assert init.config["world"] == "loop" and init.config["train"]["episodes"] == 10_000
        assert init.config["train"]["variant"] == "split"
        assert init.config["train"]["learn"]["grlpr"] is False
        assert jobs[source].config["world"] == "office"
    # the source of another seed is another run, so is the initialised run's key
    assert series_key(plan, _series(FULL, INITIALISED), 0) != \
        series_key(plan, _series(FULL, INITIALISED), 1)
    # in `all` the source is conf's and fig8's run: one job, the dependency resolved
    every = jobs_for(list(plans(FULL).values()), FULL, [0])
    keys = {j.key for j in every}
    assert all(d in keys for j in every for d in j.depends)
    assert QUICK.transfer_episodes == 600


def test_init_from_is_in_the_key_only_when_set() -> None:
    run = plans(FULL)["conf"].series[0].run
    assert "init_from" not in run.model_dump()  # the keys of the existing runs are unchanged
    assert RunConfig.model_validate(run.model_dump()) == run
    a = run.model_copy(update={"init_from": "0123456789abcdef"})
    b = run.model_copy(update={"init_from": "fedcba9876543210"})
    assert a.model_dump()["init_from"] == "0123456789abcdef"
    assert RunConfig.model_validate(a.model_dump()) == a
    keys = {job_key("train", c.model_dump(), 0) for c in (run, a, b)}
    assert len(keys) == 3
    # the key follows the source: a different source run gives a different initialised key
    plan = plans(TINY)["transfer-init"]
    other = replace(TINY, episodes=400)
    assert series_key(plan, _series(TINY, INITIALISED), 0) != series_key(
        plans(other)["transfer-init"], _series(other, INITIALISED), 0)


def _tiny_runs(out: Path) -> dict[str, tuple[RunConfig, dict]]:
    plan = plans(TINY)["transfer-init"]
    found = {}
    for series in plan.series:  # in order: the source first
        config = series_config(plan, series, 0)
        found[series.label] = (config, train_job(config.model_dump(), 0, str(out)))
    return found


def test_initialised_run_starts_unseen_rows_at_q_prime(tmp_path: Path) -> None:
    runs = _tiny_runs(tmp_path)
    source_key = runs[TRANSFER_SOURCE][1]["key"]
    config, result = runs[INITIALISED]
    assert result["init_from"] == source_key == config.init_from
    source = load_policy(job_dir(tmp_path, "train", source_key) / "policy.npz")
    _, codes, _ = source.rows()
    expected = vote_transfer(codes, Policy(source.table, source.meta).effective_q(), 2**13)
    assert 0 < result["init_codes_with_data"] == int(expected.has_data.any(axis=1).sum())
    folder = job_dir(tmp_path, "train", result["key"])
    saved, meta = load_transferred(folder / "transferred.npz")
    np.testing.assert_array_equal(saved.q, expected.q)
    assert meta["source"] == source_key
    # a fresh state of the run: table.init is Q', and a new row starts at Q'(o', a)
    state = new_state(config.train_config(0), load_world("loop"))
    assert not state.table.init.any()
    initialise_from_run(state, str(tmp_path), source_key, tmp_path / "probe", resumed=False)
    np.testing.assert_array_equal(state.table.init, expected.q)
    code = int(np.flatnonzero(expected.has_data.any(axis=1))[0])
    key = np.zeros(state.table.keys.shape[1], np.int32)
    key[-1] = code
    row = find_or_insert(state.table, key)
    np.testing.assert_array_equal(state.table.values[row], expected.q[code])
    assert expected.q[code].any()
    # same seed, same config but the init: the very first test block already differs
    scratch = read_curves(job_dir(tmp_path, "train", runs[SCRATCH][1]["key"]) / "curves.csv")
    init = read_curves(folder / "curves.csv")
    assert len(scratch) == len(init) == 3
    first = [(b.success_rate, b.collision_rate, b.mean_steps) for b in (scratch[0], init[0])]
    assert first[0] != first[1]


def test_interrupted_initialised_run_continues_with_the_same_numbers(tmp_path: Path) -> None:
    """table.init is not in the checkpoints: a resumed run must set it again."""
    runs = _tiny_runs(tmp_path)
    config, result = runs[INITIALISED]
    folder = job_dir(tmp_path, "train", result["key"])
    before = (folder / "curves.csv").read_text(), (folder / "conf.csv").read_text()
    checkpoints = sorted((folder / "checkpoints").glob("*.npz"))
    for path in (folder / "done.json", folder / "policy.npz", checkpoints[-1]):
        path.unlink()
    again = train_job(config.model_dump(), 0, str(tmp_path))
    after = (folder / "curves.csv").read_text(), (folder / "conf.csv").read_text()
    strip = [[line.rsplit(",", 1)[0] for line in text.splitlines()] for text in
             (before[0], after[0])]  # the last column of curves.csv is the wall time
    assert strip[0] == strip[1] and before[1] == after[1]
    assert again["final_success_rate"] == result["final_success_rate"]


@pytest.mark.slow
def test_reproduce_transfer_init_quick(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI end to end at quick scale, one seed, one worker (a few seconds)."""
    out = tmp_path / "ti"
    assert main(["reproduce", "transfer-init", "--quick", "--seeds", "1", "--out", str(out),
                 "--workers", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.startswith("3 job(s) run, 0 reused")
    for suffix in (".png", ".svg"):
        path = out / DEFAULT_READING / "transfer-init" / f"transfer-init-curves{suffix}"
        assert path.is_file() and path.stat().st_size > 1000, path
    report = (out / "REPORT.md").read_text()
    rows = [line for line in report.splitlines() if line.startswith("| transfer-init |")]
    assert len(rows) == 5
    assert any("jump-start" in row and "first test block" in row for row in rows)
    assert any("episodes to 80%" in row for row in rows)
    claim = next(row for row in rows if "beats learning from scratch early on" in row)
    assert "a good general navigation behaviour from scratch" in claim
    assert claim.endswith("| matches |") or claim.endswith("| differs |")
    assert "600 goal-directed episodes in `loop`" in report
    with open(out / DEFAULT_READING / "transfer-init" / "transfer-init.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["condition"] for r in table] == [SCRATCH, INITIALISED]
    assert table[1]["init_from"] and not table[0]["init_from"]
    configs = [json.loads(p.read_text()) for p in out.glob("runs/*/config.json")]
    assert sorted(c["world"] for c in configs) == ["loop", "loop", "office"]
