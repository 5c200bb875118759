"""What a serving process does so that tabs leaving do not stall the tabs that stay
(app.web.server.memory; docs/web.md, "Tabs leaving"): it keeps its startup heap out of later
collections, and gives a class's memory back once after the last tab of a burst has left,
not once per tab."""

from __future__ import annotations

import gc
import threading
import time
import weakref
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

import app.web.server.hub as hub_module
import app.web.server.main as main_module
from app.web import WebSettings, create_app
from app.web.server.main import start_context, stop_context
from app.web.server.memory import freeze_startup_heap
from app.web.session.world_view import load_world_view
from bench.clients import camera_message


def wait_for(check: Callable[[], Any], what: str, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


@contextmanager
def tab(client: TestClient) -> Iterator[None]:
    """A viewer websocket that viser takes for a tab (it starts one on the camera message)."""
    with client.websocket_connect("/viewer", subprotocols=["viser-v1.1.1"]) as websocket:
        websocket.receive_bytes()
        websocket.send_bytes(camera_message())
        yield


class _Gui:
    def __init__(self, gate: threading.Event) -> None:
        self.gate, self.waiting = gate, threading.Event()

    def add_markdown(self, _content: str, **_: Any) -> None:
        self.waiting.set()
        self.gate.wait(20.0)


class _FullServerTab:
    """A tab beyond the session cap: the hub tells it so in its setup thread, and this one's
    notice holds that thread until ``gate`` is set."""

    client_id = 10_001

    def __init__(self, gate: threading.Event) -> None:
        self.gui = _Gui(gate)


def test_tabs_leaving_together_give_memory_back_once_after_the_last(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    releases: list[float] = []
    monkeypatch.setattr(hub_module, "release_memory", lambda: releases.append(time.monotonic()))
    settings = WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data", max_sessions=3)
    with TestClient(create_app(settings)) as client:
        hub = client.app.state.context.hub  # type: ignore[attr-defined]
        with tab(client):
            wait_for(lambda: len(hub.sessions()) == 1, "a tab's session")
        wait_for(lambda: not hub.sessions() and releases, "the session freed, memory back")
        assert len(releases) == 1  # a tab leaving alone: at once

        gate = threading.Event()
        blocker = _FullServerTab(gate)
        with ExitStack() as tabs:
            for _ in range(3):
                tabs.enter_context(tab(client))
            wait_for(lambda: len(hub.sessions()) == 3, "three sessions")
            hub.on_connect(blocker)  # a fourth tab, told in the setup thread that none is left
            wait_for(blocker.gui.waiting.is_set, "the setup thread to be busy")
        # the three have closed; their steps wait behind the busy one
        wait_for(lambda: hub._setup_queued == 4, "the three disconnects queued")
        gate.set()
        wait_for(lambda: not hub.sessions() and hub._setup_queued == 0, "the sessions freed")
        assert len(releases) == 2  # one collection for the three, after the last


def test_a_serving_process_freezes_its_startup_heap(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    monkeypatch.setattr(main_module, "freeze_startup_heap", lambda: calls.append(1) or 0)
    world = load_world_view("office")
    for tune, expected in ((False, []), (True, [1])):
        settings = WebSettings(port=0, max_jobs=1, data_dir=tmp_path / "data",
                               tune_process=tune)
        context = start_context(settings, world)
        stop_context(context)
        assert calls == expected, tune  # only where it really serves (not in the tests)


class _Node:
    def __init__(self) -> None:
        self.me = self  # a cycle: only the collector frees it


def test_freezing_collects_first_then_keeps_survivors_out_of_collections() -> None:
    garbage, kept = _Node(), _Node()
    dead = weakref.ref(garbage)
    del garbage
    try:
        frozen = freeze_startup_heap()
        assert dead() is None  # what was already garbage was collected, not frozen
        assert frozen > 0 and gc.get_freeze_count() > 0
        assert not any(o is kept for o in gc.get_objects())  # out of every later collection
        gc.collect()
        assert kept.me is kept
    finally:
        gc.unfreeze()
