"""One worker process of ``rlpr-lab serve --workers N``: its own viser server, sessions, jobs.

The front process (:mod:`app.web.server.workers`) starts each worker with
:func:`run_worker` and talks to it over one pipe. The worker starts
what a single-process server starts (:func:`app.web.server.main.start_context`: viser on a loopback
port, the session hub, the job pool, the world editor) and answers the front's requests:

=================  =======================================  ===============================
request            arguments                                answer
=================  =======================================  ===============================
``sessions``                                                ``list[SessionState]``
``state``          session id                               ``SessionState | None``
``command``        session id, :mod:`app.web.session.inbox` one   ``SessionState`` (or an error)
``jobs``                                                    ``list[JobInfo]``
``refresh_worlds`` world names                              ``None``
``stop``                                                    ``None``, then the worker ends
=================  =======================================  ===============================

The front starts it as ``python -m app.web.server.worker FD INDEX COUNT GENERATION`` (FD: its end
of a socket pair, wrapped as a :class:`multiprocessing.connection.Connection`; GENERATION: 0,
or how often this worker has been started again) and sends the settings first. A request
is ``(id, name, args)``; the answer ``(id, "ok" | "cancelled" | "missing" | "timeout" |
"error", value)``. Unasked, the worker sends ``(None, "ready", (viser_port,
relay_key))`` once started and ``(None, "worlds_saved", names)`` after its editor saved a
world (the front then tells the other workers). Requests are served in a small thread pool,
so a command waiting for its session does not hold up a listing. The worker ends when asked,
or when the pipe closes (the front has gone).
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from concurrent.futures import CancelledError
from multiprocessing.connection import Connection
from typing import Any

from app.storage import Storage, default_data_dir
from app.web.server.context import WebContext
from app.web.server.settings import WebSettings
from app.web.server.viserguard import relay_key

log = logging.getLogger(__name__)
COMMAND_TIMEOUT = 10.0


def run_worker(settings: WebSettings, index: int, count: int, conn: Connection,
               generation: int = 0) -> None:
    """The worker's main (a spawned process): start, tell the front the viser port, serve."""
    from app.web.server.main import start_context, stop_context
    from app.web.server.workers import first_job_id, tab_prefix
    from app.web.session.world_view import load_world_view

    storage = Storage(settings.data_dir or default_data_dir())
    world = load_world_view(storage.world_source(settings.world))
    send_lock = threading.Lock()

    def send(message: tuple[Any, ...]) -> None:
        with send_lock:
            conn.send(message)

    context = start_context(
        settings, world, storage, tab_prefix=tab_prefix(index, generation),
        job_ids=(first_job_id(index, count, generation), count),
        on_worlds_saved=lambda names: send((None, "worlds_saved", names)))
    assert context.viser_server is not None
    # the key goes only through this pipe: the front's relay needs it (app/web/server/viserguard.py)
    send((None, "ready", (context.viser_server.get_port(),
                          relay_key(context.viser_server))))
    try:
        _serve(context, conn, send)
    finally:
        stop_context(context)


RPC_THREADS = 4
"""Requests served at once; a fixed set of threads, started with the worker (a pool that
grows on demand would leave the thread count above its baseline after a busy spell)."""


def _serve(context: WebContext, conn: Connection, send: Any) -> None:
    requests: queue.Queue[tuple[int, str, tuple[Any, ...]] | None] = queue.Queue()

    def serve_requests() -> None:
        while (request := requests.get()) is not None:
            _answer(context, *request, send)

    threads = [threading.Thread(target=serve_requests, name=f"worker-rpc-{k}", daemon=True)
               for k in range(RPC_THREADS)]
    for thread in threads:
        thread.start()
    try:
        while True:
            try:
                request_id, name, args = conn.recv()
            except (EOFError, OSError):
                return  # the front has gone
            if name == "stop":
                send((request_id, "ok", None))
                return
            requests.put((request_id, name, args))
    finally:
        for _ in threads:
            requests.put(None)


def _answer(context: WebContext, request_id: int, name: str, args: tuple[Any, ...],
            send: Any) -> None:
    try:
        status, value = _handle(context, name, args)
    except Exception as error:  # reported to the front, which answers 500 or logs it
        log.exception("worker request %s failed", name)
        status, value = "error", f"{type(error).__name__}: {error}"
    with contextlib.suppress(OSError, ValueError):  # the front has gone
        send((request_id, status, value))


def _handle(context: WebContext, name: str, args: tuple[Any, ...]) -> tuple[str, Any]:
    hub = context.hub
    match name:
        case "sessions":
            return "ok", [session.state for session in hub.sessions()]
        case "state":
            session = hub.get(args[0])
            return "ok", None if session is None else session.state
        case "command":
            session = hub.get(args[0])
            if session is None:
                return "missing", None
            try:
                return "ok", session.send(args[1]).result(timeout=COMMAND_TIMEOUT)
            except CancelledError:
                return "cancelled", None
            except TimeoutError:
                return "timeout", None
        case "jobs":
            return "ok", context.jobs.jobs()
        case "refresh_worlds":
            refresh = getattr(hub, "refresh_worlds", None)
            if refresh is not None:
                refresh(args[0])
            return "ok", None
    return "error", f"unknown request {name!r}"


def main(argv: list[str]) -> None:
    """``python -m app.web.server.worker FD INDEX COUNT [GENERATION]``: FD is this worker's end of
    the pipe; the front sends the :class:`WebSettings` first."""
    from app.web.session.cores import tune_interpreter

    conn = Connection(int(argv[0]))
    settings = conn.recv()
    if settings.tune_process:  # as the front's settings ask (`rlpr-lab serve` does)
        tune_interpreter(core_index=int(argv[1]))
    run_worker(settings, int(argv[1]), int(argv[2]), conn,
               int(argv[3]) if len(argv) > 3 else 0)


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
