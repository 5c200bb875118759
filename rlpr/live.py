"""Watkins' Q(lambda) one step at a time, for watching it learn (the web visualiser).

The same kernels and the same order of random draws as the compiled loop in
``rlpr/episodes.py``, but driven from Python one step per call, so every intermediate value
(observation, Q-values of both GRLPR tilings, TD error, live traces) can be shown. From the
same seed and table, N episodes here leave exactly the table ``learn_episodes`` leaves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlpr.episodes import ReprParams
from rlpr.kernels import rlpr_code
from rlpr.qlambda import (
    LearnConfig,
    choose,
    clear_traces,
    learn_step,
    new_traces,
    q_values,
)
from rlpr.qtable import EMPTY, QTable, ensure_room, find, find_or_insert, new_table
from rlpr.regions import DEFAULT_NEAR_DEPTH, Variant, num_bits
from sim.config import COLLISION, GOAL, RUNNING, TIMEOUT, SimConfig
from sim.simulator import Simulator
from sim.world import World


@dataclass(frozen=True)
class StepInfo:
    """What one step did, for display."""

    landmarks: tuple[int, ...]  # psi_l of the observation the action was chosen in
    rlpr: int  # psi_r of that observation
    q: np.ndarray  # Q(o, .) before the update
    q_fine: np.ndarray  # GRLPR: the fine tiling's part (equals q for a tabular learner)
    q_coarse: np.ndarray  # GRLPR: the coarse tiling's part (zeros for a tabular learner)
    action: int  # the action taken
    greedy_action: int  # an action of highest Q(o, .)
    explored: bool  # the action was an exploratory one
    reward: float
    status: int  # sim.config RUNNING, GOAL, COLLISION, TIMEOUT
    td_error: float  # 0.0 when not learning
    traces: int  # live eligibility traces after the step (both tilings for GRLPR)
    episode: int  # episodes started so far
    step: int  # steps of this episode


class LiveAgent:
    """A simulator and a Q(lambda) learner stepped together, one action per call."""

    def __init__(self, world: World, sim: SimConfig, learn: LearnConfig, *,
                 variant: Variant = "eq1", near_depth: float = DEFAULT_NEAR_DEPTH, seed: int = 0,
                 table: QTable | None = None) -> None:
        self.sim = Simulator(world, sim, seed)
        self.learn = learn
        self.variant = variant
        self.repr = ReprParams(variant == "split", sim.robot_radius, near_depth)
        self.table = table if table is not None else new_table(
            sim.num_rays + 1, sim.num_actions, 1 << num_bits(variant))
        self.traces = new_traces(learn.max_traces)
        self.learning = True
        self.episode = 0
        self._key = np.zeros(sim.num_rays + 1, np.int32)
        self._q = np.zeros(sim.num_actions)
        self._q_next = np.zeros(sim.num_actions)
        self._row, self._code, self._action = EMPTY, 0, 0
        self._episode_open = False

    # --- settings that take effect on the next step -------------------------------------
    def set_learn_config(self, learn: LearnConfig) -> None:
        self.learn = learn

    def set_sim_config(self, sim: SimConfig) -> None:
        if sim.num_actions != self.sim.config.num_actions:
            raise ValueError("changing the number of actions needs a new learner")
        self.sim.set_config(sim)

    # --- observation ----------------------------------------------------------------------
    def _observe_key(self) -> int:
        b = self.sim.buffers
        code = int(rlpr_code(b.lines, self.sim.num_lines, self.repr.split,
                             self.repr.box_half_size, self.repr.near_depth))
        self._key[:-1] = b.landmarks
        self._key[-1] = code
        return code

    def _row_of_key(self) -> int:
        if not self.learning:
            return int(find(self.table, self._key))
        self.table = ensure_room(self.table, 1)
        return int(find_or_insert(self.table, self._key))

    def current_q(self) -> tuple[np.ndarray, np.ndarray]:
        """(fine, coarse) parts of Q for the current observation (fine = Q when tabular)."""
        fine = np.zeros_like(self._q)
        q_values(self.table, self._row, self._code, False, fine)
        coarse = self.table.coarse[self._code].copy() if self.learn.grlpr else np.zeros_like(fine)
        return fine, coarse

    def _choose(self, q: np.ndarray) -> int:
        return choose(q, self.learn.epsilon if self.learning else None, self.sim.rng)

    # --- stepping -------------------------------------------------------------------------
    def start_episode(self, pose: tuple[float, float, float] | None = None) -> None:
        """Reset the robot (random start unless ``pose``) and choose the first action."""
        self.sim.reset(pose)
        self.episode += 1
        self._code = self._observe_key()
        self._row = self._row_of_key()
        q_values(self.table, self._row, self._code, self.learn.grlpr, self._q)
        self._action = self._choose(self._q)
        clear_traces(self.traces)
        self._episode_open = True

    def step(self) -> StepInfo:
        """Take the chosen action, learn from it (in learn mode) and choose the next one."""
        if not self._episode_open:
            self.start_episode()
        if self.learning and self._row == EMPTY:
            # learning was switched on in an observation test mode never stored
            self._row = self._row_of_key()
        lp = self.learn.kernel_params()
        landmarks = tuple(self._key[:-1].tolist())
        code, row, action = self._code, self._row, self._action
        fine, coarse = self.current_q()
        q_now = fine + coarse
        greedy_action = int(np.argmax(q_now))
        result = self.sim.step(action)
        status = result.status
        terminal = status in (GOAL, COLLISION)
        next_row, next_code, next_action = EMPTY, 0, 0
        if not terminal:
            next_code = self._observe_key()
            next_row = self._row_of_key()
            q_values(self.table, next_row, next_code, lp.grlpr, self._q_next)
            if status == RUNNING:
                next_action = self._choose(self._q_next)
        delta = 0.0
        if self.learning:
            delta = float(learn_step(self.table, self.traces, row, code, action, result.reward,
                                     self._q_next, next_action, terminal, status == RUNNING,
                                     lp, self._q))
        if status != RUNNING:
            self._episode_open = False
        self._row, self._code, self._action = next_row, next_code, next_action
        return StepInfo(
            landmarks=landmarks, rlpr=code, q=q_now, q_fine=fine, q_coarse=coarse,
            action=action, greedy_action=greedy_action,
            explored=bool(q_now[action] < q_now.max()), reward=result.reward, status=status,
            td_error=delta, traces=int(self.traces.length[0] + self.traces.coarse_length[0]),
            episode=self.episode,
            step=self.sim.steps,
        )

    @property
    def episode_open(self) -> bool:
        return self._episode_open

    @property
    def timed_out(self) -> bool:
        return self.sim.status == TIMEOUT
