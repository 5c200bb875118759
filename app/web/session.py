"""One session = one world, one robot (and later one learner), owned by one thread.

GUI callbacks and REST handlers never touch the simulator: they :meth:`Session.send` a
command and get a future of the resulting :class:`SessionState`. The session thread steps
the simulator as fast as the chosen speed asks and publishes visual frames at most
``frame_rate`` times per second of wall clock, whatever the simulation speed.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict

from app.web.worlds import WorldView
from sim.config import FORWARD, RUNNING, STATUS_NAMES, TURN_LEFT, TURN_RIGHT, SimConfig
from sim.simulator import Simulator

log = logging.getLogger(__name__)

MAX_TRAIL = 2000
_BURST_SECONDS = 0.02  # longest stretch of unthrottled stepping between queue checks


@dataclass(frozen=True)
class Play:
    """Run continuously at the session's speed."""


@dataclass(frozen=True)
class Pause:
    """Stop running; single steps still work."""


@dataclass(frozen=True)
class Step:
    """Take ``count`` steps now (a finished episode is reset first)."""

    count: int = 1


@dataclass(frozen=True)
class Reset:
    """Start a new episode from a random start."""


@dataclass(frozen=True)
class SetSpeed:
    """Steps per second while playing; None = as fast as possible."""

    steps_per_second: float | None


@dataclass(frozen=True)
class SetConfig:
    """Use a new simulator config from the next step on (rho, sigma, ...)."""

    config: SimConfig


Command = Play | Pause | Step | Reset | SetSpeed | SetConfig


class SessionState(BaseModel):
    """A snapshot of a session, as the REST API reports it."""

    model_config = ConfigDict(frozen=True)

    id: str
    world: str
    world_source: str
    pose: tuple[float, float, float]
    steps: int  # steps in the current episode
    episode: int
    status: str  # running / goal / collision / timeout
    episode_return: float
    total_steps: int
    playing: bool
    steps_per_second: float | None
    frames: int  # visual frames published


@dataclass(frozen=True)
class Frame:
    """What a view draws: the state plus the episode's path."""

    state: SessionState
    trail: np.ndarray = field(repr=False)  # (k, 2)


Publisher = Callable[[Frame], None]


class RandomWalk:
    """Placeholder driver until the learner exists: mostly forward, sometimes a turn."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def choose(self) -> int:
        return int(self._rng.choice([FORWARD, TURN_LEFT, TURN_RIGHT], p=[0.6, 0.2, 0.2]))


class Session:
    """Owns a simulator in its own thread; everything else talks to it through commands."""

    def __init__(
        self,
        session_id: str,
        world: WorldView,
        *,
        config: SimConfig | None = None,
        seed: int = 0,
        frame_rate: float = 30.0,
        publish: Publisher | None = None,
    ) -> None:
        self.id = session_id
        self.world = world
        self._config = config or SimConfig()
        self._sim = Simulator(world.world, self._config, seed)
        self._driver = RandomWalk(seed + 1)
        self._publish = publish
        self._frame_interval = 1.0 / frame_rate
        self._queue: queue.Queue[tuple[Command, Future[SessionState]] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._closed = False
        self._playing = False
        self._speed: float | None = 10.0
        self._status = RUNNING
        self._episode = 0
        self._return = 0.0
        self._total = 0
        self._frames = 0
        self._trail: list[tuple[float, float]] = []
        self._play_origin = 0.0
        self._play_done = 0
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

    @property
    def config(self) -> SimConfig:
        return self._config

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
            try:
                item = self._queue.get(timeout=self._wait_time(now, next_frame, dirty))
            except queue.Empty:
                pass
            else:
                if item is None:
                    break
                dirty |= self._apply(*item)
            if self._playing:
                dirty |= self._play()
            now = time.monotonic()
            if dirty and now >= next_frame:
                self._emit_frame()
                next_frame, dirty = now + self._frame_interval, False
        self._cancel_pending()

    def _wait_time(self, now: float, next_frame: float, dirty: bool) -> float:
        waits = [1.0]
        if dirty:
            waits.append(next_frame - now)
        if self._playing:
            if self._speed is None:
                waits.append(0.0)
            else:
                waits.append(self._play_origin + (self._play_done + 1) / self._speed - now)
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
            return True
        state = self._snapshot()
        with self._lock:
            self._state = state
        future.set_result(state)
        return True

    def _execute(self, command: Command) -> None:
        match command:
            case Play():
                self._playing = True
                self._restart_clock()
            case Pause():
                self._playing = False
            case Step(count=count):
                for _ in range(max(0, count)):
                    self._advance()
            case Reset():
                self._new_episode()
            case SetSpeed(steps_per_second=speed):
                self._speed = None if speed is None else max(0.1, float(speed))
                self._restart_clock()
            case SetConfig(config=config):
                self._config = config
                self._sim.set_config(config)

    def _restart_clock(self) -> None:
        self._play_origin, self._play_done = time.monotonic(), 0

    def _play(self) -> bool:
        """Take the steps that are due; True if anything changed."""
        start = time.monotonic()
        if self._speed is None:
            taken = 0
            while self._queue.empty() and time.monotonic() - start < _BURST_SECONDS:
                self._advance()
                taken += 1
            return taken > 0
        due = int((start - self._play_origin) * self._speed) - self._play_done
        if due > max(1, self._speed * 0.25):  # fell behind (slow sim): don't try to catch up
            self._restart_clock()
            due = 1
        for _ in range(due):
            self._advance()
        self._play_done += max(due, 0)
        return due > 0

    def _advance(self) -> None:
        if self._status != RUNNING:
            self._new_episode()
            return
        outcome = self._sim.step(self._driver.choose())
        self._status = int(outcome.status)
        self._return += float(outcome.reward)
        self._total += 1
        pose = self._sim.pose
        self._trail.append((float(pose[0]), float(pose[1])))
        if len(self._trail) > MAX_TRAIL:
            del self._trail[: len(self._trail) - MAX_TRAIL]

    def _new_episode(self) -> None:
        self._sim.reset()
        self._episode += 1
        self._status = RUNNING
        self._return = 0.0
        pose = self._sim.pose
        self._trail = [(float(pose[0]), float(pose[1]))]

    def _snapshot(self) -> SessionState:
        x, y, theta = (float(v) for v in self._sim.pose)
        return SessionState(
            id=self.id,
            world=self.world.name,
            world_source=self.world.source,
            pose=(x, y, theta),
            steps=int(self._sim.steps),
            episode=self._episode,
            status=STATUS_NAMES[self._status],
            episode_return=self._return,
            total_steps=self._total,
            playing=self._playing,
            steps_per_second=self._speed,
            frames=self._frames,
        )

    def _emit_frame(self) -> None:
        self._frames += 1
        state = self._snapshot()
        with self._lock:
            self._state = state
        if self._publish is None:
            return
        try:
            self._publish(Frame(state=state, trail=np.asarray(self._trail, dtype=np.float64)))
        except Exception:
            log.exception("session %s: publishing a frame failed", self.id)

    def _cancel_pending(self) -> None:
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not None:
                item[1].cancel()
