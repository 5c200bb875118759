"""Sweeps: the same numbers on a Dask LocalCluster and on the process pool; resuming; failures."""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

import pytest

from repro import QUICK, jobs_for, plans
from repro.experiment_worlds import TARGETS
from repro.jobs import train_job
from repro.sweep import Job, SweepError, job_dir, open_executor, run_sweep

TINY = replace(QUICK, name="tiny", episodes=300, checkpoints=3, conf_every=100, eval_runs=3,
               eval_steps=60)


def tiny_jobs() -> list[Job]:
    """2 training runs x 300 episodes (fig7's two GRLPR runs) and their 2 ad-hoc evaluations
    in loop."""
    jobs = [j for j in jobs_for([plans(TINY)["fig7"]], TINY, [0])
            if j.kind == "train" or j.config["world"] == "loop"]
    assert sorted(j.kind for j in jobs) == ["eval", "eval", "train", "train"]
    return jobs


def _curves(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(f)]


def _numbers(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("seconds", "steps_per_s")}


def outputs(out: Path, jobs: list[Job]) -> dict[str, object]:
    """Everything a sweep computed, without the wall times."""
    found: dict[str, object] = {}
    for job in jobs:
        folder = job_dir(out, job.kind, job.key)
        done = json.loads((folder / "done.json").read_text())
        found[f"{job.key}/done"] = _numbers(done)
        if job.kind == "train":
            found[f"{job.key}/curves"] = _curves(folder / "curves.csv")
            found[f"{job.key}/conf"] = (folder / "conf.csv").read_text()
            found[f"{job.key}/checkpoints"] = sorted(
                p.name for p in (folder / "checkpoints").glob("*.npz"))
    return found


@pytest.mark.slow
def test_dask_local_cluster_gives_the_process_pool_numbers(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    jobs = tiny_jobs()
    with open_executor(workers=1) as pool:
        local = run_sweep(jobs, tmp_path / "pool", pool, progress=False)
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=None, host="127.0.0.1") as cluster, \
            Client(cluster) as client:
        remote = run_sweep(jobs, tmp_path / "dask", client.get_executor(), progress=False)
    assert sorted(local.ran) == sorted(remote.ran) == sorted(j.key for j in jobs)
    assert outputs(tmp_path / "pool", jobs) == outputs(tmp_path / "dask", jobs)
    train = [j for j in jobs if j.kind == "train"]
    assert local.results[train[0].key]["episodes"] == 300
    # the two configs really differ (perfect lines vs rho = 10), so equality is not trivial
    assert outputs(tmp_path / "pool", jobs)[f"{train[0].key}/curves"] != \
        outputs(tmp_path / "pool", jobs)[f"{train[1].key}/curves"]


@pytest.mark.slow
def test_reproduce_command_on_a_dask_scheduler(tmp_path: Path) -> None:
    """``rlpr-lab reproduce fig7 --quick --dask tcp://...`` runs on a running scheduler."""
    from distributed import LocalCluster

    from app.cli import main

    with LocalCluster(n_workers=1, processes=True, threads_per_worker=1,
                      dashboard_address=None, host="127.0.0.1") as cluster:
        code = main(["reproduce", "fig7", "--quick", "--seeds", "1", "--out", str(tmp_path),
                     "--dask", cluster.scheduler_address, "--quiet"])
    assert code == 0
    report = (tmp_path / "REPORT.md").read_text()
    assert "| fig7 | rho = 10-trained keeps more clearance" in report
    assert len(list((tmp_path / "runs").glob("*/done.json"))) == 2
    assert len(list((tmp_path / "evals").glob("*/done.json"))) == 2 * len(TARGETS)


def test_resume_redoes_only_the_unfinished(tmp_path: Path) -> None:
    jobs = tiny_jobs()
    with open_executor(workers=1) as pool:
        first = run_sweep(jobs, tmp_path, pool, progress=False)
        before = outputs(tmp_path, jobs)
        again = run_sweep(jobs, tmp_path, pool, progress=False)
        assert again.ran == [] and sorted(again.skipped) == sorted(first.ran)
        evals = [j for j in jobs if j.kind == "eval"]
        (job_dir(tmp_path, "eval", evals[0].key) / "done.json").unlink()
        third = run_sweep(jobs, tmp_path, pool, progress=False)
    assert third.ran == [evals[0].key]
    assert outputs(tmp_path, jobs) == before


def test_interrupted_run_continues_from_its_checkpoint(tmp_path: Path) -> None:
    """A run killed after a checkpoint (no done.json, no final files) ends with the same numbers."""
    job = next(j for j in tiny_jobs() if j.kind == "train")
    folder = job_dir(tmp_path, "train", job.key)
    train_job(job.config, job.seed, str(tmp_path))
    before = outputs(tmp_path, [job])
    checkpoints = sorted((folder / "checkpoints").glob("*.npz"))
    assert len(checkpoints) == 3
    for path in (folder / "done.json", folder / "policy.npz", checkpoints[-1]):
        path.unlink()
    result = train_job(job.config, job.seed, str(tmp_path))
    assert result["episodes"] == 300
    assert outputs(tmp_path, [job]) == before


def test_a_failing_job_keeps_the_others_and_blocks_its_dependents(tmp_path: Path) -> None:
    jobs = tiny_jobs()
    broken = next(j for j in jobs if j.kind == "train")
    bad = Job("train", train_job, {**broken.config, "world": "no-such-world"}, broken.seed,
              label="broken")
    dependent = Job("eval", jobs[-1].function, {**jobs[-1].config, "source": bad.key},
                    jobs[-1].seed, depends=(bad.key,), label="depends on broken")
    good = [j for j in jobs if j.kind == "train"][1]
    with open_executor(workers=1) as pool, pytest.raises(SweepError) as caught:
        run_sweep([bad, dependent, good], tmp_path, pool, progress=False)
    result = caught.value.result
    assert list(result.results) == [good.key]
    assert set(result.failed) == {bad.key, dependent.key}
    assert "not run" in result.failed[dependent.key]
    assert (job_dir(tmp_path, "train", good.key) / "done.json").is_file()
    assert not (job_dir(tmp_path, "train", bad.key) / "done.json").exists()
