"""Sweeps of runs through one ``concurrent.futures`` executor, resumable from their folder.

A *job* is a top-level picklable function of ``(config, seed, out)`` (a JSON-able dict, an
int, the sweep folder as a string) returning a small JSON-able dict. Its key is a stable hash
of ``(kind, config, seed)``; it writes everything under ``out/runs/<key>/`` (training) or
``out/evals/<key>/`` (evaluation) atomically, and ``done.json`` (holding its result) last. A
rerun with the same folder skips every job whose ``done.json`` exists, so an interrupted sweep
loses nothing that finished.

Two kinds of jobs (``rlpr/experiments.py`` builds them):

- ``train``: one training run (``rlpr.training``) in ``out/runs/<key>/``: ``config.json``,
  ``curves.csv``, ``conf.csv`` (Conf(pi') of the Eq. (5) and Eq. (2) transfers of the table
  during training), ``checkpoints/policy-<episodes>.npz``, ``policy.npz``, ``summary.json``.
  An interrupted run continues from its latest checkpoint (same numbers, ``rlpr.runs``).
  With ``init_from`` (the key of another training job, which it depends on) unseen
  observations start at the Eq. (5) transfer Q'(o', a) of that run's final policy
  (``transferred.npz``; Section 5.2, end).
- ``eval``: one evaluation (``rlpr.evaluation``) of a checkpoint of a finished run, as it is
  (ad-hoc transfer) or transferred by Eq. (5) / Eq. (2), in ``out/evals/<key>/``:
  ``result.json`` and, if asked, ``trajectories.{json,png,svg}``. It depends on its run.

The executor is a local ``ProcessPoolExecutor`` or a Dask ``Client.get_executor()``; the jobs
only read and write files under ``out``, so with Dask the workers must see ``out`` at the same
path (one machine, or a shared file system). Every number comes from Generators seeded by the
job's config and seed, so both backends give the same results.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, model_serializer

from sim.atomic import atomic_write_bytes

TARGET_WORLD = "floor"  # [choice] the unknown world of Figs. 7 and 8
METHODS = {"adhoc": "ad-hoc GRLPR", "vote": "Eq. (5)", "weighted": "Eq. (2)"}
JobFunction = Callable[[dict[str, Any], int, str], dict[str, Any]]


def job_key(kind: str, config: dict[str, Any], seed: int) -> str:
    """A stable 16-hex-digit hash of the job's kind, full config and seed."""
    text = json.dumps({"kind": kind, "config": config, "seed": seed}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


FOLDERS = {"train": "runs", "eval": "evals", "cal": "jobs"}


def job_dir(out: str | Path, kind: str, key: str) -> Path:
    """``out/runs/<key>`` for a training job, ``out/evals/<key>`` for an evaluation."""
    return Path(out) / FOLDERS.get(kind, f"{kind}s") / key


def write_json(path: Path, data: Any) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def read_done(out: str | Path, kind: str, key: str) -> dict[str, Any] | None:
    """The result of a finished job, or None if it has not finished (or its file is broken)."""
    path = job_dir(out, kind, key) / "done.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


@dataclass(frozen=True)
class Job:
    """One unit of work of a sweep."""

    kind: str  # "train" or "eval": the folder out/runs/<key>/ or out/evals/<key>/
    function: JobFunction  # top-level, picklable
    config: dict[str, Any]
    seed: int
    cost: float = 1.0  # expected core-seconds, for the progress bar's ETA
    depends: tuple[str, ...] = ()  # keys of jobs that must be done first
    label: str = ""

    @property
    def key(self) -> str:
        return job_key(self.kind, self.config, self.seed)


@dataclass
class SweepResult:
    """What a sweep did: results by key, which jobs ran now, which failed, wall time."""

    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0


class SweepError(RuntimeError):
    """Some jobs failed; ``result`` holds everything that did finish."""

    def __init__(self, result: SweepResult) -> None:
        self.result = result
        lines = [f"{key}: {message}" for key, message in sorted(result.failed.items())]
        super().__init__(f"{len(result.failed)} job(s) failed:\n" + "\n".join(lines))


@contextmanager
def open_executor(workers: int | None = None, dask: str | None = None) -> Iterator[Executor]:
    """A process pool of ``workers`` (default: all cores) or the executor of a Dask cluster."""
    if dask:
        from distributed import Client

        client = Client(dask)
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    context = multiprocessing.get_context("spawn")  # no fork of a process with threads
    pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=context)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _unique(jobs: Sequence[Job]) -> dict[str, Job]:
    unique: dict[str, Job] = {}
    for job in jobs:
        unique.setdefault(job.key, job)
    missing = {d for job in unique.values() for d in job.depends} - set(unique)
    if missing:
        raise ValueError(f"jobs depend on keys that are not in the sweep: {sorted(missing)}")
    return unique


def run_sweep(jobs: Sequence[Job], out: str | Path, executor: Executor,
              progress: bool = True) -> SweepResult:
    """Run every job not yet done in ``out``, dependencies first, as many at once as it can.

    Raises :class:`SweepError` after the others finished if any job failed (the jobs that
    depend on a failed one are not run). One tqdm bar on stderr counts expected cost.
    """
    start = time.perf_counter()
    todo = _unique(jobs)
    result = SweepResult()
    for key, job in list(todo.items()):
        done = read_done(out, job.kind, key)
        if done is not None:
            result.results[key] = done
            result.skipped.append(key)
            del todo[key]
    bar = _bar(todo, result, jobs, progress)
    running: dict[Future[dict[str, Any]], str] = {}
    try:
        while todo or running:
            _submit_ready(todo, running, result, executor, out)
            if not running:
                break  # what is left depends on failed jobs
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for future in finished:
                key = running.pop(future)
                job = todo.pop(key)
                _collect(future, key, result)
                if bar is not None:
                    bar.update(max(0.0, min(job.cost, bar.total - bar.n)))
                    bar.set_postfix_str(f"{len(result.results)}/{len(_unique(jobs))} jobs",
                                        refresh=False)
    except BaseException:
        for future in running:
            future.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
    for key, job in todo.items():
        result.failed.setdefault(key, f"not run: depends on a failed job ({job.label})")
    result.seconds = time.perf_counter() - start
    if result.failed:
        raise SweepError(result)
    return result


def _submit_ready(todo: dict[str, Job], running: dict[Future[dict[str, Any]], str],
                  result: SweepResult, executor: Executor, out: str | Path) -> None:
    busy = set(running.values())
    for key, job in todo.items():
        if key in busy or not all(d in result.results for d in job.depends):
            continue
        if any(d in result.failed for d in job.depends):
            continue
        running[executor.submit(job.function, job.config, job.seed, str(out))] = key


def _collect(future: Future[dict[str, Any]], key: str, result: SweepResult) -> None:
    try:
        value = future.result()
    except Exception as error:  # a failed job must not lose the others' results
        name = "" if isinstance(error, JobError) else f"{type(error).__name__}: "
        result.failed[key] = f"{name}{_first_line(error)}"
        return
    result.results[key] = value
    result.ran.append(key)


def _bar(todo: dict[str, Job], result: SweepResult, jobs: Sequence[Job], progress: bool) -> Any:
    if not progress:
        return None
    from tqdm import tqdm

    done_cost = sum(job.cost for job in _unique(jobs).values() if job.key in result.results)
    total = done_cost + sum(job.cost for job in todo.values())
    bar = tqdm(total=total, initial=done_cost, file=sys.stderr,
               desc="reproduce", unit="cost", dynamic_ncols=True, smoothing=0.05,
               bar_format="{l_bar}{bar}| {percentage:3.0f}% [{elapsed}<{remaining}{postfix}]")
    bar.set_postfix_str(f"{len(result.results)}/{len(_unique(jobs))} jobs", refresh=True)
    return bar


def finish_job(folder: Path, result: dict[str, Any]) -> dict[str, Any]:
    """Write ``done.json`` last: from now on the job counts as finished."""
    write_json(folder / "done.json", result)
    return result


# --- the two kinds of jobs --------------------------------------------------------------------


class RunConfig(BaseModel):
    """The config of one training job (the seed is passed beside it)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    world: str = Field("office", description="[paper] Training world (Fig. 1).")
    train: dict[str, Any] = Field(description="TrainConfig fields except the seed.")
    checkpoints: int = Field(5, ge=1, le=100, description="Evenly spaced checkpoints.")
    conf_every: int = Field(1_000, ge=1, description="Episodes between Conf(pi') rows.")
    init_from: str | None = Field(
        None, description="Key of a finished training job whose final policy, transferred by "
        "Eq. (5), initialises unseen observations (Section 5.2, end); None: learn from scratch.")

    @model_serializer(mode="wrap")
    def _without_unset_init(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``init_from`` is in the dump (and the key) only when set: older keys stay the same."""
        data: dict[str, Any] = handler(self)
        if data.get("init_from") is None:
            data.pop("init_from", None)
        return data


class EvalJobConfig(BaseModel):
    """The config of one evaluation job of a finished run's checkpoint."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    source: str = Field(description="Key of the training job.")
    checkpoint: int = Field(ge=1, description="Episodes of the checkpoint.")
    method: str = Field(description="adhoc: the policy as it is; vote: Eq. (5); weighted: Eq. (2).")
    world: str = TARGET_WORLD
    rho: int | None = Field(None, description="Line noise in the target world (None: perfect).")
    runs: int = 32
    steps: int = 1_000
    trajectories: bool = False


def checkpoint_episodes(episodes: int, test_every: int, count: int) -> list[int]:
    """``count`` evenly spaced checkpoints, at test-block ends, the last at ``episodes``."""
    marks = set()
    for i in range(1, count + 1):
        blocks = -(-episodes * i // (count * test_every))  # ceil
        marks.add(min(episodes, blocks * test_every))
    return sorted(marks)


class JobError(RuntimeError):
    """A job failed; a plain message, so it pickles back from any worker."""


def train_job(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    """One training run into ``out/runs/<key>/``; resumes from its latest checkpoint."""
    try:
        return _train(config, seed, out)
    except Exception as error:  # e.g. WorldError, whose constructor does not unpickle
        raise JobError(f"{type(error).__name__}: {_first_line(error)}") from None


def eval_job(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    """Evaluate a checkpoint of a finished run in the target world (``out/evals/<key>/``)."""
    try:
        return _evaluate(config, seed, out)
    except Exception as error:
        raise JobError(f"{type(error).__name__}: {_first_line(error)}") from None


def _first_line(error: Exception) -> str:
    text = str(error)
    return text.splitlines()[0] if text else ""


def _train(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    from rlpr import runs
    from rlpr.policy import save_policy
    from rlpr.training import TrainConfig, TrainState, new_state, run_training, summary
    from sim.loading import load_world

    key = job_key("train", config, seed)
    done = read_done(out, "train", key)
    if done is not None:
        return done
    spec = RunConfig.model_validate(config)
    folder = job_dir(out, "train", key)
    state = new_state(TrainConfig.model_validate({**spec.train, "seed": seed}),
                      load_world(spec.world))
    conf_rows: list[dict[str, Any]] = []
    latest = runs.latest_checkpoint(folder)
    if latest is not None:
        runs.restore_state(state, latest, folder / "curves.csv")
        conf_rows = [r for r in read_conf(folder / "conf.csv")
                     if r["episode"] <= state.episodes_done]
    init: dict[str, Any] = {}
    if spec.init_from is not None:
        init = initialise_from_run(state, out, spec.init_from, folder, resumed=latest is not None)
    write_json(folder / "config.json", {"key": key, "seed": seed, "run": config,
                                        "world": spec.world})
    marks = set(checkpoint_episodes(state.config.episodes, state.config.test_every,
                                    spec.checkpoints))

    def on_block(state: TrainState, block: Any) -> None:
        if block.episode % spec.conf_every == 0 or block.episode in marks:
            conf_rows.append(conf_row(state))
        if block.episode in marks:
            runs.save_checkpoint(folder, state)
            write_conf(folder / "conf.csv", conf_rows)

    run_training(state, on_block=on_block)
    save_policy(folder / "policy.npz", state.table, runs.policy_meta(state))
    runs.write_curves(folder, state)
    write_conf(folder / "conf.csv", conf_rows)
    result = {"key": key, "kind": "train", "seed": seed, **summary(state),
              "conf_vote": conf_rows[-1]["conf_vote"] if conf_rows else 0.0,
              "checkpoints": sorted(marks), **init}
    write_json(folder / "summary.json", result)
    return finish_job(folder, result)


def initialise_from_run(state: Any, out: str, source: str, folder: Path,
                        resumed: bool) -> dict[str, Any]:
    """Start unseen observations of ``state`` at Q'(o', a), the Eq. (5) transfer of the final
    policy of the training job ``source`` (Section 5.2, end); writes ``transferred.npz``.

    Tabular: a new row starts at Q'(o', a) (``table.init``; not in checkpoints, so set again
    on resume). GRLPR: the coarse tiling starts at Q' once (on resume it holds learned values).
    """
    from rlpr.policy import Policy, load_policy
    from rlpr.training import initialise_from_transfer
    from rlpr.transfer import policy_confidence, save_transferred, vote_transfer

    path = job_dir(out, "train", source) / "policy.npz"
    loaded = load_policy(path)
    learned = Policy(loaded.table, loaded.meta)
    _, codes, _ = learned.rows()
    q_prime = vote_transfer(codes, learned.effective_q(), loaded.table.coarse.shape[0])
    initialise_from_transfer(state, q_prime.q, resumed=resumed, source=str(path))
    conf = policy_confidence(q_prime.q)
    save_transferred(folder / "transferred.npz", q_prime,
                     {"method": "vote", "source": source, "variant": loaded.variant,
                      "num_actions": q_prime.num_actions, "conf": conf})
    return {"init_from": source, "init_conf": conf,
            "init_codes_with_data": int(q_prime.has_data.any(axis=1).sum())}


CONF_FIELDS = ("episode", "conf_vote", "conf_weighted", "codes_with_data", "observations")


def conf_row(state: Any) -> dict[str, Any]:
    """Conf(pi') (Eq. 4) of the Eq. (5) and Eq. (2) transfers of the current table."""
    from rlpr.policy import Policy
    from rlpr.transfer import policy_confidence, vote_transfer, weighted_transfer

    policy = Policy(state.table, {"grlpr": state.config.learn.grlpr})
    _, codes, _ = policy.rows()
    q = policy.effective_q()
    num_codes = state.table.coarse.shape[0]
    vote = vote_transfer(codes, q, num_codes)
    weighted = weighted_transfer(codes, q, num_codes)
    return {"episode": state.episodes_done, "conf_vote": policy_confidence(vote.q),
            "conf_weighted": policy_confidence(weighted.q),
            "codes_with_data": int(vote.has_data.any(axis=1).sum()),
            "observations": int(codes.shape[0])}


def write_conf(path: Path, rows: list[dict[str, Any]]) -> None:
    from sim.atomic import atomic_write_bytes

    lines = [",".join(CONF_FIELDS)]
    lines += [",".join(repr(row[f]) for f in CONF_FIELDS) for row in rows]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def read_conf(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    lines = path.read_text().splitlines()
    rows = []
    for line in lines[1:]:
        values = line.split(",")
        row: dict[str, Any] = dict(zip(CONF_FIELDS, values, strict=True))
        rows.append({k: float(v) if k.startswith("conf") else int(v) for k, v in row.items()})
    return rows


def _evaluate(config: dict[str, Any], seed: int, out: str) -> dict[str, Any]:
    from rlpr.evaluation import EvalConfig, evaluate, load_any_policy_with_meta, near_depth_of
    from sim.config import SimConfig
    from sim.loading import load_world

    key = job_key("eval", config, seed)
    done = read_done(out, "eval", key)
    if done is not None:
        return done
    spec = EvalJobConfig.model_validate(config)
    folder = job_dir(out, "eval", key)
    checkpoints = job_dir(out, "train", spec.source) / "checkpoints"
    source = checkpoints / f"policy-{spec.checkpoint:07d}.npz"
    start = time.perf_counter()
    policy, meta = load_any_policy_with_meta(source)
    conf = None
    if spec.method != "adhoc":
        policy, conf = _transferred(policy, meta, spec.method)
    sim = SimConfig.model_validate({**meta["train_config"]["sim"], "rho": spec.rho,
                                    "prolongation": 0.0, "sigma": 1.0})
    world = load_world(spec.world)
    evaluation = evaluate(policy, world, sim, EvalConfig(mode="wander", runs=spec.runs,
                                                         steps=spec.steps, seed=seed),
                          near_depth_of(meta))
    result = {"key": key, "kind": "eval", "seed": seed, "source": spec.source,
              "checkpoint": spec.checkpoint, "method": spec.method, "rho": spec.rho,
              "conf": conf, **evaluation.summary()}
    if spec.trajectories:
        _write_trajectories(folder, evaluation, world, spec, result)
    result["seconds"] = round(time.perf_counter() - start, 3)
    write_json(folder / "result.json", result)
    return finish_job(folder, result)


def _transferred(policy: Any, meta: dict[str, Any], method: str) -> tuple[Any, float]:
    """Eq. (5) or Eq. (2) of a learned policy, as a psi_r-only policy for the evaluation."""
    from rlpr.evaluation import LoadedPolicy
    from rlpr.policy import Policy
    from rlpr.qtable import new_table
    from rlpr.transfer import policy_confidence, vote_transfer, weighted_transfer

    learned = Policy(policy.table, {**meta, "variant": policy.variant})
    _, codes, _ = learned.rows()
    transfer = vote_transfer if method == "vote" else weighted_transfer
    q_prime = transfer(codes, learned.effective_q(), policy.table.coarse.shape[0])
    table = new_table(policy.table.keys.shape[1], q_prime.num_actions, q_prime.num_codes, rows=16)
    table.init[:] = q_prime.q  # every observation is unseen: Q = Q'(psi_r, a)
    return LoadedPolicy(table, False, policy.variant, "rlpr-only"), policy_confidence(q_prime.q)


def _write_trajectories(folder: Path, evaluation: Any, world: Any, spec: EvalJobConfig,
                        result: dict[str, Any]) -> None:
    from rlpr.trajectories import plot_trajectories, save_trajectories_json

    noise = "perfect lines" if spec.rho is None else f"rho = {spec.rho}"
    label = f"{METHODS[spec.method]}, checkpoint {spec.checkpoint} episodes"
    title = (f"{world.name}, wander, {noise}: {label}\n{spec.runs} runs, collisions "
             f"{result['collision_rate']:.0%}, mean clearance {result['mean_clearance']:.2f} m")
    save_trajectories_json(folder / "trajectories.json", evaluation, world, label)
    for suffix in (".png", ".svg"):
        plot_trajectories(folder / f"trajectories{suffix}", evaluation, world, title)
