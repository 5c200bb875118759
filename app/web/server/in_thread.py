"""Run the web app on a free loopback port in a background thread (browser tests, benchmarks)."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import uvicorn
from fastapi import FastAPI

from app.web.server.context import WebContext
from app.web.server.main import create_app, server_config
from app.web.server.settings import WebSettings

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's Chromium, what the benchmarks drive (and the browser tests without
:data:`HEADLESS_SHELL`)."""
HEADLESS_SHELL = Path("/usr/bin/chromium-headless-shell")
"""Debian's headless-only build of the same Chromium (package ``chromium-headless-shell``),
what the browser tests drive when it is there: the same pages without the browser's own UI.
Two browser test files took 171-196 core-s with it, 205-222 with :data:`CHROMIUM`."""
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync",
]
"""Software WebGL, nothing that reaches the internet (see shared/notes/viser-facts.md)."""


@dataclass(frozen=True)
class LiveApp:
    """A running app: its base URL (ending in ``/``) and the FastAPI object."""

    url: str
    app: FastAPI

    @property
    def context(self) -> WebContext:
        context: WebContext = self.app.state.context
        return context


@contextmanager
def serve_in_thread(settings: WebSettings, *, start_timeout: float = 30.0) -> Iterator[LiveApp]:
    """Serve ``create_app(settings)`` on ``127.0.0.1`` and a free port until the block ends."""
    app = create_app(settings)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(server_config(app))
    thread = threading.Thread(
        target=server.run, kwargs={"sockets": [sock]}, name="web-app", daemon=True
    )
    thread.start()
    try:
        deadline = time.monotonic() + start_timeout
        while not server.started:
            if not thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the web app did not start")
            time.sleep(0.05)
        yield LiveApp(url=f"http://127.0.0.1:{port}/", app=app)
    finally:
        server.should_exit = True
        thread.join(15)
        sock.close()
