"""One session = one world, one robot and its learner, owned by one thread.

GUI callbacks and REST handlers never touch the learner: they :meth:`Session.send` a
command (:mod:`app.web.session.inbox`) and get a future of the resulting state
(:class:`~app.web.session.session_state.SessionState`). The session thread steps the learner
(a :class:`app.web.session.live_agent.LiveAgent`: Q(lambda) in learn mode, greedy in test mode)
as fast as the chosen speed asks and publishes visual frames at most ``frame_rate`` times per
second of wall clock, whatever the simulation speed.

This module holds the thread: its loop, the stepping and the frame clock's turns. How it carries
out each command is :mod:`app.web.session.session_commands`; the state it reports and the frames
it publishes are built by :mod:`app.web.session.session_state`.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

from app.web.session.frameclock import FrameClock
from app.web.session.inbox import Call, Command, SetView
from app.web.session.learner import Learner
from app.web.session.qmap import QMap
from app.web.session.session_commands import SessionCommands
from app.web.session.session_reading import learn_under, sim_under
from app.web.session.session_state import Publisher, SessionSnapshots, SessionState
from app.web.session.world_view import WorldView
from rlpr.qlambda import LearnConfig
from rlpr.readings import DEFAULT_READING, get_reading
from rlpr.regions import Variant
from sim.config import SimConfig

__all__ = ["Session"]

log = logging.getLogger(__name__)
T = TypeVar("T")

MAX_TRAIL = 2000
_BURST_SECONDS = 0.01  # longest stretch of unthrottled stepping between queue checks
_YIELD_SECONDS = 0.002
"""Flat out, the session thread sleeps this long after each burst: without it, it holds
the GIL so much that viser's and uvicorn's event loops cannot send the frames. Measured
(rlpr-lab bench --only web, idle 2-core machine): without it one client got ~12 frames/s and
twenty viewers of a shared session ~1; with it 30 and 29.6, at ~15,500 steps/s."""
_FLAT_OUT_STEPS = 16  # flat out, steps per compiled burst between checks of the clock and queue


class Session(SessionCommands, SessionSnapshots):
    """Owns a learner in its own thread; everything else talks to it through commands."""

    def __init__(
        self,
        session_id: str,
        world: WorldView,
        *,
        config: SimConfig | None = None,
        learn: LearnConfig | None = None,
        variant: Variant = "eq1",
        seed: int = 0,
        frame_rate: float = 30.0,
        publish: Publisher | None = None,
        clock: FrameClock | None = None,
        reading: str = DEFAULT_READING,
        on_reading_change: Callable[[str], object] | None = None,
    ) -> None:
        """``clock``: the frame clock this session paints through, shared by every session
        of the process (fair turns, one rate for all); by default one of its own at
        ``frame_rate``. ``reading``: the named reading the session simulates and learns
        under (ValueError naming the known ones for another name); ``config`` and ``learn``
        give the rest (noise, learner parameters; default: the reading's).
        ``on_reading_change(name)`` runs in the session thread after the reading changed
        (the hub cancels the session's background training there: its table would not fit)."""
        self.id = session_id
        self._seed = seed
        chosen = get_reading(reading)
        self._learner = Learner.create(
            world, sim_under(chosen, config or chosen.sim()),
            learn_under(chosen, learn or chosen.learn()), variant=variant, seed=seed,
            reading=reading)
        self._on_reading_change = on_reading_change
        self._reading_note = ""
        self._publish = publish
        self._clock = clock or FrameClock(frame_rate)
        self._commanded = True  # a command changed something since the last frame
        self._queue: queue.Queue[tuple[Command, Future[SessionState]] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._closed = False
        self._playing = False
        self._speed: float | None = 10.0
        self._return = 0.0
        self._total = 0
        self._frames = 0
        self._play_origin = 0.0
        self._play_done = 0
        self._view = SetView()
        self._map: QMap | None = None
        self._map_sent = True
        self._map_stamp: tuple[Any, ...] = ()
        self._map_time = 0.0
        self._new_episode()
        self._state = self._snapshot()
        self._thread = threading.Thread(target=self._run, name=f"session-{session_id}", daemon=True)

    # --- the public side (any thread) --------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread; pending commands are cancelled."""
        with self._lock:
            self._closed = True
            self._queue.put(None)
        if self._thread.is_alive():
            self._thread.join(timeout)

    def send(self, command: Command) -> Future[SessionState]:
        """Queue ``command``; the future gets the state after it (cancelled once closed)."""
        future: Future[SessionState] = Future()
        with self._lock:
            if self._closed:
                future.cancel()
            else:
                self._queue.put((command, future))
        return future

    def call(self, fn: Callable[[Learner], T]) -> Future[T]:
        """Run ``fn(learner)`` in the session thread, between two steps."""
        result: Future[T] = Future()
        if self.send(Call(fn, result)).cancelled():
            result.cancel()
        return result

    @property
    def world(self) -> WorldView:
        return self._learner.world

    @property
    def config(self) -> SimConfig:
        """The simulator config in use (the state's copy: safe from any thread)."""
        return self.state.sim

    def set_publisher(self, publish: Publisher) -> None:
        """Where frames go; set before :meth:`start`."""
        self._publish = publish

    @property
    def state(self) -> SessionState:
        with self._lock:
            return self._state

    # --- the session thread ------------------------------------------------------------
    def _run(self) -> None:
        next_frame = 0.0
        dirty = True
        while True:
            now = time.monotonic()
            answered = False  # a command was applied in this pass
            try:
                item = self._queue.get(timeout=self._wait_time(now, next_frame, dirty))
            except queue.Empty:
                pass
            else:
                if item is None:
                    break
                answered = self._apply(*item)
                if answered:
                    dirty = self._commanded = True
            # What a person did is drawn at once, not in the next frame slot (up to a frame
            # interval later) and not after a flat-out burst of steps: the slider latency.
            at_once = answered and self._queue.empty()
            if self._playing and not at_once:
                dirty |= self._play(next_frame)
            now = time.monotonic()
            if dirty and (at_once or now >= next_frame) and self._queue.empty():
                started = self._emit_frame(due=now if at_once else max(next_frame, now))
                next_frame, dirty = started + self._clock.interval, False
        self._cancel_pending()

    def _wait_time(self, now: float, next_frame: float, dirty: bool) -> float:
        """Until the next command, frame or step. At a finite speed, steps that fall due
        before the next frame wait for it and are taken together (a frame shows them all at
        once anyway; the step count follows the wall clock all the same): one wake-up per
        frame, not one per step."""
        waits = [1.0]
        frame_wait = next_frame - now
        if dirty:
            waits.append(frame_wait)
        if self._playing:
            if self._speed is None:
                waits.append(_YIELD_SECONDS)
            else:
                step_wait = self._play_origin + (self._play_done + 1) / self._speed - now
                waits.append(max(step_wait, frame_wait))
        return max(0.0, min(waits))

    def _apply(self, command: Command, future: Future[SessionState]) -> bool:
        if not future.set_running_or_notify_cancel():
            return False
        try:
            self._execute(command)
        except Exception as error:
            log.exception("session %s: %r failed", self.id, command)
            self._playing = False
            future.set_exception(error)
            if isinstance(command, Call):
                command.result.set_exception(error)
            return True
        state = self._snapshot()
        with self._lock:
            self._state = state
        future.set_result(state)
        return True

    def _restart_clock(self) -> None:
        self._play_origin, self._play_done = time.monotonic(), 0

    def _play(self, next_frame: float) -> bool:
        """Take the steps that are due; True if anything changed. Flat out, a burst ends
        when a command waits, after _BURST_SECONDS, or when the next frame is due."""
        start = time.monotonic()
        if self._speed is None:
            taken = 0
            end = min(start + _BURST_SECONDS, max(next_frame, start + 0.001))
            while self._queue.empty() and time.monotonic() < end:
                self._advance_many(_FLAT_OUT_STEPS)
                taken += 1
            return taken > 0
        due = int((start - self._play_origin) * self._speed) - self._play_done
        # fell behind (a slow simulation, a starved thread): don't try to catch up; steps
        # wait up to a frame interval by design (see _wait_time)
        if due > max(1, self._speed * max(0.25, 2 * self._clock.interval)):
            self._restart_clock()
            due = 1
        self._advance_many(due)
        self._play_done += max(due, 0)
        return due > 0

    def _advance(self, action: int | None = None, learn: bool | None = None) -> None:
        if not self._learner.agent.episode_open:
            self._new_episode()
            return
        info = self._learner.step(MAX_TRAIL, action, learn=learn)
        self._return += float(info.reward)
        self._total += 1

    def _advance_many(self, count: int) -> None:
        """``count`` of :meth:`_advance` (the agent's own steps), the steps of each episode in
        one compiled burst."""
        while count > 0:
            if not self._learner.agent.episode_open:
                self._new_episode()
                count -= 1
                continue
            burst = self._learner.run(count, MAX_TRAIL)
            for reward in burst.rewards.tolist():
                self._return += reward
            self._total += burst.taken
            count -= burst.taken

    def _new_episode(self, pose: tuple[float, float, float] | None = None) -> None:
        self._learner.start_episode(pose)
        self._return = 0.0

    def _emit_frame(self, due: float) -> float:
        """Paint a frame in this session's turn of the frame clock (``due``: when it was due);
        returns when the turn began."""
        started = due

        def draw() -> None:
            nonlocal started
            started = time.monotonic()
            self._frames += 1
            state = self._snapshot()
            with self._lock:
                self._state = state
            if self._publish is None:
                return
            try:
                frame = self._frame(state)
                self._commanded = False
                self._publish(frame)
            except Exception:
                log.exception("session %s: publishing a frame failed", self.id)

        self._clock.paint(due, draw)
        return started

    def _cancel_pending(self) -> None:
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not None:
                item[1].cancel()
                if isinstance(item[0], Call):
                    item[0].result.cancel()

