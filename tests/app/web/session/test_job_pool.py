"""The background job pool: bounded, FIFO, queued jobs know their place, cancel works."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator

import pytest

from app.web.session.job_pool import JobContext, JobPool, JobQueueFull

TIMEOUT = 10.0


@pytest.fixture
def pool() -> Iterator[JobPool]:
    pool = JobPool(max_workers=1, max_queued=3)
    yield pool
    pool.close()


def blocker(
    release: threading.Event, started: threading.Event | None = None
) -> Callable[[JobContext], str]:
    def job(ctx: JobContext) -> str:
        if started is not None:
            started.set()
        while not release.wait(0.01):
            ctx.raise_if_cancelled()
        return "released"

    return job


def test_one_worker_runs_one_job_and_the_rest_queue_in_order(pool: JobPool) -> None:
    release, started = threading.Event(), threading.Event()
    first = pool.submit("first", blocker(release, started), owner="a")
    assert started.wait(TIMEOUT)
    second = pool.submit("second", lambda ctx: 2, owner="b")
    third = pool.submit("third", lambda ctx: 3, owner="b")
    assert [first.info().position, second.info().position, third.info().position] == [0, 1, 2]
    assert [info.status for info in pool.jobs()] == ["running", "queued", "queued"]
    release.set()
    assert (first.result(TIMEOUT), second.result(TIMEOUT), third.result(TIMEOUT)) == (
        "released", 2, 3,
    )
    assert third.info().status == "done"
    assert third.info().position is None


def test_progress_is_reported(pool: JobPool) -> None:
    half = threading.Event()
    go_on = threading.Event()

    def job(ctx: JobContext) -> None:
        ctx.report(0.5, "halfway")
        half.set()
        go_on.wait(TIMEOUT)

    handle = pool.submit("progress", job)
    assert half.wait(TIMEOUT)
    info = handle.info()
    assert (info.progress, info.message) == (0.5, "halfway")
    go_on.set()
    handle.result(TIMEOUT)


def test_cancel_a_queued_job_and_a_running_one(pool: JobPool) -> None:
    release, started = threading.Event(), threading.Event()
    running = pool.submit("running", blocker(release, started))
    assert started.wait(TIMEOUT)
    queued = pool.submit("queued", lambda ctx: "never")
    assert queued.cancel()
    assert queued.info().status == "cancelled"
    running.cancel()
    with pytest.raises(Exception, match="cancelled"):
        running.result(TIMEOUT)
    assert running.info().status == "cancelled"


def test_a_failing_job_is_reported_and_the_worker_lives_on(pool: JobPool) -> None:
    def broken(ctx: JobContext) -> None:
        raise ValueError("bad episode count")

    failed = pool.submit("broken", broken)
    with pytest.raises(ValueError):
        failed.result(TIMEOUT)
    info = failed.info()
    assert info.status == "failed"
    assert info.error is not None and "bad episode count" in info.error
    assert pool.submit("after", lambda ctx: 7).result(TIMEOUT) == 7


def test_the_queue_is_bounded(pool: JobPool) -> None:
    release, started = threading.Event(), threading.Event()
    pool.submit("running", blocker(release, started))
    assert started.wait(TIMEOUT)
    for i in range(3):
        pool.submit(f"waiting {i}", lambda ctx: None)
    with pytest.raises(JobQueueFull):
        pool.submit("one too many", lambda ctx: None)
    release.set()


def test_cancel_owner_and_close(pool: JobPool) -> None:
    release, started = threading.Event(), threading.Event()
    mine = pool.submit("mine", blocker(release, started), owner="tab-1")
    assert started.wait(TIMEOUT)
    waiting = pool.submit("mine too", lambda ctx: None, owner="tab-1")
    other = pool.submit("other", lambda ctx: "kept", owner="tab-2")
    assert pool.cancel_owner("tab-1") == 2
    assert waiting.info().status == "cancelled"
    assert other.result(TIMEOUT) == "kept"
    assert mine.info().status == "cancelled"
    pool.close()
    with pytest.raises(RuntimeError):
        pool.submit("late", lambda ctx: None)


def test_at_most_max_workers_run_at_once() -> None:
    pool = JobPool(max_workers=2)
    lock = threading.Lock()
    running = 0
    peak = 0

    def job(ctx: JobContext) -> None:
        nonlocal running, peak
        with lock:
            running += 1
            peak = max(peak, running)
        threading.Event().wait(0.05)
        with lock:
            running -= 1

    try:
        handles = [pool.submit(f"job {i}", job) for i in range(8)]
        for handle in handles:
            handle.result(TIMEOUT)
    finally:
        pool.close()
    assert peak == 2
