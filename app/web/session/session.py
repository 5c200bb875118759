"""One session = one world, one robot and its learner, owned by one thread.

GUI callbacks and REST handlers never touch the learner: they :meth:`Session.send` a
command (:mod:`app.web.session.inbox`) and get a future of the resulting :class:`SessionState`.
The session thread steps the learner (a :class:`app.web.session.live_agent.LiveAgent`: Q(lambda) in
learn mode, greedy in test mode) as fast as the chosen speed asks and publishes visual frames at
most ``frame_rate`` times per second of wall clock, whatever the simulation speed.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from app.web.session.frameclock import FrameClock
from app.web.session.inbox import (
    AdoptPolicy,
    Call,
    Command,
    Drive,
    FreezeNoise,
    Pause,
    Place,
    Play,
    Reset,
    SetConfig,
    SetLearnConfig,
    SetLearning,
    SetReading,
    SetSpeed,
    SetVariant,
    SetView,
    SetWorld,
    Step,
    Turn,
)
from app.web.session.learner import Learner, policy_kind
from app.web.session.live_agent import StepInfo
from app.web.session.qmap import QMap, compute_q_map
from app.web.session.session_reading import learn_under, sim_under
from app.web.session.world_view import WorldView
from rlpr.qlambda import LearnConfig
from rlpr.readings import DEFAULT_READING, get_reading
from rlpr.regions import Variant
from sim.config import RUNNING, STATUS_NAMES, SimConfig
from sim.simulator import Observation

__all__ = [
    "AdoptPolicy", "Command", "Frame", "Pause", "Play", "Reset", "Session", "SessionState",
    "SetConfig", "SetLearnConfig", "SetLearning", "SetReading", "SetSpeed", "SetVariant",
    "SetView", "SetWorld", "Step",
]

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
_Q_MAP_REFRESH = 2.0  # s between Q-map recomputations while the table changes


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
    frame_rate: float  # frames/s the server gives every session now (less when it is busy)
    learning: bool  # learn mode (epsilon-greedy, updates) or greedy test mode
    variant: str
    policy: str  # where the table came from ("new learner", "trained 200 episodes", ...)
    policy_kind: str  # tabular / grlpr / rlpr-only
    observations: int  # rows of the Q table
    goals: int  # episodes of this learner that reached the goal (live, not background)
    collisions: int
    detected_lines: int  # pieces the line detection reports now
    reading: str  # the named reading (rlpr.readings) sim, learn and near_depth follow
    reading_note: str  # why the reading last changed ("" while it never did)
    near_depth: float  # depth of psi_r's near regions R9..R13, m (the reading's)
    sim: SimConfig
    learn: LearnConfig


@dataclass(frozen=True)
class Frame:
    """What the views draw: the state, the episode's path and what the robot perceives."""

    state: SessionState
    trail: np.ndarray = field(repr=False)  # (k, 2)
    world: WorldView = field(repr=False)
    variant: Variant = "eq1"
    observation: Observation | None = field(default=None, repr=False)
    rlpr: int = 0  # psi_r of the current observation
    q_fine: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    q_coarse: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    grlpr: bool = False
    last: StepInfo | None = field(default=None, repr=False)  # the step just taken
    heat: np.ndarray | None = field(default=None, repr=False)  # (m, 3) x, y, trace value
    q_map: QMap | None = field(default=None, repr=False)  # only when it changed
    view: SetView = field(default_factory=SetView)  # which teaching views are on
    build_ns: int = 0  # building this frame in the session thread took this long
    trail_start: int = 0  # index in the episode of trail[0]
    commanded: bool = True  # a command changed the session since the last frame
    rate: float = 30.0  # frames/s the frame clock gives every session now
    reduced: bool = False  # the clock gives less than its full rate (the server is busy)


Publisher = Callable[[Frame], None]


class Session:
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

    def _execute(self, command: Command) -> None:
        match command:
            case Play():
                self._playing = True
                self._restart_clock()
            case Pause():
                self._playing = False
            case Step(count=count):
                self._advance_many(count)
            case Reset(pose=pose):
                self._new_episode(pose)
            case SetSpeed(steps_per_second=speed):
                self._speed = None if speed is None else max(0.1, float(speed))
                self._restart_clock()
            case SetView():
                if command.q_map and not self._view.q_map:
                    self._map = None  # the view was off: draw it anew
                self._view = command
            case Call(fn=fn, result=result):
                result.set_result(fn(self._learner))
            case _:
                self._execute_learner(command)

    def _execute_learner(self, command: Command) -> None:
        agent = self._learner.agent
        reading = get_reading(self._learner.reading)
        match command:
            case SetConfig(config=config):
                agent.set_sim_config(sim_under(reading, config))
            case SetLearnConfig(config=learn):
                agent.set_learn_config(learn_under(reading, learn))
            case SetReading(reading=name):
                if name != self._learner.reading:
                    get_reading(name)  # ValueError naming the known ones
                    self._replace_learner(self._learner.world, self._learner.variant, None,
                                          f"new learner (reading {name})", reading=name,
                                          keep_pose=True)
                    self._changed_reading(name, "learning restarted")
            case SetLearning(learning=learning):
                agent.learning = learning
            case SetVariant(variant=variant):
                if variant != self._learner.variant:
                    self._replace_learner(self._learner.world, variant, None, "new learner")
            case SetWorld(world=world):
                self._replace_learner(world, self._learner.variant, agent.table,
                                      self._learner.label)
            case AdoptPolicy():
                self._adopt(command)
            case Place() | Turn() | Drive() | FreezeNoise():
                self._by_hand(command)

    def _by_hand(self, command: Place | Turn | Drive | FreezeNoise) -> None:
        """Explore by hand (app.web.session.exploring_agent): place, turn, drive, freeze the
        noise."""
        learner = self._learner
        match command:
            case Place(pose=pose):
                learner.place(pose)
            case Turn(angle=angle):
                x, y, theta = learner.pose
                learner.place((x, y, theta + angle))
            case Drive(action=action, learn=learn):
                self._advance(action, learn)
            case FreezeNoise(on=on):
                learner.agent.freeze_noise(on)

    def _replace_learner(self, world: WorldView, variant: Variant, table: Any, label: str, *,
                         reading: str | None = None, learn: LearnConfig | None = None,
                         learning: bool | None = None, keep_pose: bool = False) -> None:
        """A new learner (``table``, or an empty one) in ``world`` under ``reading`` (default:
        the session's), with the session's noise and learn/test mode (or ``learning``); a new
        episode, from where the robot is if ``keep_pose`` and it fits there."""
        previous = self._learner
        old = previous.agent
        name = reading or previous.reading
        chosen = get_reading(name)
        self._seed += 1000
        self._learner = Learner.create(world, sim_under(chosen, old.sim.config),
                                       learn_under(chosen, learn or old.learn), variant=variant,
                                       seed=self._seed, table=table, label=label, reading=name)
        agent = self._learner.agent
        agent.learning = old.learning if learning is None else learning
        # the episodes are the table's: a learner that keeps its table (another world) goes on
        # counting, a new or adopted one starts at 1, as its tallies and live curve do
        agent.episode = old.episode if table is old.table else 0
        self._new_episode()
        if keep_pose:
            with contextlib.suppress(ValueError):  # where it no longer fits: a random start
                self._learner.place(previous.pose)
        agent.freeze_noise(old.noise_frozen)  # keeps "Freeze noise" true

    def _adopt(self, command: AdoptPolicy) -> None:
        old = self._learner
        switch = command.reading is not None and command.reading != old.reading
        self._replace_learner(old.world, command.variant, command.table, command.label,
                              reading=command.reading,
                              learn=old.agent.learn.model_copy(update={"grlpr": command.grlpr}),
                              learning=command.learning)
        if switch:
            self._changed_reading(self._learner.reading, f"{command.label} was trained under it")

    def _changed_reading(self, name: str, why: str) -> None:
        self._reading_note = f"reading changed to {name}: {why}"
        log.info("session %s: %s", self.id, self._reading_note)
        if self._on_reading_change is not None:
            self._on_reading_change(name)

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

    def _snapshot(self) -> SessionState:
        learner = self._learner
        agent = learner.agent
        last = learner.last
        status = RUNNING if last is None or agent.episode_open else last.status
        return SessionState(
            id=self.id,
            world=learner.world.name,
            world_source=learner.world.source_name,
            pose=learner.pose,
            steps=int(agent.sim.steps),
            episode=agent.episode,
            status=STATUS_NAMES[status],
            episode_return=self._return,
            total_steps=self._total,
            playing=self._playing,
            steps_per_second=self._speed,
            frames=self._frames,
            frame_rate=round(self._clock.rate, 1),
            learning=agent.learning,
            variant=learner.variant,
            policy=learner.label,
            policy_kind=policy_kind(agent.table, agent.learn.grlpr),
            observations=agent.table.num_rows,
            goals=learner.goals,
            collisions=learner.collisions,
            detected_lines=int(agent.sim.num_lines),
            reading=learner.reading,
            reading_note=self._reading_note,
            near_depth=learner.near_depth,
            sim=agent.sim.config,
            learn=agent.learn,
        )

    # --- frames ------------------------------------------------------------------------
    def _refresh_q_map(self) -> None:
        view, agent = self._view, self._learner.agent
        if not view.q_map:
            return
        stamp = (view.q_map_heading, self._learner.world.name, id(agent.table),
                 agent.learn.grlpr, self._learner.variant)
        now = time.monotonic()
        changed = stamp != self._map_stamp
        stale = agent.learning and now - self._map_time > _Q_MAP_REFRESH
        if self._map is not None and not changed and not stale:
            return
        self._map = compute_q_map(self._learner, view.q_map_heading)
        self._map_stamp, self._map_time, self._map_sent = stamp, now, False

    def _frame(self, state: SessionState) -> Frame:
        start = time.thread_time_ns()
        learner = self._learner
        fine, coarse = learner.current_q()
        self._refresh_q_map()
        q_map = None
        if not self._map_sent:
            q_map, self._map_sent = self._map, True
        return Frame(
            state=state, trail=np.asarray(learner.trail, dtype=np.float64),
            trail_start=learner.trail_start, commanded=self._commanded,
            world=learner.world, variant=learner.variant, observation=learner.observation(),
            rlpr=learner.current_rlpr(), q_fine=fine, q_coarse=coarse,
            grlpr=learner.agent.learn.grlpr, last=learner.last,
            heat=learner.trace_heat() if self._view.traces else None, q_map=q_map,
            view=self._view, build_ns=time.thread_time_ns() - start,
            rate=self._clock.rate, reduced=self._clock.reduced,
        )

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

