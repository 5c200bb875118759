"""Watkins' Q(lambda) one step at a time, for watching it learn (the web visualiser).

The same kernels and the same order of random draws as the compiled loop in
``rlpr/episodes.py``, but driven from Python one step per call, so every intermediate value
(observation, Q-values of both GRLPR tilings, TD error, live traces) can be shown. From the
same seed and table, N episodes here leave exactly the table ``learn_episodes`` leaves.

:meth:`LiveAgent.run` takes the steps that fall due between two frames in one compiled call
(``_run_steps``, statement for statement :meth:`LiveAgent.step`): from Python, numba's
handling of a call's arguments (~25-40 µs, most of it the ``Generator``) was most of a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from rlpr.episodes import ReprParams, observed_code
from rlpr.qlambda import (
    LearnConfig,
    LearnParams,
    Traces,
    choose,
    clear_traces,
    epsilon_greedy,
    greedy,
    learn_step,
    new_traces,
    q_values,
)
from rlpr.qtable import EMPTY, QTable, ensure_room, find, find_or_insert, new_table
from rlpr.regions import DEFAULT_NEAR_DEPTH, TauPrime, Variant, num_bits
from sim.arrays import WorldArrays
from sim.config import COLLISION, GOAL, RUNNING, TIMEOUT, SimConfig, SimParams
from sim.kernels.sensing import SensorBuffers, advance_and_observe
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


@dataclass(frozen=True)
class Burst:
    """What :meth:`LiveAgent.run` did: ``taken`` steps, row i for step i."""

    last: StepInfo  # the last step, as :meth:`LiveAgent.step` would have returned it
    before: np.ndarray  # (taken, 2) the robot's x, y where each step began
    after: np.ndarray  # (taken, 2) and where it ended
    keys: np.ndarray  # (taken, num_rays + 1) psi of the observation each action was chosen in
    actions: np.ndarray  # (taken,) int64
    rewards: np.ndarray  # (taken,) float64

    @property
    def taken(self) -> int:
        return len(self.actions)


class _Record(NamedTuple):
    """Scratch the compiled burst writes into: one row per step, then the last step's Q."""

    before: np.ndarray
    after: np.ndarray
    keys: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    fine: np.ndarray  # (num_actions,) the last step's Q(o, .) of the fine tiling, before its update
    coarse: np.ndarray  # (num_actions,) and of the coarse tiling (zeros when tabular)
    state: np.ndarray  # (7,) int64 steps, status, row, code, action, lines, episode over
    delta: np.ndarray  # (1,) the last step's TD error


MAX_BURST = 256
"""Most steps :meth:`LiveAgent.run` takes in one call (its record arrays are this long)."""

# indices into _Record.state
_STEPS, _STATUS, _ROW, _CODE, _ACTION, _LINES, _OVER = range(7)


@njit(cache=True, nogil=True)
def _run_steps(n: int, world: WorldArrays, params: SimParams, rp: ReprParams,
               lp: LearnParams, learning: bool, rng: np.random.Generator, buf: SensorBuffers,
               table: QTable, traces: Traces, pose: np.ndarray, key: np.ndarray,
               q: np.ndarray, q_next: np.ndarray, rec: _Record) -> int:
    """Up to ``n`` of :meth:`LiveAgent.step`, statement for statement (the same draws from
    ``rng`` in the same order), stopping after the step that ends the episode. The table must
    have room for ``n + 1`` more rows. Returns the steps taken."""
    st = rec.state
    num_rays = key.shape[0] - 1
    for i in range(n):
        code, row, action = st[_CODE], st[_ROW], st[_ACTION]
        if learning and row == EMPTY:
            row = find_or_insert(table, key)
        for k in range(key.shape[0]):
            rec.keys[i, k] = key[k]
        q_values(table, row, code, False, rec.fine)
        for a in range(q.shape[0]):
            rec.coarse[a] = table.coarse[code, a] if lp.grlpr else 0.0
        rec.before[i, 0], rec.before[i, 1] = pose[0], pose[1]
        reward, status, lines = advance_and_observe(
            pose, action, st[_STEPS], world.walls, world.goal, world.landmarks, params, rng,
            buf)
        st[_STEPS] += 1
        st[_STATUS] = status
        if lines >= 0:
            st[_LINES] = lines
        terminal = status in (GOAL, COLLISION)
        next_row, next_code, next_action = EMPTY, 0, 0
        if not terminal:
            next_code = observed_code(buf, params, rp, st[_LINES])
            for k in range(num_rays):
                key[k] = buf.landmarks[k]
            key[num_rays] = next_code
            next_row = find_or_insert(table, key) if learning else find(table, key)
            q_values(table, next_row, next_code, lp.grlpr, q_next)
            if status == RUNNING:
                next_action = (epsilon_greedy(q_next, lp.epsilon, rng) if learning
                               else greedy(q_next, rng))
        delta = 0.0
        if learning:
            delta = learn_step(table, traces, row, code, action, reward, q_next, next_action,
                               terminal, status == RUNNING, lp, q)
        rec.delta[0] = delta
        rec.actions[i], rec.rewards[i] = action, reward
        rec.after[i, 0], rec.after[i, 1] = pose[0], pose[1]
        st[_ROW], st[_CODE], st[_ACTION] = next_row, next_code, next_action
        if status != RUNNING:
            st[_OVER] = 1
            return i + 1
    return n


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

    @property
    def tau_prime(self) -> TauPrime:
        """How psi_r's tau' bits are computed: "piece" (the paper's Eq. (1)) or "wall" (the
        what-if of ``rlpr.kernels.rlpr_code_by_wall``, not the paper's)."""
        return "wall" if self.repr.tau_by_wall else "piece"

    def set_tau_prime(self, mode: TauPrime) -> None:
        """Compute tau' the ``mode`` way from now on; the current observation too (its row
        and Q), so the screen shows it at once."""
        self.repr = self.repr._replace(tau_by_wall=mode == "wall")
        if self._episode_open:
            self._code = self._observe_key()
            self._row = self._row_of_key()

    # --- observation ----------------------------------------------------------------------
    def _observe_key(self) -> int:
        b = self.sim.buffers
        code = observed_code(b, self.sim.params, self.repr, self.sim.num_lines)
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

    def run(self, n: int) -> Burst:
        """Up to ``n`` steps (at least one, at most :data:`MAX_BURST`) in one compiled call,
        ending early with the episode: exactly what as many calls of :meth:`step` do (the same
        table, traces, random draws and final state), without numba's per-call argument
        handling that makes most of a step's cost from Python."""
        if not self._episode_open:
            self.start_episode()
        n = min(max(1, int(n)), MAX_BURST)
        sim = self.sim
        if self.learning:
            self.table = ensure_room(self.table, n + 1)
        num_actions = self._q.shape[0]
        rec = _Record(np.zeros((n, 2)), np.zeros((n, 2)),
                      np.zeros((n, self._key.shape[0]), np.int32), np.zeros(n, np.int64),
                      np.zeros(n), np.zeros(num_actions), np.zeros(num_actions),
                      np.array([sim.steps, sim.status, self._row, self._code, self._action,
                                sim.num_lines, 0], np.int64), np.zeros(1))
        taken = int(_run_steps(n, sim.arrays, sim.params, self.repr, self.learn.kernel_params(),
                               self.learning, sim.rng, sim.buffers, self.table, self.traces,
                               sim.pose, self._key, self._q, self._q_next, rec))
        st = rec.state
        sim.steps, sim.status, sim.num_lines = int(st[_STEPS]), int(st[_STATUS]), int(st[_LINES])
        self._row, self._code, self._action = int(st[_ROW]), int(st[_CODE]), int(st[_ACTION])
        if st[_OVER]:
            self._episode_open = False
        last_key = rec.keys[taken - 1]
        q_now = rec.fine + rec.coarse
        action = int(rec.actions[taken - 1])
        status = sim.status
        last = StepInfo(
            landmarks=tuple(last_key[:-1].tolist()), rlpr=int(last_key[-1]), q=q_now,
            q_fine=rec.fine, q_coarse=rec.coarse, action=action,
            greedy_action=int(np.argmax(q_now)), explored=bool(q_now[action] < q_now.max()),
            reward=float(rec.rewards[taken - 1]), status=status, td_error=float(rec.delta[0]),
            traces=int(self.traces.length[0] + self.traces.coarse_length[0]),
            episode=self.episode, step=sim.steps,
        )
        return Burst(last, rec.before[:taken], rec.after[:taken], rec.keys[:taken],
                     rec.actions[:taken], rec.rewards[:taken])

    def _run_one(self) -> Burst:
        """One :meth:`step` as a :class:`Burst` (for steps the compiled burst cannot take)."""
        if not self._episode_open:
            self.start_episode()
        before = self.sim.pose[:2].copy()
        info = self.step()
        return Burst(info, before[None], self.sim.pose[None, :2].copy(),
                     np.array([[*info.landmarks, info.rlpr]], np.int32),
                     np.array([info.action], np.int64), np.array([info.reward]))

    @property
    def episode_open(self) -> bool:
        return self._episode_open

    @property
    def timed_out(self) -> bool:
        return self.sim.status == TIMEOUT
