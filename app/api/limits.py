"""Request size limits: refuse a body by its Content-Length before reading it, and stop
reading one that streams past its limit.

:class:`BodyLimit` (ASGI middleware) caps every request at ``max_bytes``; :func:`read_body`
gives a route its own, smaller limit.
"""

from __future__ import annotations

import json

from fastapi import Request
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.storage_rules import TooLarge


class BadLength(ValueError):
    pass


def _declared_length(headers: list[tuple[bytes, bytes]]) -> int | None:
    values = [v for k, v in headers if k.lower() == b"content-length"]
    if not values:
        return None
    if len(set(values)) > 1 or not values[0].strip().isdigit() or len(values[0]) > 20:
        raise BadLength("Content-Length: expected one number of bytes")
    return int(values[0])


def _too_large(limit: int, found: str) -> str:
    return f"request body too large: at most {limit} bytes ({limit / 2**20:g} MiB), found {found}"


class _StreamedTooMuch(Exception):
    pass


class BodyLimit:
    """Answers 413 for a body over ``max_bytes`` (and 400 for a malformed Content-Length)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        try:
            length = _declared_length(scope["headers"])
        except BadLength as error:
            await _answer(send, 400, str(error))
            return
        if length is not None and length > self.max_bytes:
            await _answer(send, 413, _too_large(self.max_bytes, f"{length} bytes declared"))
            return
        guard = _StreamGuard(receive, send, self.max_bytes)
        try:
            await self.app(scope, guard.receive, guard.send)
        except _StreamedTooMuch:
            if not guard.started:
                await guard.refuse()


class _StreamGuard:
    """Counts the body as the app reads it; past the limit it raises in the app and answers
    413 in place of whatever the app answers (FastAPI's body parser would say 400)."""

    def __init__(self, receive: Receive, send: Send, max_bytes: int) -> None:
        self._receive, self._send, self.max_bytes = receive, send, max_bytes
        self.received = 0
        self.exceeded = self.started = False

    async def receive(self) -> Message:
        message = await self._receive()
        if message["type"] == "http.request":
            self.received += len(message.get("body", b""))
            if self.received > self.max_bytes:
                self.exceeded = True
                raise _StreamedTooMuch
        return message

    async def send(self, message: Message) -> None:
        if message["type"] == "http.response.start":
            self.started = True
            if self.exceeded:
                await self.refuse()
                return
        if not self.exceeded:
            await self._send(message)

    async def refuse(self) -> None:
        await _answer(self._send, 413, _too_large(self.max_bytes, "more streamed"))


async def _answer(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail, "problems": []}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


async def read_body(request: Request, limit: int, what: str) -> bytes:
    """The whole body of ``request``, or :class:`TooLarge` as soon as it passes ``limit``."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise TooLarge(f"{what}: " + _too_large(limit, f"{declared} bytes declared"))
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise TooLarge(f"{what}: " + _too_large(limit, "more streamed"))
        chunks.append(chunk)
    return b"".join(chunks)
