"""Only the relay reaches viser's own port, and only values an input can hold reach the
callbacks behind it (app/web/server/viserguard.py)."""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Iterator
from typing import Any

import pytest
import viser
from fastapi.testclient import TestClient
from viser import _messages
from websockets.exceptions import ConnectionClosedError, InvalidStatus
from websockets.sync.client import connect

from app.web import WebSettings, create_app
from app.web.server.main import new_viser_server
from app.web.server.viserguard import RELAY_HEADER, relay_key

PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture
def keyed_server() -> Iterator[viser.ViserServer]:
    server = new_viser_server()
    yield server
    server.stop()


def _open(server: viser.ViserServer, headers: dict[str, str] | None = None) -> None:
    with connect(f"ws://127.0.0.1:{server.get_port()}", additional_headers=headers,
                 subprotocols=[PROTOCOL], open_timeout=5) as ws:  # type: ignore[list-item]
        assert ws.subprotocol == PROTOCOL


def test_viser_s_port_refuses_whoever_lacks_its_key(keyed_server: viser.ViserServer) -> None:
    """Straight to viser's port, the Origin and token checks of /viewer were skipped: any local
    user or a page probing loopback ports got a session."""
    key = relay_key(keyed_server)
    assert key and len(key) >= 32
    for headers in (None, {RELAY_HEADER: "guess"}, {RELAY_HEADER: key[:-1]},
                    {"Origin": "http://evil.example"}):
        with pytest.raises(InvalidStatus) as refused:
            _open(keyed_server, headers)
        assert refused.value.response.status_code == 403
    _open(keyed_server, {RELAY_HEADER: key})


def test_each_server_has_its_own_key() -> None:
    servers = [new_viser_server() for _ in range(2)]
    try:
        first, second = (relay_key(s) for s in servers)
        assert first != second
        with pytest.raises(InvalidStatus):
            _open(servers[1], {RELAY_HEADER: first or ""})
    finally:
        for server in servers:
            server.stop()


def test_the_public_viewer_still_relays() -> None:
    with TestClient(create_app(WebSettings(port=0, max_jobs=1))) as client, \
            client.websocket_connect("/viewer", subprotocols=[PROTOCOL]) as ws:
        assert ws.accepted_subprotocol == PROTOCOL


def _update(server: viser.ViserServer, handle: Any, value: Any, **extra: Any) -> None:
    """What a page sends when an input changes, handled as viser's event loop would."""
    message = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value, **extra})
    coroutine = server.gui._handle_gui_updates(0, message)  # type: ignore[attr-defined]
    asyncio.run_coroutine_threadsafe(coroutine, server.get_event_loop()).result(5)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "7", None, [1], {"x": 1}, True])
def test_a_value_no_input_of_its_kind_can_hold_is_dropped(
        keyed_server: viser.ViserServer, bad: Any, caplog: pytest.LogCaptureFixture) -> None:
    gui = keyed_server.gui
    inputs = [gui.add_slider("rho", min=0, max=30, step=1, initial_value=5),
              gui.add_number("sigma", initial_value=0.5, min=0.0, max=1.0),
              gui.add_number("Episodes", initial_value=100, min=1, max=100_000, step=1)]
    before = [i.value for i in inputs]
    called: list[Any] = []
    for handle in inputs:
        handle.on_update(lambda event: called.append(event))
    with caplog.at_level(logging.WARNING):
        for handle in inputs:
            _update(keyed_server, handle, bad)
    assert [i.value for i in inputs] == before
    assert not called
    assert [r for r in caplog.records if "ignored an update" in r.getMessage()]
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def test_a_number_past_an_input_s_end_is_clamped_to_it(keyed_server: viser.ViserServer) -> None:
    """The Episodes box's max (100,000) was not held by the server: 10**7 trained."""
    gui = keyed_server.gui
    episodes = gui.add_number("Episodes", initial_value=100, min=1, max=100_000, step=1)
    rho = gui.add_slider("rho", min=0, max=30, step=1, initial_value=5)
    _update(keyed_server, episodes, 1e308)
    assert episodes.value == 100_000
    _update(keyed_server, episodes, -5)
    assert episodes.value == 1
    _update(keyed_server, rho, 12)  # what the page sends for a good value goes through
    assert rho.value == 12


def test_other_inputs_take_only_their_own_kind(keyed_server: viser.ViserServer,
                                               caplog: pytest.LogCaptureFixture) -> None:
    gui = keyed_server.gui
    world = gui.add_dropdown("World", ("office", "loop"), initial_value="office")
    learn = gui.add_checkbox("Learn", True)
    name = gui.add_text("Name", "mine")
    for handle, bad in ((world, "../etc"), (world, 3), (learn, "false"), (learn, 0),
                        (name, 5), (name, "x" * 20_000)):
        before = handle.value
        _update(keyed_server, handle, bad)
        assert handle.value == before, (handle.label, bad)
    tools = gui.add_button_group("Tool", ("Select", "Wall"))
    button = gui.add_button("Go")
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        for handle, bad in ((tools, "Erase"), (tools, True), (button, "yes"), (button, 1)):
            _update(keyed_server, handle, bad)
        assert len([r for r in caplog.records if "ignored an update" in r.getMessage()]) == 4
        caplog.clear()
        _update(keyed_server, tools, "Wall")  # what viser's page sends for a click
        _update(keyed_server, button, True)
        assert not [r for r in caplog.records if "ignored an update" in r.getMessage()]
    _update(keyed_server, world, "loop")
    _update(keyed_server, learn, False)
    _update(keyed_server, name, "yours")
    assert (world.value, learn.value, name.value) == ("loop", False, "yours")


def test_an_update_of_anything_but_the_value_is_dropped(keyed_server: viser.ViserServer) -> None:
    """viser's page sends only ``value``; ``label`` or a made-up prop raised in viser."""
    slider = keyed_server.gui.add_slider("rho", min=0, max=30, step=1, initial_value=5)
    _update(keyed_server, slider, 7, label="hacked")
    _update(keyed_server, slider, 8, made_up=1)
    assert (slider.value, slider.label) == (5, "rho")


@pytest.mark.parametrize("frame", [b"\x00\x01garbage", "a text frame", b"\x81\xa4type\xa3Bad"],
                         ids=["not-msgpack", "text", "unknown-type"])
def test_a_frame_viser_cannot_read_is_one_warning_line(
        keyed_server: viser.ViserServer, caplog: pytest.LogCaptureFixture,
        frame: bytes | str) -> None:
    """Each gave viser's "connection handler failed" with a traceback in the server's log."""
    with caplog.at_level(logging.INFO, logger="websockets.server"), connect(
            f"ws://127.0.0.1:{keyed_server.get_port()}", subprotocols=[PROTOCOL],  # type: ignore[list-item]
            additional_headers={RELAY_HEADER: relay_key(keyed_server) or ""},
            open_timeout=5) as ws:
        ws.send(frame)
        with pytest.raises(ConnectionClosedError):  # viser closes the connection (1011)
            while True:
                ws.recv(timeout=5)
    records = [r for r in caplog.records if r.name == "websockets.server"
               and r.levelno >= logging.WARNING]
    assert len(records) == 1, [r.getMessage() for r in records]
    (record,) = records
    assert record.levelno == logging.WARNING and record.exc_info is None
    assert "sent a message viser cannot read" in record.getMessage()


def test_other_handler_failures_keep_their_traceback() -> None:
    from app.web.server.viserguard import UnreadableFrames

    try:
        raise RuntimeError("a bug of ours")
    except RuntimeError as error:
        record = logging.LogRecord("websockets.server", logging.ERROR, __file__, 1,
                                   "connection handler failed", (), (type(error), error,
                                                                     error.__traceback__))
    assert UnreadableFrames().filter(record)
    assert record.levelno == logging.ERROR and record.exc_info is not None
