"""Which session a browser tab sees: its own (default) or the presenter's (``--shared``).

viser calls :meth:`SessionHub.on_connect` / :meth:`SessionHub.on_disconnect` for every tab.
Per-tab mode gives each client a :class:`Session` drawing on ``client.scene`` and freed when
the tab closes. Shared mode has one session drawing on ``server.scene`` (seen by all); the
first tab, or a tab that enters the presenter token, gets the controls; the others watch.
"""

from __future__ import annotations

import itertools
import logging
import secrets
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Protocol

import viser

from app.web.controls import ControlPanel, status_markdown
from app.web.scene import RobotPose, WorldScene
from app.web.session import Frame, Session
from app.web.settings import WebSettings
from app.web.worlds import WorldView

log = logging.getLogger(__name__)

SHARED_SESSION_ID = "shared"


class _Removable(Protocol):
    def remove(self) -> None: ...


def _publisher(
    atomic: Callable[[], AbstractContextManager[None]], scene: WorldScene,
    panel: Callable[[Frame], None],
) -> Callable[[Frame], None]:
    def publish(frame: Frame) -> None:
        x, y, theta = frame.state.pose
        with atomic():
            scene.show(RobotPose(x, y, theta), frame.trail)
            panel(frame)

    return publish


class SessionHub:
    """The registry of live sessions, keyed by id (``tab-<client id>`` or ``shared``)."""

    def __init__(
        self, server: viser.ViserServer, world: WorldView, settings: WebSettings,
        *, on_session_closed: Callable[[str], object] | None = None,
    ) -> None:
        """``on_session_closed(session_id)`` runs after a tab's session is freed (the app
        cancels that session's background jobs there)."""
        self._server = server
        self._on_session_closed = on_session_closed
        self._world = world
        self._settings = settings
        self._lock = threading.Lock()
        self._sessions: dict[str, Session] = {}
        self._seeds = itertools.count(settings.seed)
        self._panels: dict[int, ControlPanel] = {}  # per client, per-tab mode or presenter
        self._viewer_widgets: dict[int, list[_Removable]] = {}
        self._presenter: int | None = None
        self._clients: list[int] = []  # connection order, shared mode
        if settings.shared:
            self._start_shared()

    # --- registry ----------------------------------------------------------------------
    def sessions(self) -> list[Session]:
        with self._lock:
            return list(self._sessions.values())

    def get(self, session_id: str) -> Session | None:
        with self._lock:
            return self._sessions.get(session_id)

    @property
    def presenter(self) -> int | None:
        return self._presenter

    def close(self) -> None:
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for session in sessions:
            session.close()

    def _new_session(self, session_id: str) -> Session:
        return Session(
            session_id, self._world, seed=next(self._seeds), frame_rate=self._settings.frame_rate
        )

    # --- viser callbacks ---------------------------------------------------------------
    def on_connect(self, client: viser.ClientHandle) -> None:
        if self._settings.shared:
            self._connect_shared(client)
        else:
            self._connect_tab(client)

    def on_disconnect(self, client: viser.ClientHandle) -> None:
        if self._settings.shared:
            self._disconnect_shared(client)
            return
        with self._lock:
            session = self._sessions.pop(f"tab-{client.client_id}", None)
            self._panels.pop(client.client_id, None)
        if session is not None:
            session.close()
            if self._on_session_closed is not None:
                self._on_session_closed(session.id)

    # --- per-tab mode ------------------------------------------------------------------
    def _connect_tab(self, client: viser.ClientHandle) -> None:
        session = self._new_session(f"tab-{client.client_id}")
        scene = WorldScene(client.scene, self._world, robot_radius=session.config.robot_radius)
        panel = ControlPanel(client.gui, session.send)
        session.set_publisher(_publisher(client.atomic, scene, lambda f: panel.show(f.state)))
        with self._lock:
            self._sessions[session.id] = session
            self._panels[client.client_id] = panel
        session.start()

    # --- shared mode -------------------------------------------------------------------
    def _start_shared(self) -> None:
        session = self._new_session(SHARED_SESSION_ID)
        radius = session.config.robot_radius
        scene = WorldScene(self._server.scene, self._world, robot_radius=radius)
        status = self._server.gui.add_markdown("starting…", order=-1)
        session.set_publisher(_publisher(
            self._server.atomic, scene, lambda f: setattr(status, "content", _shared_status(f))
        ))
        self._sessions[session.id] = session
        session.start()

    def _connect_shared(self, client: viser.ClientHandle) -> None:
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
        with self._lock:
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
        panel = ControlPanel(client.gui, session.send, with_status=False)
        with self._lock:
            self._panels[client.client_id] = panel
        log.info("client %s is the presenter", client.client_id)

    def _add_viewer_widgets(self, client: viser.ClientHandle) -> None:
        note = client.gui.add_markdown("Viewing the presenter's session.", order=0)
        token = client.gui.add_text("Presenter token", "", order=1)
        button = client.gui.add_button("Become presenter", order=2)

        def take_over(_: viser.GuiEvent) -> None:
            if secrets.compare_digest(token.value.strip(), self._settings.presenter_token):
                self._make_presenter(client)
            else:
                note.content = "Viewing the presenter's session. **Wrong token.**"

        button.on_click(take_over)
        with self._lock:
            self._viewer_widgets[client.client_id] = [note, token, button]


def _shared_status(frame: Frame) -> str:
    return "**Shared session** · " + status_markdown(frame.state)
