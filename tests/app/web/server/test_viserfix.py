"""app.web.server.viserfix: viser's message buffers wake their waiters only on their own loop."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator

import pytest
from viser import _messages
from viser.infra._async_message_buffer import AsyncMessageBuffer

from app.web.server.viserfix import LoopBoundEvent, install


@pytest.fixture
def loop() -> Iterator[asyncio.AbstractEventLoop]:
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    yield loop
    loop.call_soon_threadsafe(loop.stop)
    thread.join(5)
    loop.close()


def _waiter(loop: asyncio.AbstractEventLoop, event: asyncio.Event) -> threading.Event:
    woke, before = threading.Event(), len(event._waiters)

    async def wait() -> None:
        await event.wait()
        woke.set()

    asyncio.run_coroutine_threadsafe(wait(), loop)
    for _ in range(500):  # until its future is among the event's waiters
        if len(event._waiters) > before:
            return woke
        threading.Event().wait(0.01)
    raise AssertionError("the waiter did not start")


def test_a_set_from_another_thread_only_marks_the_event(
        loop: asyncio.AbstractEventLoop) -> None:
    event = LoopBoundEvent(loop)
    woke = _waiter(loop, event)
    (future,) = event._waiters
    event.set()  # this thread: viser's push, before its call_soon_threadsafe
    assert event.is_set()  # what viser reads at once
    assert not future.done()  # asyncio.Event.set would have resolved it from this thread
    assert not woke.wait(0.2)
    loop.call_soon_threadsafe(event.set)  # what viser does next
    assert woke.wait(5)


def test_viser_buffers_get_the_event_and_a_push_from_a_thread_still_wakes_the_loop(
        loop: asyncio.AbstractEventLoop) -> None:
    install()
    install()  # idempotent
    buffer = AsyncMessageBuffer(loop, persistent_messages=False)
    assert isinstance(buffer.message_event, LoopBoundEvent)
    woke = _waiter(loop, buffer.message_event)
    buffer.push(_messages.RemoveSceneNodeMessage(name="/nothing"))
    assert woke.wait(5)
    # inside an atomic block the loop is woken when it ends
    buffer.message_event.clear()
    woke = _waiter(loop, buffer.message_event)
    buffer.atomic_start()
    buffer.push(_messages.RemoveSceneNodeMessage(name="/nothing"))
    assert not woke.wait(0.3)
    buffer.atomic_end()
    assert woke.wait(5)


def test_every_window_loop_waiting_on_a_shared_buffer_wakes_and_closing_wakes_them_too(
        loop: asyncio.AbstractEventLoop) -> None:
    # the broadcast buffer: one event, one waiter per connected tab
    install()
    buffer = AsyncMessageBuffer(loop, persistent_messages=True)
    woken = [_waiter(loop, buffer.message_event) for _ in range(3)]
    buffer.push(_messages.RemoveSceneNodeMessage(name="/nothing"))
    assert all(w.wait(5) for w in woken)
    buffer.message_event.clear()
    parked = _waiter(loop, buffer.message_event)
    buffer.set_done()  # a closing connection: its generator must not stay parked
    assert parked.wait(5)
