"""Assembles the web app: landing page, REST API, OpenAPI docs and the viser viewer on one port.

viser starts (on an internal loopback port) when the app's lifespan starts and stops with it;
:func:`create_app` itself only loads the world, so a bad world fails before anything listens.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import logging
import threading
import warnings
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path

import uvicorn
import viser
from fastapi import FastAPI, Request
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import FileResponse, Response
from fastapi.staticfiles import StaticFiles

from app.api import ApiState, BodyLimit, add_error_handlers, routers, sessions
from app.api.deps import is_loopback
from app.api.guard import HostGuard, served_hosts
from app.storage import Storage, default_data_dir
from app.storage_rules import MAX_POLICY_UPLOAD
from app.web.editor.mode import attach_editor
from app.web.scene.world_scene import configure_viewer
from app.web.server import viserfix, viserguard
from app.web.server.access import ViewerAccess
from app.web.server.context import WebContext
from app.web.server.hub import SessionHub
from app.web.server.memory import freeze_startup_heap
from app.web.server.settings import WebSettings
from app.web.server.viewer import viewer_router
from app.web.session.cores import tune_interpreter
from app.web.session.job_pool import JobPool
from app.web.session.world_view import REPO_ROOT, WorldView, all_world_names, load_world_view

log = logging.getLogger(__name__)
STATIC_DIR = REPO_ROOT / "static"


def server_config(app: FastAPI) -> uvicorn.Config:
    """How uvicorn serves the app (``rlpr-lab serve``, and in a thread for tests and benches).

    No permessage-deflate on websockets: browsers offer it and uvicorn accepts it by default,
    but what the viewer websocket carries is viser's zstd-compressed msgpack, which deflate
    only compresses again (with 20 tabs it cost about 7 % of the server's time for nothing).
    """
    return uvicorn.Config(app, log_level="warning", lifespan="on", ws_per_message_deflate=False)


def new_viser_server(label: str | None = None) -> viser.ViserServer:
    """viser on a free loopback port, quietly (its banner names its internal port; people must
    use the public one), its event loop always asyncio's own, never uvloop.

    viser 1.1.1 sets an ``asyncio.Event`` from the threads that queue its messages
    (``AsyncMessageBuffer.push``: our painting threads). asyncio's pure-Python loop puts up
    with that; on uvloop the waiter's wake-up is scheduled on libuv from a foreign thread,
    which libuv does not allow. Tried in the seventh session: viser's loop on uvloop cost
    15-25 % less CPU per frame, and the first CI run logged "deque mutated during iteration"
    from that ``Event.set`` in a painting thread (docs/web.md). uvicorn before 0.36 set
    uvloop's policy for the whole process, and viser makes its loop under the policy in force,
    so asyncio's default policy is in force while viser's constructor starts its loop (it
    returns once the loop runs); the old policy is put back after.
    """
    viserfix.install()  # its buffers' event, set from our threads (app/web/server/viserfix.py)
    policy = asyncio.get_event_loop_policy()
    asyncio.set_event_loop_policy(asyncio.DefaultEventLoopPolicy())
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            # only our relay, with the server's key, may connect (app/web/server/viserguard.py)
            return viserguard.keyed(lambda: viser.ViserServer(
                host="127.0.0.1", port=0, label=label, verbose=False))
    finally:
        asyncio.set_event_loop_policy(policy)


def start_context(settings: WebSettings, world: WorldView, storage: Storage | None = None, *,
                  tab_prefix: str = "tab-", job_ids: tuple[int, int] = (1, 1),
                  on_worlds_saved: Callable[[list[str]], object] | None = None) -> WebContext:
    """Start viser on a free loopback port and wire the session hub to it; ``storage`` is
    the app's data folder (the REST API's), by default one on ``settings.data_dir``.
    ``tab_prefix``, ``job_ids`` (first id, step) and ``on_worlds_saved`` are for a worker
    process of ``--workers`` (:mod:`app.web.server.worker`)."""
    storage = storage or Storage(settings.data_dir or default_data_dir())
    # A frame painted while its tab closes (between viser closing the connection and the hub
    # closing the session) is dropped by viser, which warns once per tab: expected, harmless.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    server = new_viser_server("RLPR Lab")
    configure_viewer(server, world.arrays.bounds)
    _fill_callback_pool(server)
    jobs = JobPool(settings.max_jobs, first_id=job_ids[0], id_step=job_ids[1])
    hub = SessionHub(server, world, settings, jobs=jobs, on_session_closed=jobs.cancel_owner,
                     storage=storage, tab_prefix=tab_prefix)

    def worlds_saved(_name: str) -> None:
        names = all_world_names(storage)
        hub.refresh_worlds(names)
        if on_worlds_saved is not None:
            on_worlds_saved(names)

    server.on_client_connect(hub.on_connect)
    server.on_client_disconnect(hub.on_disconnect)
    # the world editor follows the API's write rules: the token where writes need one, and
    # no saving at all on a network address without a token
    editors = attach_editor(server, storage,
                  on_saved=worlds_saved,
                  write_token=settings.api_token,
                  read_only=settings.api_token is None and not is_loopback(settings.host))
    context = WebContext(settings=settings, world=world, viser_server=server, hub=hub,
                         jobs=jobs, storage=storage, editors=editors)
    if settings.tune_process:  # serving, and ready: full collections skip all this from now
        freeze_startup_heap()
    return context


def _fill_callback_pool(server: viser.ViserServer) -> None:
    """Start every thread of viser's callback pool now. viser 1.1.1 runs sync callbacks (a
    tab's connect and disconnect, button clicks) in a pool of at most 32 threads that grows
    when many run at once and never shrinks; started in full, the server's thread count is
    the same after a class has come and gone as before (the soak test checks it), and any
    thread that does not go away is a real leak."""
    pool = getattr(server, "_thread_executor", None)  # private in viser 1.1.1
    size = getattr(pool, "_max_workers", 0)
    if pool is None or not size:
        return
    barrier = threading.Barrier(size + 1)
    for _ in range(size):
        pool.submit(barrier.wait, 10.0)
    with contextlib.suppress(threading.BrokenBarrierError):
        barrier.wait(10.0)


def start_workers(settings: WebSettings, world: WorldView, storage: Storage) -> WebContext:
    """The front of ``--workers N``: N worker processes, each with its own viser server and
    sessions (:mod:`app.web.server.workers`)."""
    from app.web.server.workers import WorkerHub, WorkerJobs, WorkerPool

    pool = WorkerPool(settings)
    return WebContext(settings=settings, world=world, viser_server=None, hub=WorkerHub(pool),
                      jobs=WorkerJobs(pool), storage=storage, route=pool.route,
                      running=lambda: pool.running)


def stop_context(context: WebContext) -> None:
    context.hub.close()
    context.jobs.close()
    if context.viser_server is not None:
        context.viser_server.stop()


def create_app(settings: WebSettings) -> FastAPI:
    storage = Storage(settings.data_dir or default_data_dir())
    for path in storage.remove_stale_temp_files():
        log.info("removed %s: left by a write that never finished", path.name)
    for path in storage.shadowed_worlds():
        log.warning("%s is not offered: %r is a shipped world's name; rename the file to use it",
                    path, path.stem)
    # a user world by name, else a shipped one or a path; raises ValueError for a bad world
    world = load_world_view(storage.world_source(settings.world))

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.tune_process:  # serving now (not when a test fakes uvicorn's run)
            tune_interpreter(pin=settings.shared or settings.workers == 1)
        if settings.workers > 1 and not settings.shared:
            context = await asyncio.to_thread(start_workers, settings, world, storage)
        else:
            context = start_context(settings, world, storage)
        app.state.context = context
        try:
            yield
        finally:
            app.state.context = None
            stop_context(context)

    app = FastAPI(
        title="RLPR Lab",
        description="Watch and steer a robot learning to navigate with RLPR (Frommberger).",
        version="0.1.0",
        lifespan=lifespan,
        separate_input_output_schemas=False,  # one "World" schema for bodies and answers
        docs_url=None,  # our /docs below: FastAPI's is a blank page without internet
    )
    def worlds_changed() -> None:  # a REST write: every open panel's world lists follow
        context = getattr(app.state, "context", None)
        if context is not None:
            context.hub.refresh_worlds(all_world_names(storage))

    app.state.api = state = ApiState(storage=storage, host=settings.host,
                                     token=settings.api_token, on_worlds_changed=worlds_changed)
    access = ViewerAccess(state)
    app.add_middleware(GZipMiddleware, minimum_size=2048)
    app.add_middleware(BodyLimit, max_bytes=MAX_POLICY_UPLOAD + 1024 * 1024)
    # outermost: a Host this server does not serve gets nothing (DNS rebinding)
    app.add_middleware(HostGuard, hosts=served_hosts(settings.host, settings.allowed_hosts))
    add_error_handlers(app)
    app.include_router(sessions.router)
    for router in routers:
        app.include_router(router)
    app.include_router(viewer_router(lambda: _context(app).viewer_port(), access))
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    def landing_page(request: Request) -> Response:
        return access.page(request) or FileResponse(Path(STATIC_DIR) / "index.html")

    @app.get("/docs", include_in_schema=False)
    def api_page() -> Response:
        """Swagger UI from its CDN, or without internet an index of /openapi.json."""
        return FileResponse(Path(STATIC_DIR) / "api.html")

    return app


def _context(app: FastAPI) -> WebContext:
    context: WebContext | None = getattr(app.state, "context", None)
    if context is None:
        raise RuntimeError("viewer backend not started")
    return context
