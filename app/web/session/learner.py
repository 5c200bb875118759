"""The learner a session drives: a :class:`app.web.session.live_agent.LiveAgent` plus what the
views need.

Only the session thread touches a :class:`Learner`. Everything that leaves it (snapshots for
background training, saving, transfer; frames for the views) is a copy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.web.session.exploring_agent import ExploringAgent
from app.web.session.live_agent import Burst, StepInfo
from app.web.session.world_view import WorldView
from rlpr.episodes import observed_code
from rlpr.qlambda import LearnConfig
from rlpr.qtable import EMPTY, QTable, find
from rlpr.readings import DEFAULT_READING, get_reading
from rlpr.regions import Variant
from sim.config import RUNNING, SimConfig
from sim.simulator import Observation


def copy_table(table: QTable) -> QTable:
    """A deep copy (the table is a named tuple of numpy arrays)."""
    return QTable(*(np.array(part, copy=True) for part in table))


def policy_kind(table: QTable, grlpr: bool) -> str:
    """tabular / grlpr / rlpr-only (an empty table whose init holds a transferred Q')."""
    if table.num_rows == 0 and np.any(table.init != 0):
        return "rlpr-only"
    return "grlpr" if grlpr else "tabular"


@dataclass(frozen=True)
class LearnerSnapshot:
    """A consistent copy of a session's learner, safe to use in any thread."""

    world: WorldView
    table: QTable
    variant: Variant
    sim: SimConfig
    learn: LearnConfig
    near_depth: float
    episodes: int  # episodes the live learner has run
    label: str  # where the table came from
    reading: str = DEFAULT_READING  # the named reading sim, learn and near_depth follow

    @property
    def kind(self) -> str:
        return policy_kind(self.table, self.learn.grlpr)


@dataclass
class TrailStep:
    """One step of the episode: where the action was chosen, the observation key, the action."""

    x: float
    y: float
    key: tuple[int, ...]  # landmark ids then psi_r
    action: int


@dataclass
class Learner:
    """A LiveAgent in one world, with the episode's trail and a few tallies."""

    world: WorldView
    agent: ExploringAgent
    reading: str = DEFAULT_READING  # the named reading agent's sim, learn, regions follow
    label: str = "new learner"
    last: StepInfo | None = None
    trail: list[tuple[float, float]] = field(default_factory=list)
    trail_start: int = 0  # index in the episode of trail[0] (the start is cut past max_trail)
    steps: list[TrailStep] = field(default_factory=list)
    goals: int = 0
    collisions: int = 0

    @classmethod
    def create(cls, world: WorldView, sim: SimConfig, learn: LearnConfig, *, variant: Variant,
               seed: int, table: QTable | None = None, label: str = "new learner",
               reading: str = DEFAULT_READING) -> Learner:
        """A learner whose psi_r regions are ``reading``'s (``sim`` and ``learn`` are taken
        as given: app.web.session.session_reading puts them under the reading)."""
        agent = ExploringAgent(world.world, sim, learn, variant=variant,
                               near_depth=get_reading(reading).near_depth, seed=seed,
                               table=table)
        return cls(world=world, agent=agent, reading=reading, label=label)

    # --- episodes ----------------------------------------------------------------------
    def start_episode(self, pose: tuple[float, float, float] | None = None) -> None:
        self.agent.start_episode(pose)
        self.last = None
        x, y, _ = self.pose
        self.trail = [(x, y)]
        self.trail_start = 0
        self.steps = []

    def step(self, max_trail: int, action: int | None = None, *,
             learn: bool | None = None) -> StepInfo:
        """One action (a new episode first if the last one ended): the agent's own choice, or
        ``action`` chosen by a person (``learn``: update from it; see
        app.web.session.exploring_agent)."""
        if not self.agent.episode_open:
            self.start_episode()
        x, y, _ = self.pose
        info = self.agent.step(action, learn=learn)
        self.last = info
        self.steps.append(TrailStep(x, y, (*info.landmarks, info.rlpr), info.action))
        nx, ny, _ = self.pose
        self.trail.append((nx, ny))
        self._stepped(info, max_trail)
        return info

    def run(self, n: int, max_trail: int) -> Burst:
        """Up to ``n`` of the agent's own steps in one compiled burst, ending early with the
        episode (a new episode first if the last one ended): what ``n`` calls of
        :meth:`step` leave, trail, tallies and ``last`` included."""
        if not self.agent.episode_open:
            self.start_episode()
        burst = self.agent.run(n)
        self.last = burst.last
        keys = [tuple(key) for key in burst.keys.tolist()]
        self.steps.extend(TrailStep(x, y, key, action) for (x, y), key, action in
                          zip(burst.before.tolist(), keys, burst.actions.tolist(), strict=True))
        self.trail.extend(map(tuple, burst.after.tolist()))
        self._stepped(burst.last, max_trail)
        return burst

    def _stepped(self, last: StepInfo, max_trail: int) -> None:
        """After steps were added to the trail: keep its last ``max_trail`` points, and count
        the episode's end (only the last step can end it)."""
        if len(self.trail) > max_trail:
            self.trail_start += len(self.trail) - max_trail
            del self.trail[: len(self.trail) - max_trail]
            del self.steps[: len(self.steps) - max_trail]
        if last.status != RUNNING:
            self.goals += last.status == 1
            self.collisions += last.status == 2

    def place(self, pose: tuple[float, float, float]) -> None:
        """Put the robot at ``pose`` by hand (no step); the trail starts again there."""
        self.agent.place(pose)
        self.last = None
        x, y, _ = self.pose
        self.trail = [(x, y)]
        self.steps = []

    # --- what the views show -----------------------------------------------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        x, y, theta = self.agent.sim.pose.tolist()
        return x, y, theta

    @property
    def variant(self) -> Variant:
        return self.agent.variant

    @property
    def near_depth(self) -> float:
        """Depth of the near regions R9..R13 psi_r is computed with, m."""
        return float(self.agent.repr.near_depth)

    def observation(self) -> Observation:
        return self.agent.sim.observe()

    def current_rlpr(self) -> int:
        """psi_r of the lines the robot detects now."""
        sim = self.agent.sim
        return observed_code(sim.buffers, sim.params, self.agent.repr, sim.num_lines)

    def current_q(self) -> tuple[np.ndarray, np.ndarray]:
        """(fine, coarse) Q of the observation the next action is chosen in; after an
        episode's last step, the values of its last observation."""
        if not self.agent.episode_open and self.last is not None:
            return self.last.q_fine.copy(), self.last.q_coarse.copy()
        return self.agent.current_q()

    def trace_heat(self) -> np.ndarray:
        """(m, 3) rows (x, y, e) of the trail steps whose (observation, action) has a live
        eligibility trace, e its value."""
        traces, table = self.agent.traces, self.agent.table
        n = int(traces.length[0])
        if n == 0 or not self.steps:
            return np.zeros((0, 3))
        live = {(int(r), int(a)): float(v) for r, a, v in
                zip(traces.row[:n], traces.action[:n], traces.value[:n], strict=True)}
        rows: list[tuple[float, float, float]] = []
        key = np.zeros(len(self.steps[0].key), np.int32)
        for step in self.steps:
            key[:] = step.key
            row = int(find(table, key))
            if row != EMPTY and (row, step.action) in live:
                rows.append((step.x, step.y, live[(row, step.action)]))
        return np.asarray(rows, dtype=np.float64).reshape(-1, 3)

    def snapshot(self) -> LearnerSnapshot:
        a = self.agent
        return LearnerSnapshot(
            world=self.world, table=copy_table(a.table), variant=self.variant,
            sim=a.sim.config, learn=a.learn, near_depth=self.near_depth, episodes=a.episode,
            label=self.label, reading=self.reading,
        )
