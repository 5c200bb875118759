"""What request handlers share: settings, the world, the session hub, the job pool, the data
folder."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Annotated, Protocol

import viser
from fastapi import Depends, Request

from app.storage import Storage
from app.web.editor.mode import EditorRegistry
from app.web.server.settings import WebSettings
from app.web.server.viewer import Upstream
from app.web.server.viserguard import relay_key
from app.web.session.inbox import Command
from app.web.session.job_pool import JobInfo
from app.web.session.session_state import SessionState
from app.web.session.world_view import WorldView


class SessionLike(Protocol):
    """What request handlers use of a session: a :class:`~app.web.session.session.Session` here,
    or one in a worker process (:class:`app.web.server.workers.RemoteSession`)."""

    id: str

    @property
    def state(self) -> SessionState: ...

    def send(self, command: Command) -> Future[SessionState]: ...


class Sessions(Protocol):
    """The session registry: :class:`app.web.server.hub.SessionHub`, or every worker's."""

    def sessions(self) -> Sequence[SessionLike]: ...
    def get(self, session_id: str) -> SessionLike | None: ...
    def refresh_worlds(self, names: list[str]) -> None: ...
    def close(self) -> None: ...


class Jobs(Protocol):
    def jobs(self) -> list[JobInfo]: ...
    def close(self) -> None: ...


@dataclass
class WebContext:
    settings: WebSettings
    world: WorldView
    viser_server: viser.ViserServer | None  # None in the front of --workers N
    hub: Sessions
    jobs: Jobs
    storage: Storage | None = None  # the one the REST API uses (app.state.api.storage)
    editors: EditorRegistry | None = None  # the world editor of every tab
    route: Callable[[], AbstractContextManager[Upstream]] | None = None
    """The viser server a new viewer websocket goes to, held while it is open (None: this
    process's own viser server)."""
    running: Callable[[], int] | None = None
    """How many of the worker processes serve now (None: this process serves its sessions)."""

    @contextlib.contextmanager
    def viewer_port(self) -> Iterator[Upstream]:
        if self.route is not None:
            with self.route() as upstream:
                yield upstream
        elif self.viser_server is not None:
            yield Upstream(self.viser_server.get_port(), relay_key(self.viser_server))
        else:
            raise RuntimeError("no viewer backend")


def get_context(request: Request) -> WebContext:
    context: WebContext | None = getattr(request.app.state, "context", None)
    if context is None:
        raise RuntimeError("the web app is not started (lifespan has not run)")
    return context


Context = Annotated[WebContext, Depends(get_context)]
