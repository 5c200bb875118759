"""Which session a browser tab sees: its own (default) or the presenter's (``--shared``).

viser calls :meth:`SessionHub.on_connect` / :meth:`SessionHub.on_disconnect` for every tab.
Per-tab mode gives each client a :class:`Session` drawing on ``client.scene`` and freed when
the tab closes; at most ``settings.max_sessions`` at once (a tab beyond that gets a notice).
Shared mode has one session drawing on ``server.scene`` (seen by all); the first tab, or a
tab that enters the presenter token, gets the controls; the others watch.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

import viser

from app.api.deps import same_token
from app.storage import Storage, default_data_dir
from app.warmup import wait_until_ready
from app.web.panel.actions import ActionPanel
from app.web.panel.controller import SessionController
from app.web.panel.controls import ControlPanel
from app.web.panel.html import text_html
from app.web.panel.view import SessionView
from app.web.scene.viewport import CanvasFit
from app.web.scene.world_scene import configure_viewer_camera
from app.web.server.memory import release_memory
from app.web.server.settings import WebSettings
from app.web.session.frameclock import FrameClock
from app.web.session.job_pool import JobPool
from app.web.session.session import Session
from app.web.session.world_view import WorldView
from app.web.teaching.explore import ExplorePanel
from app.web.teaching.folders import TeachingPanel

log = logging.getLogger(__name__)

SHARED_SESSION_ID = "shared"


class _Removable(Protocol):
    def remove(self) -> None: ...


@dataclass
class _Controls:
    """The steering part of one client's panel."""

    controls: ControlPanel
    actions: ActionPanel
    explore: ExplorePanel
    teaching: TeachingPanel

    def remove(self) -> None:
        self.teaching.remove()
        self.controls.remove()
        self.actions.remove()
        self.explore.remove()


class SessionHub:
    """The registry of live sessions, keyed by id (``tab-<client id>`` or ``shared``)."""

    def __init__(
        self, server: viser.ViserServer, world: WorldView, settings: WebSettings,
        *, jobs: JobPool | None = None,
        on_session_closed: Callable[[str], object] | None = None,
        storage: Storage | None = None, tab_prefix: str = "tab-",
    ) -> None:
        """``on_session_closed(session_id)`` runs after a tab's session is freed (the app
        cancels that session's background jobs there). ``jobs`` runs background training;
        without it, the pool whose ``cancel_owner`` is ``on_session_closed``, else a pool
        of the hub's own. ``storage`` is the app's data folder (the REST API's, so both
        share one lock); without it, one on ``settings.data_dir``. A tab's session is
        ``<tab_prefix><client id>`` (a worker process of ``--workers`` adds its number)."""
        self._tab_prefix = tab_prefix
        self._server = server
        self.storage = storage or Storage(settings.data_dir or default_data_dir())
        self._on_session_closed = on_session_closed
        owner = getattr(on_session_closed, "__self__", None)
        self._own_jobs = jobs is None and not isinstance(owner, JobPool)
        self.jobs = jobs or (owner if isinstance(owner, JobPool) else JobPool(settings.max_jobs))
        self._world = world
        self._settings = settings
        self._lock = threading.Lock()
        self._worlds: tuple[int, list[str]] = (0, [])
        """How many times :meth:`refresh_worlds` ran, and the names it offered last."""
        self._sessions: dict[str, Session] = {}
        self._views: dict[str, tuple[SessionView, SessionController]] = {}
        self._seeds = itertools.count(settings.seed)
        self.clock = FrameClock(settings.frame_rate)  # fair turns, one rate for all sessions
        self._setup = ThreadPoolExecutor(1, thread_name_prefix="tab-setup")  # in order
        self._setup_queued = 0  # steps submitted to it and not finished
        self._release_due = False  # a tab's session was closed since the last release_memory
        self._panels: dict[int, _Controls] = {}  # per client, per-tab mode or presenter
        self._viewer_widgets: dict[int, list[_Removable]] = {}
        self._canvases: dict[int, CanvasFit] = {}  # per client: its camera fitted to its canvas
        self._presenter: int | None = None
        self._clients: list[int] = []  # connection order, shared mode
        self._tabs: set[int] = set()  # clients with a session of their own, per-tab mode
        if settings.shared:
            self._start_shared()

    # --- registry ----------------------------------------------------------------------
    def sessions(self) -> list[Session]:
        with self._lock:
            return list(self._sessions.values())

    def get(self, session_id: str) -> Session | None:
        with self._lock:
            return self._sessions.get(session_id)

    def panel(self, session_id: str) -> _Controls | None:
        """The steering panel of a session (its tab's, or the presenter's): controls,
        explore, demos and lessons (tests drive them)."""
        with self._lock:
            if session_id == SHARED_SESSION_ID:
                client = self._presenter
            else:
                number = session_id.removeprefix(self._tab_prefix)
                client = int(number) if session_id.startswith(self._tab_prefix) and (
                    number.isdigit()) else None
            return None if client is None else self._panels.get(client)

    def controller(self, session_id: str) -> SessionController | None:
        """Training, policies and transfer of a session (for the REST API and tests)."""
        with self._lock:
            entry = self._views.get(session_id)
        return None if entry is None else entry[1]

    def view(self, session_id: str) -> SessionView | None:
        """What a session draws (tests look at it)."""
        with self._lock:
            entry = self._views.get(session_id)
        return None if entry is None else entry[0]

    @property
    def presenter(self) -> int | None:
        return self._presenter

    def refresh_worlds(self, names: list[str]) -> None:
        """A world was saved: offer ``names`` in every world dropdown of every panel, and in
        the panels being built meanwhile (:meth:`_register_panel`)."""
        with self._lock:
            self._worlds = (self._worlds[0] + 1, list(names))
            panels = list(self._panels.values())
        for panel in panels:
            _offer_worlds(panel, names)

    def _register_panel(self, client_id: int, panel: _Controls, worlds_seen: int) -> None:
        """Register a panel whose build began at refresh number ``worlds_seen``. A panel
        reads the world names as it is built, and a refresh reaches only the panels already
        registered: without this, a tab that opened during a REST save never offered the
        new world."""
        with self._lock:
            self._panels[client_id] = panel
            count, names = self._worlds
        if count != worlds_seen:
            _offer_worlds(panel, names)

    def world_options(self) -> set[str]:
        """The worlds every panel offers in both its world and its transfer-target dropdown."""
        with self._lock:
            panels = list(self._panels.values())
        offered = [set(p.controls.world.options) & set(p.actions.target.options) for p in panels]
        return set.intersection(*offered) if offered else set()

    def close(self) -> None:
        self._setup.shutdown(wait=True, cancel_futures=True)
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for session in sessions:
            session.close()
        if self._own_jobs:
            self.jobs.close()

    def _new_session(self, session_id: str) -> Session:
        """A session under the server's reading (``serve --reading``); a change of its
        reading cancels its background training (the trained table would not fit)."""
        jobs = self.jobs
        return Session(session_id, self._world, seed=next(self._seeds), clock=self.clock,
                       reading=self._settings.reading,
                       on_reading_change=lambda _: jobs.cancel_owner(session_id))

    def _attach(self, session: Session, scene: viser.SceneApi, gui: viser.GuiApi,
                atomic: Callable[[], object], flush: Callable[[], None],
                on_world: Callable[[WorldView], None],
                ) -> tuple[SessionView, SessionController]:
        view = SessionView(scene, gui, self._world, session.config, atomic,  # type: ignore[arg-type]
                           flush, variant=session.state.variant,
                           near_depth=session.state.near_depth,
                           on_world=on_world)
        controller = SessionController(session, self.jobs, self.storage, view.info)
        session.set_publisher(view.publish)
        with self._lock:
            self._sessions[session.id] = session
            self._views[session.id] = (view, controller)
        return view, controller

    def _controls(self, gui: viser.GuiApi, session: Session, view: SessionView,
                  controller: SessionController, scene: viser.SceneApi,
                  steers: Callable[[int], bool],
                  download: Callable[[str, bytes], None] | None = None) -> _Controls:
        """The steering panel; ``steers(client_id)``: whose scene gestures count;
        ``download``: a file to the panel's browser."""
        controls = ControlPanel(gui, session.send, session.state, with_status=False,
                                worlds=controller)
        actions = ActionPanel(gui, session.send, controller, view.options, view.info,
                              session.state.world)
        explore = ExplorePanel(gui, scene, session.send, view, session.state, steers=steers)
        teaching = TeachingPanel(gui, scene, view, controller, controls, actions, explore,
                                 download=download)
        view.followers[:] = [controls.show]
        return _Controls(controls, actions, explore, teaching)

    def canvas(self, client_id: int) -> CanvasFit | None:
        """How a client's camera is fitted to its canvas (tests look at it)."""
        with self._lock:
            return self._canvases.get(client_id)

    def _fit_canvas(self, client: viser.ClientHandle) -> CanvasFit:
        """Keep ``client``'s camera fitted to the world and its canvas (app.web.scene.viewport)."""
        canvas = CanvasFit(client, self._world.arrays.bounds)
        with self._lock:
            self._canvases[client.client_id] = canvas
        return canvas

    # --- viser callbacks ---------------------------------------------------------------
    def on_connect(self, client: viser.ClientHandle) -> None:
        """viser calls this in its callback pool, for many tabs at once when a class joins:
        a tab's setup (its learner, scene and panel: ~0.1-0.5 s) runs in the hub's one setup
        thread instead, one tab after another and each disconnect after its connect, so the
        setups do not crowd out the frames of the tabs already open."""
        if self._settings.shared:
            self._connect_shared(client)
        else:
            self._in_setup_thread(self._connect_tab, client)

    def on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._canvases.pop(client.client_id, None)
        if self._settings.shared:
            self._disconnect_shared(client)
        else:  # after its setup, in the same thread
            self._in_setup_thread(self._disconnect_tab, client)

    def _in_setup_thread(self, step: Callable[[viser.ClientHandle], None],
                         client: viser.ClientHandle) -> None:
        def run() -> None:
            try:
                # on a new machine the kernels compile in the background (serve): a tab is
                # set up once they are there, instead of compiling them again meanwhile
                wait_until_ready()
                step(client)
            except Exception:
                log.exception("client %s: %s failed", client.client_id, step.__name__)
            finally:
                self._after_setup_step()

        with self._lock:
            self._setup_queued += 1
        try:
            self._setup.submit(run)
        except RuntimeError:  # the hub has closed
            with self._lock:
                self._setup_queued -= 1

    def _after_setup_step(self) -> None:
        """Give the memory of closed tabs back once the setup thread has nothing more queued:
        when a class leaves (or reloads) at once, one full collection after the last tab
        instead of one per tab, each of which holds the GIL and stalls every tab still open
        (app.web.server.memory; docs/web.md, "Tabs leaving")."""
        with self._lock:
            self._setup_queued -= 1
            release = self._release_due and self._setup_queued == 0
            if release:
                self._release_due = False
        if release:
            release_memory()

    def _disconnect_tab(self, client: viser.ClientHandle) -> None:
        session_id = f"{self._tab_prefix}{client.client_id}"
        with self._lock:
            self._tabs.discard(client.client_id)
            session = self._sessions.pop(session_id, None)
            self._views.pop(session_id, None)
            self._panels.pop(client.client_id, None)
        if session is not None:
            session.close()
            if self._on_session_closed is not None:
                self._on_session_closed(session.id)
            del session
            with self._lock:
                self._release_due = True  # after the last queued setup step

    # --- per-tab mode ------------------------------------------------------------------
    def _connect_tab(self, client: viser.ClientHandle) -> None:
        limit = self._settings.max_sessions
        with self._lock:
            full = len(self._tabs) >= limit
            if not full:
                self._tabs.add(client.client_id)
        if full:
            log.warning("client %s: %d sessions already, none started", client.client_id, limit)
            client.gui.add_markdown(
                f"**This server is full.** It runs at most {limit} sessions at once and all "
                "are in use, so this tab has none. Close another tab, or reload this one "
                "later.", order=-1)
            return
        worlds_seen = self._worlds[0]
        session = self._new_session(f"{self._tab_prefix}{client.client_id}")
        canvas = self._fit_canvas(client)
        view, controller = self._attach(
            session, client.scene, client.gui, client.atomic, client.flush,
            lambda w: canvas.set_world(w.arrays.bounds))
        panel = self._controls(client.gui, session, view, controller, client.scene,
                               lambda client_id: client_id == client.client_id,
                               _downloader(client))
        self._register_panel(client.client_id, panel, worlds_seen)
        session.start()

    # --- shared mode -------------------------------------------------------------------
    def _start_shared(self) -> None:
        session = self._new_session(SHARED_SESSION_ID)
        view, _ = self._attach(session, self._server.scene, self._server.gui,
                               self._server.atomic, self._server.flush,
                               self._fit_all_cameras)
        view.info.status.content = text_html("<b>Shared session</b> · starting…")
        session.start()

    def _fit_all_cameras(self, world: WorldView) -> None:
        configure_viewer_camera(self._server, world.arrays.bounds)
        with self._lock:
            canvases = list(self._canvases.values())
        for canvas in canvases:
            canvas.set_world(world.arrays.bounds)

    def _connect_shared(self, client: viser.ClientHandle) -> None:
        self._fit_canvas(client)
        with self._lock:
            self._clients.append(client.client_id)
            become_presenter = self._presenter is None
        if become_presenter:
            self._make_presenter(client)
        else:
            self._add_viewer_widgets(client)

    def _disconnect_shared(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._clients.remove(client.client_id)
            self._panels.pop(client.client_id, None)
            self._viewer_widgets.pop(client.client_id, None)
            was_presenter = self._presenter == client.client_id
            if was_presenter:
                self._presenter = None
            successor = self._clients[0] if was_presenter and self._clients else None
        if successor is not None:
            handle = self._server.get_clients().get(successor)
            if handle is not None:
                self._make_presenter(handle)

    def _make_presenter(self, client: viser.ClientHandle) -> None:
        session = self._sessions[SHARED_SESSION_ID]
        view, controller = self._views[SHARED_SESSION_ID]
        with self._lock:
            worlds_seen = self._worlds[0]
            previous = self._presenter
            self._presenter = client.client_id
            widgets = self._viewer_widgets.pop(client.client_id, [])
            old_panel = self._panels.pop(previous, None) if previous is not None else None
        for widget in widgets:
            widget.remove()
        if old_panel is not None and previous is not None:
            old_panel.remove()
            old_client = self._server.get_clients().get(previous)
            if old_client is not None:
                self._add_viewer_widgets(old_client)
        panel = self._controls(client.gui, session, view, controller, self._server.scene,
                               lambda client_id: client_id == self._presenter,
                               _downloader(client))
        self._register_panel(client.client_id, panel, worlds_seen)
        log.info("client %s is the presenter", client.client_id)

    def _add_viewer_widgets(self, client: viser.ClientHandle) -> None:
        note = client.gui.add_markdown("Viewing the presenter's session.", order=-1)
        token = client.gui.add_text("Presenter token", "", order=-0.9)
        button = client.gui.add_button("Become presenter", order=-0.8)

        def take_over(_: viser.GuiEvent) -> None:
            if same_token(token.value.strip(), self._settings.presenter_token):
                self._make_presenter(client)
            else:
                note.content = "Viewing the presenter's session. **Wrong token.**"

        button.on_click(take_over)
        with self._lock:
            self._viewer_widgets[client.client_id] = [note, token, button]


def _downloader(client: viser.ClientHandle) -> Callable[[str, bytes], None]:
    """A file to ``client``'s browser, saved at once (the click that asked was the
    person's; viser's default shows a link in a notification instead)."""
    return lambda name, data: client.send_file_download(name, data, save_immediately=True)


def _offer_worlds(panel: _Controls, names: list[str]) -> None:
    panel.controls.offer_worlds(names)
    panel.actions.offer_worlds(names)
