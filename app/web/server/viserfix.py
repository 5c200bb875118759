"""A fix for viser 1.1.1's message buffers: their event is set from other threads.

``AsyncMessageBuffer.push`` runs in whatever thread queues a message (our painting threads,
viser's callback pool). It calls ``message_event.set()`` on an ``asyncio.Event`` right there,
then wakes the buffer's event loop with ``call_soon_threadsafe(message_event.set)`` (at once,
or at the end of an ``atomic()`` block). ``asyncio.Event.set`` walks the event's waiters and
resolves their futures: from a foreign thread that races with the loop thread adding and
removing waiters, and resolves futures outside their loop. The soak test's server log once
showed it (``RuntimeError: deque mutated during iteration`` in ``Event.set``, a frame lost),
with viser's loop on uvloop, where a future resolved outside its loop also touches libuv from
the wrong thread (docs/web.md).

:class:`LoopBoundEvent` does in another thread only what viser reads at once: it marks the
event set. On its loop's thread, where the ``call_soon_threadsafe`` that always follows runs
it, ``set()`` wakes the waiters even when the flag is set already. :func:`install` gives every
buffer viser makes from then on such an event.
"""

from __future__ import annotations

import asyncio
from typing import Any

from viser.infra import _async_message_buffer

_INSTALLED = "_rlpr_loop_bound_event"


class LoopBoundEvent(asyncio.Event):
    """An ``asyncio.Event`` that only its own loop's thread wakes waiters of."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self._home = loop

    def set(self) -> None:
        self._value = True
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is not self._home:
            return  # the buffer's call_soon_threadsafe(set) wakes the waiters on the loop
        for future in self._waiters:
            if not future.done():
                future.set_result(True)


def install() -> None:
    """Make every ``AsyncMessageBuffer`` created from now on use a :class:`LoopBoundEvent`
    (idempotent; viser's version is pinned, and ``tests/app/web/server/test_viserfix.py`` checks
    that its buffer still looks as this expects)."""
    cls: Any = _async_message_buffer.AsyncMessageBuffer
    if getattr(cls, _INSTALLED, False):
        return
    original = cls.__init__

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        self.message_event = LoopBoundEvent(self.event_loop)

    cls.__init__ = __init__
    setattr(cls, _INSTALLED, True)
