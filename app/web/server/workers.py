"""``rlpr-lab serve --workers N``: the front process and its N worker processes.

The front listens on the one public port and runs the same FastAPI app as a single process
(landing page, static files, viewer page, REST API, docs; worlds, policies and runs straight
from the one data folder). What a single process keeps in memory lives in the workers
(:mod:`app.web.server.worker`), each a process of its own with its own viser server, session hub,
frame clock and job pool; a worker's sessions are ``tab-<worker>-<client>``.

* **A tab stays on its worker.** The viewer websocket is relayed to the viser port of the
  worker with the fewest open tabs, chosen when the tab connects, for the whole life of the
  connection (viser makes a reconnecting tab a new client, with a new session, anyway).
* **REST as with one process.** ``/api/sessions`` lists every worker's sessions; a command
  goes to the worker its id names; ``/api/jobs`` lists every worker's jobs (ids are unique:
  worker ``k`` of ``N`` numbers its jobs ``k+1, k+1+N, ...``). The handlers are the single
  process's: :class:`WorkerHub` and :class:`WorkerJobs` stand in for the hub and the pool.
* **One data folder.** Front and workers open the same folder; every write is atomic (temp
  file, fsync, rename) and check-then-write steps hold a lock on the folder that works across
  processes (:class:`app.storage.Storage`). A world saved in one worker's editor is offered in
  every worker's dropdowns.
* Each worker runs at most ``max_jobs // N`` (at least 1) background trainings and
  ``ceil(max_sessions / N)`` tabs.
* **A worker that ends unasked is started again** (a crash, the kernel's OOM killer), at most
  :data:`MAX_RESTARTS` times. Its tabs lose their sessions either way; viser's page reconnects
  by itself, and a reconnecting tab is routed like a new one, to the worker with the fewest
  tabs. The new process's sessions are ``tab-<worker>-r<generation>-<client>`` and its job ids
  start :data:`JOB_ID_SPAN` further on, so no id of the ended one is reused.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import math
import re
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import Future
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any

from app.web.server.settings import WebSettings
from app.web.server.viewer import Upstream
from app.web.session.inbox import Command
from app.web.session.job_pool import JobInfo
from app.web.session.session_state import SessionState

log = logging.getLogger(__name__)
START_TIMEOUT = 120.0
CALL_TIMEOUT = 15.0
_WORKER_OF = re.compile(r"tab-(\d+)-(?:r\d+-)?\d+")
MAX_RESTARTS = 3
"""How often one worker is started again after ending unasked; after that it stays stopped
and the other workers take its share of the tabs (a worker that keeps dying is not looped)."""
JOB_ID_SPAN = 1_000_000
"""Job ids a worker's generation may use before the next generation's start."""


def tab_prefix(index: int, generation: int) -> str:
    """The session ids of worker ``index``'s ``generation``-th process start with this."""
    return f"tab-{index}-" if generation == 0 else f"tab-{index}-r{generation}-"


def first_job_id(index: int, count: int, generation: int) -> int:
    """Worker ``index`` of ``count`` numbers its jobs from here, one ``count`` apart."""
    return index + 1 + generation * count * JOB_ID_SPAN


class WorkerGone(RuntimeError):
    """The worker process has ended."""


@dataclass
class Worker:
    """The front's handle on one worker process."""

    index: int
    process: subprocess.Popen[bytes]
    conn: Connection
    generation: int = 0  # 0 for the first process, k after the k-th restart
    upstream: Upstream = field(default_factory=lambda: Upstream(0))  # its viser server, once ready
    tabs: int = 0  # viewer websockets relayed to it now
    alive: bool = True
    _ids: Iterator[int] = field(default_factory=lambda: itertools.count(1))
    _pending: dict[int, Future[Any]] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def call_async(self, name: str, *args: Any) -> Future[Any]:
        future: Future[Any] = Future()
        with self._lock:
            if not self.alive:
                future.set_exception(WorkerGone(f"worker {self.index} has ended"))
                return future
            request_id = next(self._ids)
            self._pending[request_id] = future
            self.conn.send((request_id, name, args))
        return future

    def call(self, name: str, *args: Any, timeout: float = CALL_TIMEOUT) -> Any:
        return self.call_async(name, *args).result(timeout)

    def resolve(self, request_id: int, status: str, value: Any) -> None:
        with self._lock:
            future = self._pending.pop(request_id, None)
        if future is None:
            return
        if status == "ok":
            future.set_result(value)
        elif status == "cancelled":
            future.cancel()
        elif status == "missing":
            future.set_result(None)
        elif status == "timeout":
            future.set_exception(TimeoutError(f"worker {self.index}: the session did not answer"))
        else:
            future.set_exception(RuntimeError(f"worker {self.index}: {value}"))

    def gone(self) -> None:
        with self._lock:
            self.alive = False
            pending, self._pending = list(self._pending.values()), {}
        for future in pending:
            future.set_exception(WorkerGone(f"worker {self.index} has ended"))


class RemoteSession:
    """A session in a worker, as the REST handlers use one (``state``, ``send``)."""

    def __init__(self, worker: Worker, state: SessionState) -> None:
        self.id = state.id
        self._worker = worker
        self._state = state

    @property
    def state(self) -> SessionState:
        return self._state

    def send(self, command: Command) -> Future[SessionState]:
        answer: Future[SessionState] = Future()
        call = self._worker.call_async("command", self.id, command)

        def relay(done: Future[Any]) -> None:
            if done.cancelled():
                answer.cancel()
            elif done.exception() is not None:
                answer.set_exception(done.exception())
            elif done.result() is None:  # closed meanwhile
                answer.cancel()
            else:
                answer.set_result(done.result())

        call.add_done_callback(relay)
        return answer


class WorkerPool:
    """Starts, routes to, and stops the workers."""

    def __init__(self, settings: WebSettings) -> None:
        self._count = count = settings.workers
        self._settings = settings.model_copy(update={
            "max_jobs": max(1, settings.max_jobs // count),
            "max_sessions": math.ceil(settings.max_sessions / count), "workers": 1})
        self._route_lock = threading.Lock()
        self._closing = False  # set by close(): a worker ending then is not an error
        self.workers: list[Worker] = [self._spawn(index, 0) for index in range(count)]
        try:
            for worker in self.workers:
                self._wait_ready(worker)
        except RuntimeError:
            self.close()
            raise
        for worker in self.workers:
            self._start_reader(worker)

    def _spawn(self, index: int, generation: int) -> Worker:
        # a fresh interpreter (never a fork of this threaded one), its end of a socket pair
        # as the pipe; it ends when the pipe closes, so also when this process dies. Its own
        # session: Ctrl+C at the terminal (SIGINT to the foreground process group) reaches
        # this process only, which then stops the workers in order (close()), instead of
        # every worker dying at once with a KeyboardInterrupt traceback.
        mine, theirs = socket.socketpair()
        process = subprocess.Popen(
            [sys.executable, "-m", "app.web.server.worker", str(theirs.fileno()), str(index),
             str(self._count), str(generation)], pass_fds=[theirs.fileno()],
            start_new_session=True)
        theirs.close()
        conn = Connection(mine.detach())
        conn.send(self._settings)
        return Worker(index, process, conn, generation=generation)

    def _start_reader(self, worker: Worker) -> None:
        threading.Thread(target=self._read, args=(worker,), daemon=True,
                         name=f"worker-{worker.index}-reader").start()

    @staticmethod
    def _wait_ready(worker: Worker) -> None:
        if not worker.conn.poll(START_TIMEOUT):
            raise RuntimeError(f"worker {worker.index} did not start in {START_TIMEOUT:.0f} s")
        try:
            _, kind, (port, key) = worker.conn.recv()
        except EOFError:
            raise RuntimeError(f"worker {worker.index} ended while starting "
                               "(its error is printed above)") from None
        assert kind == "ready", kind
        worker.upstream = Upstream(port, key)

    @property
    def restarts(self) -> int:
        """Workers started again after ending unasked, so far."""
        return sum(worker.generation for worker in self.workers)

    @property
    def running(self) -> int:
        """The workers serving now (fewer than ``--workers`` while one is being started
        again, or after one has ended for good)."""
        return sum(1 for worker in self.workers if worker.alive)

    def _read(self, worker: Worker) -> None:
        while True:
            try:
                request_id, status, value = worker.conn.recv()
            except (EOFError, OSError):
                break
            if request_id is None:
                self._event(worker, status, value)
            else:
                worker.resolve(request_id, status, value)
        unasked = worker.alive and not self._closing
        worker.gone()
        if unasked:
            log.error("worker %d ended (exit code %s); its tabs are disconnected and "
                      "reconnect to the other workers", worker.index, worker.process.wait())
            self._restart(worker)

    def _restart(self, ended: Worker) -> None:
        """Start the worker that ``ended`` again, in its place (in its reader's thread)."""
        if ended.generation >= MAX_RESTARTS:
            log.error("worker %d has ended %d times: it is left stopped, and the other workers "
                      "serve every tab", ended.index, ended.generation + 1)
            return
        ended.conn.close()
        try:
            worker = self._spawn(ended.index, ended.generation + 1)
        except OSError as error:
            log.error("worker %d could not be started again: %s", ended.index, error)
            return
        try:
            self._wait_ready(worker)
        except RuntimeError as error:
            log.error("worker %d could not be started again: %s", ended.index, error)
            worker.process.kill()
            worker.process.wait()
            worker.conn.close()
            return
        with self._route_lock:
            closing = self._closing
            if not closing:
                self.workers[ended.index] = worker
        if closing:  # close() began meanwhile: it no longer sees this one
            self._ask_to_stop(worker, 15.0)
            self._reap(worker, 15.0)
            return
        log.warning("worker %d started again", ended.index)
        self._start_reader(worker)

    def _event(self, source: Worker, kind: str, value: Any) -> None:
        if kind == "worlds_saved":
            for worker in self.workers:
                if worker is not source and worker.alive:
                    worker.call_async("refresh_worlds", value)

    @contextlib.contextmanager
    def route(self) -> Iterator[Upstream]:
        """The viser server of the worker with the fewest open tabs, held for the block."""
        with self._route_lock:
            living = [w for w in self.workers if w.alive]
            if not living:
                raise WorkerGone("no worker is running")
            worker = min(living, key=lambda w: (w.tabs, w.index))
            worker.tabs += 1
        try:
            yield worker.upstream
        finally:
            with self._route_lock:
                worker.tabs -= 1

    def worker_of(self, session_id: str) -> Worker | None:
        match = _WORKER_OF.fullmatch(session_id)
        if match is None or int(match.group(1)) >= len(self.workers):
            return None
        return self.workers[int(match.group(1))]

    def close(self, timeout: float = 15.0) -> None:
        with self._route_lock:
            self._closing = True
            workers = list(self.workers)
        for worker in workers:  # all asked first, so that they stop side by side
            self._ask_to_stop(worker, timeout)
        for worker in workers:
            self._reap(worker, timeout)

    @staticmethod
    def _ask_to_stop(worker: Worker, timeout: float) -> None:
        if worker.alive:
            with contextlib.suppress(Exception):
                worker.call("stop", timeout=timeout)
            worker.alive = False

    @staticmethod
    def _reap(worker: Worker, timeout: float) -> None:
        try:
            worker.process.wait(timeout)
        except subprocess.TimeoutExpired:
            worker.process.terminate()
            worker.process.wait(5)
        worker.conn.close()


class WorkerHub:
    """The session registry across workers (what the REST handlers ask)."""

    def __init__(self, pool: WorkerPool) -> None:
        self._pool = pool

    def sessions(self) -> list[RemoteSession]:
        calls = [(w, w.call_async("sessions")) for w in self._pool.workers if w.alive]
        found: list[RemoteSession] = []
        for worker, call in calls:
            with contextlib.suppress(WorkerGone):
                found += [RemoteSession(worker, state) for state in call.result(CALL_TIMEOUT)]
        return found

    def get(self, session_id: str) -> RemoteSession | None:
        worker = self._pool.worker_of(session_id)
        if worker is None or not worker.alive:
            return None
        state = worker.call("state", session_id)
        return None if state is None else RemoteSession(worker, state)

    def refresh_worlds(self, names: list[str]) -> None:
        """Every worker's panels offer ``names`` (a world was saved or deleted)."""
        for worker in self._pool.workers:
            if worker.alive:
                worker.call_async("refresh_worlds", names)

    def close(self) -> None:
        self._pool.close()


class WorkerJobs:
    """The background jobs of every worker."""

    def __init__(self, pool: WorkerPool) -> None:
        self._pool = pool

    def jobs(self) -> list[JobInfo]:
        calls = [w.call_async("jobs") for w in self._pool.workers if w.alive]
        found: list[JobInfo] = []
        for call in calls:
            with contextlib.suppress(WorkerGone):
                found += call.result(CALL_TIMEOUT)
        order = {"running": 0, "queued": 1}
        return sorted(found, key=lambda j: (order.get(j.status, 2), j.position or 0))

    def close(self) -> None:
        pass
