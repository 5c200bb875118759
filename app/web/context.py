"""What request handlers share: settings, the world, the session hub, the job pool, the data
folder."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import viser
from fastapi import Depends, Request

from app.storage import Storage
from app.web.editor import EditorRegistry
from app.web.hub import SessionHub
from app.web.jobs import JobPool
from app.web.settings import WebSettings
from app.web.worlds import WorldView


@dataclass
class WebContext:
    settings: WebSettings
    world: WorldView
    viser_server: viser.ViserServer
    hub: SessionHub
    jobs: JobPool
    storage: Storage | None = None  # the one the REST API uses (app.state.api.storage)
    editors: EditorRegistry | None = None  # the world editor of every tab


def get_context(request: Request) -> WebContext:
    context: WebContext | None = getattr(request.app.state, "context", None)
    if context is None:
        raise RuntimeError("the web app is not started (lifespan has not run)")
    return context


Context = Annotated[WebContext, Depends(get_context)]
