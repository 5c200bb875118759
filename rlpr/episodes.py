"""Whole episodes in compiled code: simulator, RLPR observation and Q(lambda) in one loop.

Random draws come from one Generator in a fixed order, mirrored by the plain-Python twin in
``rlpr/reference.py``: at a reset the start pose, the episode's holes (if drawn per
episode) and the first observation, then the first action; at every step the motion, the
next observation (if the episode goes on), then the next action.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from rlpr.kernels import rlpr_code, rlpr_code_by_wall
from rlpr.qlambda import (
    LearnParams,
    Traces,
    clear_traces,
    epsilon_greedy,
    greedy,
    learn_step,
    q_values,
)
from rlpr.qtable import EMPTY, QTable, find, find_or_insert
from sim.arrays import WorldArrays
from sim.config import RUNNING, TIMEOUT, SimParams
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, advance, draw_episode_holes, observe


class ReprParams(NamedTuple):
    """How the observation psi is formed (see rlpr/regions.py)."""

    split: bool  # the variant of Fig. 2(c) instead of Eq. (1)
    box_half_size: float
    near_depth: float
    # [what-if, not the paper's] tau' by wall identity (rlpr.kernels.rlpr_code_by_wall) instead
    # of Eq. (1)'s one piece; only evaluations set it (rlpr.evaluation.evaluate's tau_prime)
    tau_by_wall: bool = False


class EpisodeStats(NamedTuple):
    status: np.ndarray  # (n,) int64 final status of each episode
    steps: np.ndarray  # (n,) int64
    reward: np.ndarray  # (n,) float64 undiscounted return


def new_stats(n: int) -> EpisodeStats:
    return EpisodeStats(np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.float64))


@njit(cache=True, inline="always")
def detected_line_ids(buf: SensorBuffers, params: SimParams, num_lines: int) -> np.ndarray:
    """Which wall each of the first ``num_lines`` detected segments of ``buf.lines`` comes
    from: the index of the line of collinear walls (``sim/lines.py``) with ``merge_collinear``,
    else of the wall, i.e. of the unit the noise model cuts into pieces. These are the ids
    ``sim.kernels.sensing.detect_lines`` keeps beside the pieces: ``piece_wall`` under rho
    noise, else the visible (merged) intervals' own."""
    if params.rho >= 0:
        return buf.piece_wall[:num_lines]
    if params.merge_collinear:
        return buf.merged_line[:num_lines]
    return buf.vis_wall[:num_lines]


@njit(cache=True, inline="always")
def observed_code(buf: SensorBuffers, params: SimParams, rp: ReprParams, num_lines: int) -> int:
    """psi_r of the detected segments in ``buf``: Eq. (1) (or the split variant), or with
    ``rp.tau_by_wall`` the what-if's tau' by wall identity."""
    if rp.tau_by_wall:
        return int(rlpr_code_by_wall(buf.lines, detected_line_ids(buf, params, num_lines),
                                     num_lines, rp.split, rp.box_half_size, rp.near_depth))
    return int(rlpr_code(buf.lines, num_lines, rp.split, rp.box_half_size, rp.near_depth))


@njit(cache=True, inline="always")
def sense_key(pose: np.ndarray, world: WorldArrays, params: SimParams, rp: ReprParams,
              rng: np.random.Generator, buf: SensorBuffers, key: np.ndarray) -> int:
    """Observe at ``pose`` and write psi = (c1..c7, psi_r) into ``key``; returns psi_r."""
    n_lines = observe(pose, world.walls, world.landmarks, params, rng, buf)
    code = observed_code(buf, params, rp, n_lines)
    num_rays = buf.landmarks.shape[0]
    for k in range(num_rays):
        key[k] = buf.landmarks[k]
    key[num_rays] = code
    return int(code)


@njit(cache=True, inline="always")
def _start(pose: np.ndarray, episode: int, starts: np.ndarray, world: WorldArrays,
           params: SimParams, rng: np.random.Generator, buf: SensorBuffers) -> None:
    if starts.shape[0] > 0:
        pose[:] = starts[episode % starts.shape[0]]
    else:
        random_start(rng, world.walls, world.start_vertices, world.start_offsets,
                     world.start_cdf, params.robot_radius + params.start_clearance, pose)
    draw_episode_holes(world.walls, params, rng, buf)


@njit(cache=True, nogil=True)
def learn_episodes(
    world: WorldArrays, params: SimParams, rp: ReprParams, lp: LearnParams,
    rng: np.random.Generator, buf: SensorBuffers, table: QTable, traces: Traces,
    starts: np.ndarray, stats: EpisodeStats,
) -> int:
    """Train for ``stats.status.shape[0]`` episodes; returns the steps (0: the table filled).

    ``starts`` (k, 3) gives fixed start poses (cycled); empty means random starts.
    """
    num_actions = table.values.shape[1]
    key = np.zeros(table.keys.shape[1], np.int32)
    q = np.zeros(num_actions)
    q_next = np.zeros(num_actions)
    pose = np.zeros(3)
    total = 0
    for episode in range(stats.status.shape[0]):
        _start(pose, episode, starts, world, params, rng, buf)
        code = sense_key(pose, world, params, rp, rng, buf, key)
        row = find_or_insert(table, key)
        if row == EMPTY:
            return 0
        q_values(table, row, code, lp.grlpr, q)
        action = epsilon_greedy(q, lp.epsilon, rng)
        clear_traces(traces)
        steps, ret, status = 0, 0.0, RUNNING
        while True:
            reward, status = advance(pose, action, steps, world.walls, world.goal, params, rng)
            steps += 1
            ret += reward
            terminal = status != RUNNING and status != TIMEOUT
            next_row, next_code, next_action = EMPTY, 0, 0
            if not terminal:
                next_code = sense_key(pose, world, params, rp, rng, buf, key)
                next_row = find_or_insert(table, key)
                if next_row == EMPTY:
                    return 0
                q_values(table, next_row, next_code, lp.grlpr, q_next)
                if status == RUNNING:
                    next_action = epsilon_greedy(q_next, lp.epsilon, rng)
            learn_step(table, traces, row, code, action, reward, q_next, next_action,
                       terminal, status == RUNNING, lp, q)
            if status != RUNNING:
                break
            row, code, action = next_row, next_code, next_action
        stats.status[episode] = status
        stats.steps[episode] = steps
        stats.reward[episode] = ret
        total += steps
    return total


@njit(cache=True, nogil=True)
def greedy_episodes(
    world: WorldArrays, params: SimParams, rp: ReprParams, grlpr: bool,
    rng: np.random.Generator, buf: SensorBuffers, table: QTable,
    starts: np.ndarray, stats: EpisodeStats,
) -> int:
    """Test runs: greedy, no learning, the table unchanged (unseen observations read ``init``)."""
    num_actions = table.values.shape[1]
    key = np.zeros(table.keys.shape[1], np.int32)
    q = np.zeros(num_actions)
    pose = np.zeros(3)
    total = 0
    for episode in range(stats.status.shape[0]):
        _start(pose, episode, starts, world, params, rng, buf)
        steps, ret, status = 0, 0.0, RUNNING
        while status == RUNNING:
            code = sense_key(pose, world, params, rp, rng, buf, key)
            q_values(table, find(table, key), code, grlpr, q)
            action = greedy(q, rng)
            reward, status = advance(pose, action, steps, world.walls, world.goal, params, rng)
            steps += 1
            ret += reward
        stats.status[episode] = status
        stats.steps[episode] = steps
        stats.reward[episode] = ret
        total += steps
    return total
