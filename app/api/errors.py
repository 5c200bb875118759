"""Error answers: one JSON shape (:class:`ErrorBody`), storage errors as 4xx, and a last-resort
handler that logs anything unexpected and answers 500 without a traceback.

The 500 handler is a safety net, not a plan: the fuzz test (tests/test_api_fuzz.py) checks that
no generated request reaches it.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from app.storage import (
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


async def _unexpected(request: Request, error: Exception) -> JSONResponse:
    log.error("unexpected error in %s %s", request.method, request.url.path,
              exc_info=(type(error), error, error.__traceback__))
    return error_response(500, "internal error; the server log has the details")


def add_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(StorageError, _storage_error)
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
