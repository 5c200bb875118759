"""The viser viewer behind the one public port.

viser is its own websocket server; it listens on an internal loopback port. This module
serves viser's self-contained client build (``viser/client/build/index.html``) at
``/viewer/`` and forwards the websocket at ``/viewer`` to that internal port, bytes both
ways, with the ``viser-v<version>`` subprotocol the client offers. With a
:class:`~app.web.server.access.ViewerAccess`, the page and the websocket are only for those it lets
in (a refused websocket is closed with 1008 before it is accepted: HTTP 403).
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import hashlib
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import viser
import websockets
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection
from websockets.typing import Subprotocol

from app.web.server.access import ViewerAccess
from app.web.server.viserguard import relay_headers
from app.web.session.world_view import REPO_ROOT

VISER_BUILD_DIR = Path(viser.__file__).resolve().parent / "client" / "build"
VIEWER_HOOKS = REPO_ROOT / "static" / "viewer-hooks.js"
VIEWER_CSS = REPO_ROOT / "static" / "viewer.css"
_MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # what viser's own server accepts


@dataclass(frozen=True)
class Upstream:
    """A viser server's loopback port, and the key it wants from the relay (None: none)."""

    port: int
    key: str | None = None


@dataclass(frozen=True)
class _Page:
    raw: bytes
    gzipped: bytes
    etag: str


@cache
def _viewer_index() -> _Page:
    """viser's client page (~800 kB: all its JavaScript inline) with
    ``static/viewer-hooks.js`` and ``static/viewer.css`` inlined before viser's script,
    gzipped once, not per tab."""
    raw = with_viewer_hooks((VISER_BUILD_DIR / "index.html").read_bytes(),
                            VIEWER_HOOKS.read_bytes(), VIEWER_CSS.read_bytes())
    etag = f'"viser-{viser.__version__}-{hashlib.sha256(raw).hexdigest()[:16]}"'
    return _Page(raw, gzip.compress(raw, 6), etag)


def with_viewer_hooks(page: bytes, hooks: bytes, css: bytes = b"") -> bytes:
    """``page`` with the script ``hooks``, then the style sheet ``css``, as the first elements
    of its ``<head>``."""
    head = b"<head>"
    if head not in page:
        raise ValueError("viser's client page has no <head>: cannot add the viewer hooks")
    style = b"<style>" + css + b"</style>" if css else b""
    return page.replace(head, head + b"<script>" + hooks + b"</script>" + style, 1)


def viewer_page_response(request: Request) -> Response:
    """The viewer page, cached by the browser: ``ETag`` with ``Cache-Control: no-cache``, so
    a second visit is a ``304 Not Modified`` (the browser asks again every time, so a token
    that is needed is still checked, and a new viser version is picked up at once)."""
    page = _viewer_index()
    headers = {"Cache-Control": "no-cache", "ETag": page.etag, "Vary": "Accept-Encoding"}
    if page.etag in request.headers.get("if-none-match", ""):
        return Response(status_code=304, headers=headers)
    if "gzip" in request.headers.get("accept-encoding", ""):
        return Response(page.gzipped, media_type="text/html; charset=utf-8",
                        headers={**headers, "Content-Encoding": "gzip"})
    return HTMLResponse(page.raw, headers=headers)


def viewer_router(viser_port: Callable[[], AbstractContextManager[Upstream]],
                  access: ViewerAccess | None = None) -> APIRouter:
    """Routes for the viewer page and its websocket; ``with viser_port() as upstream`` gives
    the viser server a websocket is relayed to while it is open (one of several workers' with
    ``--workers``); ``access`` decides who may open them (None: anyone)."""
    router = APIRouter(include_in_schema=False)

    @router.get("/viewer")
    async def viewer_redirect() -> RedirectResponse:
        return RedirectResponse("/viewer/")

    @router.get("/viewer/")
    async def viewer_page(request: Request) -> Response:
        instead = None if access is None else access.page(request)
        if instead is not None:
            return instead
        return viewer_page_response(request)

    async def proxy(websocket: WebSocket) -> None:
        reason = None if access is None else access.refuse_socket(websocket)
        if reason is not None:
            await websocket.close(code=1008, reason=reason)
            return
        with viser_port() as upstream:
            await forward_websocket(websocket, upstream)

    router.add_api_websocket_route("/viewer", proxy)
    router.add_api_websocket_route("/viewer/", proxy)
    return router


async def forward_websocket(websocket: WebSocket, to: Upstream) -> None:
    """Accept ``websocket`` and relay it to the viser server ``to`` until either side
    closes."""
    offered = list(websocket.scope.get("subprotocols", []))
    viser_protocols = [p for p in offered if p.startswith("viser-v")]
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{to.port}",
            additional_headers=relay_headers(to.key),
            subprotocols=[Subprotocol(p) for p in viser_protocols] or None,
            max_size=_MAX_MESSAGE_BYTES,
            compression=None,
            open_timeout=5,
        )
    except (OSError, websockets.WebSocketException):
        await websocket.close(code=1011, reason="viewer backend unavailable")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)
    async with upstream:
        to_upstream = asyncio.create_task(_browser_to_upstream(websocket, upstream))
        to_browser = asyncio.create_task(_upstream_to_browser(upstream, websocket))
        done, pending = await asyncio.wait(
            {to_upstream, to_browser}, return_when=asyncio.FIRST_COMPLETED
        )
        for task in pending:
            task.cancel()
        for task in pending:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        for task in done:
            task.exception()  # a side that hung up raises; either way the relay ends
    if websocket.client_state == WebSocketState.CONNECTED:
        code = upstream.close_code or 1000
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close(code=code, reason=upstream.close_reason or "")


async def _browser_to_upstream(websocket: WebSocket, upstream: ClientConnection) -> None:
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        data = message.get("bytes")
        if data is None:
            data = message.get("text")
        if data is not None:
            await upstream.send(data)


async def _upstream_to_browser(upstream: ClientConnection, websocket: WebSocket) -> None:
    with contextlib.suppress(websockets.ConnectionClosed):
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)
