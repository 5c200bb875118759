"""What viser 1.1.1 lets in, narrowed: only our relay reaches its port, and only values its
panel's inputs can hold reach our callbacks.

**The relay key.** viser listens on a loopback port of its own (one per worker), which the
public port's ``/viewer`` relays to after its checks (``Origin``, the API token: docs/api.md).
viser itself checks nothing, so any local user, or a web page probing loopback ports, could
talk to it straight and skip them. Every viser server made through :func:`keyed` refuses, with
a 403 before the websocket opens, a connection that does not carry its key in the
:data:`RELAY_HEADER` header; the relay sends it (``app/web/server/viewer.py``). The key is made per
server, kept in memory, and reaches a worker's front through their private pipe.

viser builds its ``websockets`` server in its own thread while its constructor waits, with no
hook for a check, so :func:`keyed` puts one in: while a keyed server is being made, the
``serve`` that viser's thread calls adds a ``process_request`` that checks the header before
viser's own (which serves files, not used here).

**The panel's values.** viser casts an input's new value with its type (``int(value)`` for an
integer slider) and passes it on unchecked: from a page that is not viser's client, a NaN, a
string or a number past the slider's end gave a traceback in the log for each message, and an
out-of-range count reached a training job. :func:`fit_value` takes what viser's own client can
send (a finite number within the input's bounds, clamped to them; an option of a dropdown; a
bool for a checkbox; text), and anything else is dropped with one warning line.

**Frames viser cannot read.** A websocket message that is not one of viser's (not msgpack, a
text frame, an unknown type) ends that connection inside viser's reader, and ``websockets``
logged it as "connection handler failed" with a traceback. :class:`UnreadableFrames` makes it
one warning line; a failure anywhere else keeps its traceback.
"""

from __future__ import annotations

import dataclasses
import http
import logging
import math
import secrets
import threading
import weakref
from collections.abc import Callable
from typing import Any

import viser
import websockets.asyncio.server
from viser import _gui_api, _messages
from viser.infra import _infra

from app.api.deps import same_token

log = logging.getLogger(__name__)

RELAY_HEADER = "X-RLPR-Relay"
_MAX_TEXT = 10_000  # characters of a text input

_making = threading.Lock()
_pending_key: str | None = None  # the key of the server being made (read in viser's thread)
_keys: weakref.WeakKeyDictionary[viser.ViserServer, str] = weakref.WeakKeyDictionary()
_real_serve = websockets.asyncio.server.serve
_REFUSED = object()


def keyed(make: Callable[[], viser.ViserServer]) -> viser.ViserServer:
    """``make()``, a viser server that only connections with its relay key (:func:`relay_key`)
    may open."""
    global _pending_key
    install()
    key = secrets.token_urlsafe(32)
    with _making:
        _pending_key = key
        try:
            server = make()  # returns once viser's thread serves (it waits for that)
        finally:
            _pending_key = None
    _keys[server] = key
    return server


def relay_key(server: viser.ViserServer) -> str | None:
    """The key connections to ``server`` must carry in :data:`RELAY_HEADER` (None: none)."""
    return _keys.get(server)


def relay_headers(key: str | None) -> dict[str, str]:
    return {} if key is None else {RELAY_HEADER: key}


def _serve(handler: Any, *args: Any, **kwargs: Any) -> Any:
    key = _pending_key
    if key is not None and getattr(handler, "__module__", None) == _infra.__name__:
        viser_own = kwargs.get("process_request")

        def process_request(connection: Any, request: Any) -> Any:
            if not same_token(request.headers.get(RELAY_HEADER), key):
                return connection.respond(http.HTTPStatus.FORBIDDEN,
                                          "only the RLPR Lab server's /viewer connects here\n")
            return None if viser_own is None else viser_own(connection, request)

        kwargs["process_request"] = process_request
    return _real_serve(handler, *args, **kwargs)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def fit_value(state: Any, value: Any) -> Any:
    """``value`` made fit for the input whose state is ``state``, or ``_REFUSED``."""
    current = state.value
    props = getattr(state, "props", None)  # the input's label, bounds, options
    if getattr(state, "is_button", False):  # a button sends True, a button group its option
        options = getattr(props, "options", None)
        ok = value is True if options is None else isinstance(value, str) and value in options
        return value if ok else _REFUSED
    if isinstance(current, bool):
        return value if isinstance(value, bool) else _REFUSED
    if isinstance(current, int | float):
        if not _number(value):
            return _REFUSED
        low: Any = getattr(props, "min", None)
        high: Any = getattr(props, "max", None)
        if _number(low):
            value = max(value, low)
        if _number(high):
            value = min(value, high)
        return value
    if isinstance(current, str):
        options = getattr(props, "options", None)
        if not isinstance(value, str) or len(value) > _MAX_TEXT:
            return _REFUSED
        return value if options is None or value in options else _REFUSED
    if isinstance(current, tuple):
        if not isinstance(value, list | tuple) or len(value) != len(current):
            return _REFUSED
        if all(_number(x) for x in current):
            return list(value) if all(_number(x) for x in value) else _REFUSED
    return value


class UnreadableFrames(logging.Filter):
    """On ``websockets.server``: "connection handler failed" because viser could not read a
    message a client sent becomes one warning line, without the traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        error = record.exc_info[1] if record.exc_info else None
        if error is None or not _raised_reading(error):
            return True
        what = (str(error) or "a text frame, not a binary one"
                if isinstance(error, AssertionError) else str(error))
        record.msg, record.args = ("closed a viewer connection that sent a message viser "
                                   "cannot read (%s: %.120s)", (type(error).__name__, what))
        record.levelno, record.levelname = logging.WARNING, "WARNING"
        record.exc_info = record.exc_text = None
        return True


def _raised_reading(error: BaseException) -> bool:
    """Whether ``error`` came out of viser's reading of a client's message."""
    frames = []
    tb = error.__traceback__
    while tb is not None:
        frames.append(tb.tb_frame.f_code.co_name)
        tb = tb.tb_next
    return bool(frames) and "_message_consumer" in frames and frames[-1] in (
        "_message_consumer", "deserialize")


def install() -> None:
    """Put the relay key's check into viser's ``serve``, the value check before viser's
    handling of panel updates and :class:`UnreadableFrames` on its log (idempotent)."""
    if getattr(_gui_api.GuiApi, "_rlpr_guarded", False):
        return
    logging.getLogger("websockets.server").addFilter(UnreadableFrames())
    # viser's module calls websockets.asyncio.server.serve by that path: swap it there only
    _infra.websockets = _ModuleWithServe(_infra.websockets)  # type: ignore[assignment]
    original = _gui_api.GuiApi._handle_gui_updates

    async def handle(self: Any, client_id: Any, message: _messages.GuiUpdateMessage) -> None:
        handle_ = self._gui_input_handle_from_uuid.get(message.uuid, None)
        if handle_ is not None:
            updates = message.updates
            fitted = (fit_value(handle_._impl, updates["value"])
                      if isinstance(updates, dict) and set(updates) == {"value"} else _REFUSED)
            if fitted is _REFUSED:
                label = getattr(getattr(handle_._impl, "props", None), "label", "?")
                log.warning("client %s: ignored an update of %r that its input cannot hold: "
                            "%.80r", client_id, label, updates)
                return
            message = dataclasses.replace(message, updates={"value": fitted})
        await original(self, client_id, message)

    # viser registers its handler when a server is made: patched before any is
    _gui_api.GuiApi._handle_gui_updates = handle  # type: ignore[method-assign]
    _gui_api.GuiApi._rlpr_guarded = True  # type: ignore[attr-defined]


class _ModuleWithServe:
    """``websockets`` as viser's module sees it: the same, but ``.asyncio.server.serve`` is
    :func:`_serve`."""

    def __init__(self, module: Any) -> None:
        self._module = module
        self.asyncio = _Namespace(module.asyncio, server=_Namespace(module.asyncio.server,
                                                                      serve=_serve))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._module, name)


class _Namespace:
    def __init__(self, inner: Any, **overrides: Any) -> None:
        self._inner = inner
        self.__dict__.update(overrides)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

