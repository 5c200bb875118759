"""What the API's handlers depend on, as ``Annotated`` aliases: the storage, write access.

:class:`ApiState` is built once by ``app.web.server.main.create_app`` and kept on ``app.state.api``.
Writes (POST, PUT, DELETE) take :data:`WriteAccess`: open when the server listens on a
loopback address and no token is set; otherwise they need ``Authorization: Bearer <token>``,
compared in constant time. A write from another site's page (a foreign ``Origin``) is refused
whatever its token. Reads stay open.
"""

from __future__ import annotations

import ipaddress
import secrets
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from app.api.guard import foreign_origin
from app.storage import Storage
from app.storage_rules import check_name
from sim.world import NAME_PATTERN

_bearer = HTTPBearer(
    auto_error=False,
    scheme_name="token",
    description="Needed for POST, PUT and DELETE when the server is not bound to 127.0.0.1 "
    "(or was started with --token): 'Authorization: Bearer <token>'.",
)


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine (127.0.0.0/8, ::1,
    localhost). Any other name or address, including 0.0.0.0, counts as a network."""
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class ApiState:
    storage: Storage
    host: str
    token: str | None
    on_worlds_changed: Callable[[], object] | None = None
    """Called after a world was saved or deleted (the open panels' world lists follow)."""

    def worlds_changed(self) -> None:
        if self.on_worlds_changed is not None:
            self.on_worlds_changed()

    @property
    def writes_open(self) -> bool:
        """Writes need no token: loopback only, and nobody asked for one."""
        return self.token is None and is_loopback(self.host)

    def token_ok(self, presented: str | None) -> bool:
        """Whether ``presented`` is this server's token (constant-time comparison)."""
        return self.token is not None and same_token(presented, self.token)


def same_token(presented: str | None, expected: str) -> bool:
    """Whether ``presented`` is ``expected``, compared in constant time. As bytes: on ``str``
    :func:`secrets.compare_digest` raises for any non-ASCII character, which anyone can type."""
    return presented is not None and secrets.compare_digest(presented.encode(), expected.encode())


def get_api_state(request: Request) -> ApiState:
    state: ApiState = request.app.state.api
    return state


State = Annotated[ApiState, Depends(get_api_state)]


def get_storage(state: State) -> Storage:
    return state.storage


StorageDep = Annotated[Storage, Depends(get_storage)]


def require_write_access(
    request: Request,
    state: State,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """403/401 unless this request may write (see the module docstring)."""
    origin = foreign_origin(request.headers)
    if origin is not None:
        raise HTTPException(
            403, f"cross-site write refused: the request comes from a page of {origin[:100]!r}, "
            f"not of this server ({request.headers.get('host', '')[:100]})")
    if state.writes_open:
        return
    if state.token is None:  # bound to a network without a token: fail closed
        raise HTTPException(
            403, f"writes are disabled: the server listens on {state.host} without a token "
            "(start it with --token, or let rlpr-lab serve generate one)")
    if credentials is None:
        raise HTTPException(
            401, "this server needs a token for writes: send 'Authorization: Bearer <token>' "
            "(the token is printed when the server starts)",
            headers={"WWW-Authenticate": "Bearer"})
    if not state.token_ok(credentials.credentials):
        raise HTTPException(403, "wrong token", headers={"WWW-Authenticate": "Bearer"})


WriteAccess = Depends(require_write_access)
"""Put into a write route's ``dependencies=[...]``."""


def name_check(kind: str, stored_as: str = "") -> Callable[[Request, str], str]:
    """The dependency of a ``{name}`` path parameter of ``kind`` (world, policy, run), for
    ``Annotated[str, Depends(name_check(kind))]``: documented with the safe-name pattern and
    checked by :func:`app.storage_rules.check_name` before any body is read."""
    note = f" (stored as {stored_as})" if stored_as else ""
    described = Path(description=f"A {kind} name: lower-case letters, digits, '-' and '_', 1 "
                     f"to 64 characters{note}.", json_schema_extra={"pattern": NAME_PATTERN})

    def checked(request: Request, name: str = described) -> str:
        # a reserved name is a conflict for a write, and not there for a read or a delete
        return check_name(name, kind, to_read=request.method in ("GET", "HEAD", "DELETE"))

    return checked
