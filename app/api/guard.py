"""Who may talk to the server, beyond the token: the ``Host`` header (DNS rebinding), the
``Origin`` header (cross-site requests and websocket hijacking) and the media type of a write
(a cross-site page can only send CORS-"simple" bodies without asking first).

- :class:`HostGuard` (ASGI middleware, HTTP and websockets) answers 400 for a ``Host`` the
  server does not serve: ``localhost``, ``127.0.0.1``, ``[::1]``, the host it listens on,
  ``testserver`` (Starlette's test client) and any extra names; a server listening on every
  interface (``0.0.0.0``, ``::``) serves any name (its writes need the token anyway).
- :func:`foreign_origin`: an ``Origin`` that is not this server's own (scheme aside).
- :func:`media_type`: the route dependency that refuses a write body of another type (415).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any
from urllib.parse import urlsplit

from fastapi import Depends, HTTPException, Request
from starlette.types import ASGIApp, Receive, Scope, Send

LOCAL_HOSTS = frozenset({"localhost", "127.0.0.1", "::1", "testserver"})
"""Host names always served (``testserver`` is what Starlette's TestClient sends)."""
WILDCARD_HOSTS = frozenset({"0.0.0.0", "::", ""})


def host_name(value: str) -> str:
    """The name in a ``Host`` header value or netloc, lower case, without port or brackets:
    ``"[::1]:8000"`` -> ``"::1"``, ``"LocalHost.:80"`` -> ``"localhost"``."""
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:value.find("]")] if "]" in value else value
    if value.count(":") == 1:
        value = value.split(":", 1)[0]
    return value.rstrip(".")


def served_hosts(host: str, extra: Iterable[str] = ()) -> frozenset[str] | None:
    """The ``Host`` names a server listening on ``host`` answers; None: any name."""
    if host.strip("[]") in WILDCARD_HOSTS:
        return None
    return LOCAL_HOSTS | {host_name(host)} | {host_name(name) for name in extra}


def _header(headers: Iterable[tuple[bytes, bytes]], name: bytes) -> str | None:
    for key, value in headers:
        if key.lower() == name:
            return value.decode("latin-1")
    return None


def foreign_origin(headers: Mapping[str, str]) -> str | None:
    """The request's ``Origin`` when it is another site than the ``Host`` it was sent to
    (``null``, a sandboxed or file page, counts as another site); None when it is this
    server's own page or there is no ``Origin`` (a non-browser client)."""
    origin = headers.get("origin")
    if origin is None:
        return None
    try:
        parts = urlsplit(origin.strip())
    except ValueError:
        return origin
    if parts.scheme not in ("http", "https") or not parts.netloc:
        return origin
    if parts.netloc.lower() != headers.get("host", "").strip().lower():
        return origin
    return None


class HostGuard:
    """Refuses requests and websockets whose ``Host`` is not served (400; a websocket is
    closed with 1008 before it is accepted, which clients see as HTTP 403)."""

    def __init__(self, app: ASGIApp, hosts: frozenset[str] | None) -> None:
        self.app = app
        self.hosts = hosts

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.hosts is None or scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        raw = _header(scope["headers"], b"host") or ""
        if host_name(raw) in self.hosts:
            await self.app(scope, receive, send)
            return
        detail = (f"Host {raw[:100]!r} is not served here: open the server by the address it "
                  "prints (http://127.0.0.1:<port>/ for a local one)")
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": detail[:120]})
            return
        body = json.dumps({"detail": detail, "problems": []}).encode()
        await send({"type": "http.response.start", "status": 400, "headers": [
            (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


def media_type(expected: str, what: str) -> Any:
    """A route dependency: 415 unless the body's ``Content-Type`` is ``expected``. Browsers
    send ``text/plain``, form types or none across sites without a CORS preflight; insisting
    on ``application/json`` / ``application/octet-stream`` makes them ask first (and this
    server never says yes)."""

    def check(request: Request) -> None:
        found = request.headers.get("content-type")
        if found is None or found.split(";", 1)[0].strip().lower() != expected:
            shown = "none" if found is None else repr(found[:100])
            raise HTTPException(415, f"{what}: expected the header 'Content-Type: {expected}', "
                                f"found {shown}")

    return Depends(check)
