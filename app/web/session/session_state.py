"""What a session shows of itself: its state for the REST API, its frames for the views.

:class:`SessionState` is the snapshot a command's future gets and the REST API reports;
:class:`Frame` is what the views draw (the state, the episode's path, what the robot perceives,
the Q map when it changed). :class:`SessionSnapshots` is the part of
:class:`~app.web.session.session.Session` that builds both, in the session thread.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from app.web.session.frameclock import FrameClock
from app.web.session.inbox import SetView
from app.web.session.learner import Learner, policy_kind
from app.web.session.live_agent import StepInfo
from app.web.session.qmap import QMap, compute_q_map
from app.web.session.world_view import WorldView
from rlpr.qlambda import LearnConfig
from rlpr.regions import Variant
from sim.config import RUNNING, STATUS_NAMES, SimConfig
from sim.simulator import Observation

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
    tau_prime: str = "piece"  # "wall": the what-if's tau' by wall identity (not the paper's)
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


class SessionSnapshots:
    """The state and the frames of a session (a part of
    :class:`~app.web.session.session.Session`, run in its thread)."""

    # what it uses of the session (set in Session.__init__, or its methods)
    id: str
    _learner: Learner
    _clock: FrameClock
    _commanded: bool
    _playing: bool
    _speed: float | None
    _return: float
    _total: int
    _frames: int
    _view: SetView
    _reading_note: str
    _map: QMap | None
    _map_sent: bool
    _map_stamp: tuple[Any, ...]
    _map_time: float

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
            tau_prime=agent.tau_prime,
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
