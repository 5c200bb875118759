"""Error answers: one JSON shape (:class:`ErrorBody`), storage errors as 4xx, and a last-resort
handler that logs anything unexpected and answers 500 without a traceback.

The 500 handler is a safety net, not a plan: the fuzz test (tests/app/api/test_fuzz.py) checks that
no generated request reaches it.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException
from starlette.requests import ClientDisconnect

from app.storage_rules import (
    AlreadyExists,
    BadName,
    BrokenFile,
    InvalidContent,
    NotFound,
    ReadOnly,
    StorageError,
    TooLarge,
)

log = logging.getLogger("app.api")

_STATUS: dict[type[StorageError], int] = {
    BadName: 422, InvalidContent: 422, NotFound: 404, ReadOnly: 403, AlreadyExists: 409,
    TooLarge: 413, BrokenFile: 409,
}


class ProblemOut(BaseModel):
    location: str = Field(description="Where: a field path such as 'walls[3].end', or 'file'.")
    expected: str
    found: str


class ErrorBody(BaseModel):
    """What every error of the worlds, policies and runs routes answers."""

    detail: str = Field(description="One line naming the problem.")
    problems: list[ProblemOut] = Field(
        default_factory=list, description="For an invalid world: every problem, with its field."
    )


def error_response(status: int, detail: str, problems: list[ProblemOut] | None = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    body = ErrorBody(detail=detail, problems=problems or [])
    return JSONResponse(body.model_dump(), status_code=status, headers=headers)


def status_of(error: StorageError) -> int:
    for kind in type(error).__mro__:
        if kind in _STATUS:
            return _STATUS[kind]
    return 400


async def _storage_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, StorageError)
    problems = [ProblemOut(location=p.location, expected=p.expected, found=p.found)
                for p in error.problems]
    return error_response(status_of(error), str(error), problems)


def _location(loc: Sequence[object]) -> str:
    """``('body', 'walls', 3, 'end')`` -> ``'walls[3].end'``; the request's own part is named
    only when it is not the body (``'header x-presenter-token'``)."""
    parts = list(loc)
    prefix = ""
    if parts and parts[0] in ("path", "query", "header", "cookie"):
        prefix = f"{parts.pop(0)} "
    elif parts and parts[0] == "body":
        parts.pop(0)
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return prefix + (text or "body")


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _found(value: object) -> str:
    """What was sent, written as JSON writes it (null, true, "play"), cut to 80 characters.
    The answer carries it as text: a NaN sent (Python's parser takes it) is the text NaN,
    never a NaN in the answer's JSON, which would make the answer itself fail."""
    try:
        text = json.dumps(value, ensure_ascii=False, allow_nan=True, default=repr)
    except (ValueError, TypeError, RecursionError):
        text = repr(value)
    return _cut(text, 80)


async def _invalid_request(_request: Request, error: Exception) -> JSONResponse:
    """A request that fails its route's schema: 422 in the one error shape, its first problem
    in ``detail``. FastAPI's own answer repeats the input as JSON, which fails for NaN and
    Infinity (Python's JSON parser takes them) and answered 500."""
    assert isinstance(error, RequestValidationError)
    broken = next((item for item in error.errors() if item.get("type") == "json_invalid"), None)
    if broken is not None:  # not JSON at all: a 400 saying why, as for the other routes
        why = str((broken.get("ctx") or {}).get("error") or "not JSON").lower()
        at = broken.get("loc", ())[-1:]
        where = f" at character {at[0]}" if at and isinstance(at[0], int) else ""
        problem = ProblemOut(location="body", expected="JSON", found=f"{why}{where}")
        return error_response(400, f"body: expected JSON, found text that is not JSON "
                              f"({why}{where})", [problem])
    problems = [ProblemOut(location=_location(item.get("loc", ())),
                           expected=str(item.get("msg", "a valid value")).removeprefix(
                               "Value error, "),
                           found=_found(item.get("input")))
                for item in error.errors()] or [ProblemOut(location="body",
                                                           expected="a valid request",
                                                           found="?")]
    first = problems[0]
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    return error_response(422, f"{first.location}: {first.expected}{more}", problems)


async def _http_error(request: Request, error: Exception) -> Response:
    """FastAPI's 400 for a body it could not parse says only that; this one adds why (a
    5,000-digit number, bytes that are not UTF-8)."""
    assert isinstance(error, HTTPException)
    cause = error.__cause__
    if error.status_code == 400 and error.detail == "There was an error parsing the body" \
            and cause is not None:
        return error_response(400, f"the body is not valid JSON: {_cut(str(cause), 200)}")
    return await http_exception_handler(request, error)


async def _client_gone(request: Request, _error: Exception) -> Response:
    """The client hung up while sending its body: nobody is left to answer, nothing was kept
    (writes are atomic), and it is no error of the server's."""
    log.debug("client left during %s %s", request.method, request.url.path)
    return Response(status_code=400)


async def _unexpected(request: Request, error: Exception) -> JSONResponse:
    log.error("unexpected error in %s %s", request.method, request.url.path,
              exc_info=(type(error), error, error.__traceback__))
    return error_response(500, "internal error; the server log has the details")


def add_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(StorageError, _storage_error)
    app.add_exception_handler(RequestValidationError, _invalid_request)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(ClientDisconnect, _client_gone)
    app.add_exception_handler(Exception, _unexpected)


ERROR_RESPONSES: dict[int | str, dict[str, object]] = {
    code: {"model": ErrorBody, "description": text}
    for code, text in (
        (401, "a write without a token where one is needed"),
        (403, "a wrong token, a write from another site's page, or a built-in world"),
        (404, "no such world, policy or run"),
        (409, "the name is taken, reserved or built-in; or a stored file is broken"),
        (413, "the body is larger than the limit"),
        (415, "a write body without its Content-Type (application/json for a world, "
         "application/octet-stream for a policy)"),
        (422, "a bad name, or an invalid world or policy"),
    )
}
"""``responses=`` for the routes, so /docs shows the error shape."""
