"""Sweeps of jobs through one ``concurrent.futures`` executor, resumable from their folder.

A *job* is a top-level picklable function of ``(config, seed, out)`` (a JSON-able dict, an
int, the sweep folder as a string) returning a small JSON-able dict. Its key is a stable hash
of ``(kind, config, seed)``; it writes everything under ``out/<folder of its kind>/<key>/``
atomically, and ``done.json`` (holding its result) last. A rerun with the same folder skips
every job whose ``done.json`` exists, so an interrupted sweep loses nothing that finished.
The jobs of ``rlpr-lab reproduce`` are in :mod:`repro.jobs`, the calibration's in
:mod:`repro.calibration.study_job`.

The executor is a local ``ProcessPoolExecutor`` or a Dask ``Client.get_executor()``; the jobs
only read and write files under ``out``, so with Dask the workers must see ``out`` at the same
path (one machine, or a shared file system). Every number comes from Generators seeded by the
job's config and seed, so both backends give the same results.
"""

from __future__ import annotations

import hashlib
import json
import math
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

from sim.atomic import atomic_write_bytes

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
    """The result of a finished job, or None if it has not finished or its file is broken
    (then the job runs again): not a JSON object, a number that is not finite, or a rate
    (``*_rate``) outside 0..1 (a hand-edited 7.5 was reported as 750 %)."""
    path = job_dir(out, kind, key) / "done.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    for name, value in data.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not math.isfinite(value) or (name.endswith("_rate") and not 0 <= value <= 1):
            return None
    return data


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
        result.failed[key] = f"{name}{first_line(error)}"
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


class JobError(RuntimeError):
    """A job failed; a plain message, so it pickles back from any worker."""


def first_line(error: Exception) -> str:
    """The first line of an error's message (empty when there is none)."""
    text = str(error)
    return text.splitlines()[0] if text else ""


