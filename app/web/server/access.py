"""Who may open the viewer: its websocket steers a session and, through the panel, saves
policies and queues training, so it is a write like ``POST /api/...`` (docs/api.md).

- The websocket's ``Origin`` must be this server's own (no cross-site websocket hijacking: any
  page a person visits could otherwise open ``ws://127.0.0.1:8000/viewer``). No ``Origin``
  (a non-browser client) is fine under the same token rule as below.
- Where writes need the token (``--token``, or any non-loopback ``--host``), the websocket
  needs it too: the cookie that visiting ``/?token=TOKEN`` sets (HttpOnly, SameSite=Strict),
  a ``?token=`` query parameter, or ``Authorization: Bearer``. The pages ``/`` and
  ``/viewer/`` show a short notice with a token field instead of the viewer until then.
- On loopback without a token nothing is asked.
"""

from __future__ import annotations

import html

from fastapi import Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.api.deps import ApiState
from app.api.guard import foreign_origin

TOKEN_COOKIE = "rlpr_lab_token"


def _bearer(authorization: str | None) -> str | None:
    if authorization is None:
        return None
    scheme, _, value = authorization.partition(" ")
    return value.strip() if scheme.lower() == "bearer" else None


class ViewerAccess:
    """The checks of the module docstring for one app (its :class:`ApiState`)."""

    def __init__(self, state: ApiState) -> None:
        self.state = state

    def _token_ok(self, *presented: str | None) -> bool:
        return any(self.state.token_ok(value) for value in presented)

    def page(self, request: Request) -> Response | None:
        """None when the page may be served as it is; else the answer to send instead (a
        redirect that sets the cookie, or a notice asking for the token)."""
        token = request.query_params.get("token")
        if token is not None:
            if self.state.writes_open or self._token_ok(token):
                answer = RedirectResponse(request.url.path, status_code=303)  # token out of the URL
                if not self.state.writes_open:
                    answer.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict",
                                      secure=request.url.scheme == "https")
                return answer
            return _notice(403, "Wrong token.", self.state)
        if self.state.writes_open or self._token_ok(request.cookies.get(TOKEN_COOKIE)):
            return None
        return _notice(401, "This server needs its token.", self.state)

    def refuse_socket(self, websocket: WebSocket) -> str | None:
        """Why ``websocket`` may not open the viewer, or None when it may."""
        origin = foreign_origin(websocket.headers)
        if origin is not None:
            return f"cross-site viewer refused (Origin {origin[:60]!r})"
        if self.state.writes_open:
            return None
        if self._token_ok(websocket.query_params.get("token"),
                          websocket.cookies.get(TOKEN_COOKIE),
                          _bearer(websocket.headers.get("authorization"))):
            return None
        return "this server needs its token: open /?token=TOKEN"


def _notice(status: int, headline: str, state: ApiState) -> HTMLResponse:
    if state.token is None:
        how = (f"It listens on {html.escape(state.host)} without a token, so the viewer is "
               "off: start it with <code>--token</code> (or let <code>rlpr-lab serve</code> "
               "generate one).")
        form = ""
    else:
        how = ("Enter the token <code>rlpr-lab serve</code> printed when it started (or open "
               "<code>/?token=TOKEN</code>); this browser then keeps it until it closes.")
        form = ('<form method="get" action="/"><input name="token" type="password" '
                'autocomplete="off" aria-label="token" autofocus> <button>Open</button></form>')
    body = (f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>RLPR Lab'
            f'</title><link rel="stylesheet" href="/static/app.css"></head><body>'
            f'<main style="padding:2em"><h1>RLPR Lab</h1><p><strong>{headline}</strong> '
            f'{how}</p>{form}</main></body></html>')
    return HTMLResponse(body, status_code=status, headers={"Cache-Control": "no-store"})
