"""A bounded pool for background jobs (training runs), so many tabs cannot swamp the machine.

At most ``max_workers`` jobs run at once (default: one per core); the rest wait in a FIFO
queue and know their place in it. A job is a function of a :class:`JobContext`, through
which it reports progress and sees a cancel request. Jobs run in threads, so the work they
do should release the GIL (numba ``nogil`` kernels); results stay in memory, nothing is
pickled.

    pool = JobPool(max_workers=2)
    job = pool.submit("train office", train, owner="tab-3")
    job.info().position   # 0 = running, 1 = next in line, ...
    job.result(timeout=60)
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict

from app.web.session.cores import unpin_this_thread

log = logging.getLogger(__name__)

T = TypeVar("T")
JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]
_FINISHED_KEPT = 100


class JobCancelled(Exception):
    """Raised inside a job by :meth:`JobContext.raise_if_cancelled`; the job ends as cancelled."""


class JobQueueFull(RuntimeError):
    """The pool's queue holds ``max_queued`` jobs already."""


class JobInfo(BaseModel):
    """A job as the API reports it."""

    model_config = ConfigDict(frozen=True)

    id: int
    name: str
    owner: str
    status: JobStatus
    position: int | None  # 0 = running, k = k-th in the queue, None = finished
    progress: float  # 0..1 as last reported
    message: str
    error: str | None


class JobContext:
    """Handed to a running job: report progress, check for a cancel request."""

    def __init__(self, job: Job[Any]) -> None:
        self._job = job

    @property
    def cancelled(self) -> bool:
        return self._job._cancel_requested.is_set()

    def raise_if_cancelled(self) -> None:
        if self.cancelled:
            raise JobCancelled(f"job {self._job.id} was cancelled")

    def report(self, progress: float, message: str = "") -> None:
        self._job._progress = min(max(float(progress), 0.0), 1.0)
        self._job._message = message


class Job(Generic[T]):
    """A handle on one submitted job."""

    def __init__(self, pool: JobPool, job_id: int, name: str, owner: str,
                 fn: Callable[[JobContext], T]) -> None:
        self.id = job_id
        self.name = name
        self.owner = owner
        self._pool = pool
        self._fn = fn
        self._future: Future[T] = Future()
        self._cancel_requested = threading.Event()
        self._progress = 0.0
        self._message = ""

    def info(self) -> JobInfo:
        return self._pool._info(self)

    def cancel(self) -> bool:
        """Drop a queued job, or ask a running one to stop (it checks ``ctx.cancelled``)."""
        self._cancel_requested.set()
        return self._pool._cancel_queued(self)

    def result(self, timeout: float | None = None) -> T:
        return self._future.result(timeout)

    def done(self) -> bool:
        return self._future.done()

    def _status(self) -> JobStatus:
        future = self._future
        if future.cancelled():
            return "cancelled"
        if future.done():
            error = future.exception()
            if isinstance(error, JobCancelled):
                return "cancelled"
            return "failed" if error is not None else "done"
        return "running" if future.running() else "queued"


class JobPool:
    """At most ``max_workers`` jobs at once, at most ``max_queued`` waiting."""

    def __init__(self, max_workers: int, *, max_queued: int = 64, first_id: int = 1,
                 id_step: int = 1) -> None:
        """Job ids are ``first_id, first_id + id_step, ...`` (several pools, one per worker
        process of ``rlpr-lab serve --workers``, never share one)."""
        if max_workers < 1:
            raise ValueError(f"max_workers: expected >= 1, got {max_workers}")
        self.max_workers = max_workers
        self.max_queued = max_queued
        self._ids = itertools.count(first_id, id_step)
        self._condition = threading.Condition()
        self._queue: deque[Job[Any]] = deque()
        self._running: list[Job[Any]] = []
        self._finished: deque[Job[Any]] = deque(maxlen=_FINISHED_KEPT)
        self._closed = False
        self._workers = [
            threading.Thread(target=self._work, name=f"job-worker-{i}", daemon=True)
            for i in range(max_workers)
        ]
        for worker in self._workers:
            worker.start()

    def submit(self, name: str, fn: Callable[[JobContext], T], *, owner: str = "") -> Job[T]:
        with self._condition:
            if self._closed:
                raise RuntimeError("the job pool is closed")
            if len(self._queue) >= self.max_queued:
                raise JobQueueFull(f"{len(self._queue)} jobs are waiting already")
            job: Job[T] = Job(self, next(self._ids), name, owner, fn)
            self._queue.append(job)
            self._condition.notify()
        return job

    def jobs(self) -> list[JobInfo]:
        """Running jobs, then queued ones in order, then the most recent finished ones."""
        with self._condition:
            everything = [*self._running, *self._queue, *reversed(self._finished)]
        return [job.info() for job in everything]

    def get(self, job_id: int) -> Job[Any] | None:
        with self._condition:
            for job in (*self._running, *self._queue, *self._finished):
                if job.id == job_id:
                    return job
        return None

    def cancel_owner(self, owner: str) -> int:
        """Cancel every unfinished job of ``owner`` (a closed session); returns how many."""
        with self._condition:
            mine = [j for j in (*self._running, *self._queue) if j.owner == owner]
        for job in mine:
            job.cancel()
        return len(mine)

    def close(self, timeout: float = 5.0) -> None:
        """Cancel queued jobs, ask running ones to stop, wait for the workers."""
        with self._condition:
            self._closed = True
            queued, self._queue = list(self._queue), deque()
            running = list(self._running)
            self._condition.notify_all()
        for job in queued:
            job._future.cancel()
        for job in running:
            job._cancel_requested.set()
        for worker in self._workers:
            worker.join(timeout)

    # --- internals ---------------------------------------------------------------------
    def _info(self, job: Job[Any]) -> JobInfo:
        with self._condition:
            if job in self._running:
                position: int | None = 0
            elif job in self._queue:
                position = self._queue.index(job) + 1
            else:
                position = None
        error = None
        if job._status() == "failed":
            error = repr(job._future.exception())
        return JobInfo(
            id=job.id, name=job.name, owner=job.owner, status=job._status(),
            position=position, progress=job._progress, message=job._message, error=error,
        )

    def _cancel_queued(self, job: Job[Any]) -> bool:
        with self._condition:
            if job not in self._queue:
                return False
            self._queue.remove(job)
            self._finished.append(job)
        job._future.cancel()
        return True

    def _work(self) -> None:
        while True:
            with self._condition:
                while not self._queue and not self._closed:
                    self._condition.wait()
                if self._closed:
                    return
                job = self._queue.popleft()
                if not job._future.set_running_or_notify_cancel():
                    continue
                self._running.append(job)
            unpin_this_thread()  # a training's kernels release the GIL: let it use every core
            try:
                job._future.set_result(job._fn(JobContext(job)))
            except JobCancelled as stopped:
                job._future.set_exception(stopped)
            except Exception as error:
                log.exception("job %s (%s) failed", job.id, job.name)
                job._future.set_exception(error)
            with self._condition:
                self._running.remove(job)
                self._finished.append(job)
