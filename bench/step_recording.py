"""A stretch of real training, recorded state by state, for :mod:`bench.step_profile`.

Timing a stage on made-up inputs says little: its cost depends on how many walls are near, how
much of them is visible, how many pieces the holes leave, how long the traces are and how big
the Q table has grown, and all of that is what training makes of them. So we train as
``rlpr-lab train`` does for a while (the warm-up), then run the same loop on for a few thousand
steps and keep, after every observation, what the sensing kernels left in the buffers (near
walls, visible intervals, lines, pieces, jitter, detected segments, the key), the inputs of
every step's motion and learning update, and each episode's holes. Each stage's kernel can then
be run again on exactly the inputs it had.

:func:`record_window` is :func:`rlpr.episodes.learn_episodes` call for call and draw for draw
(``tests/bench/test_step_profile.py`` checks that both leave the same table and Generator);
the copying it adds is outside the loop's own work and is never timed.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from rlpr.episodes import ReprParams, sense_key
from rlpr.qlambda import (
    LearnParams,
    Traces,
    clear_traces,
    epsilon_greedy,
    learn_step,
    new_traces,
    q_values,
)
from rlpr.qtable import EMPTY, QTable, ensure_room, find_or_insert
from rlpr.training import (
    TestBlock,
    TrainConfig,
    new_state,
    repr_params,
    run_training,
    test_starts,
)
from sim.arrays import WorldArrays, world_arrays
from sim.config import RUNNING, TIMEOUT, SimParams
from sim.kernels.noise import merge_into_lines
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, advance, draw_episode_holes, make_buffers
from sim.world import World

OVERFLOW, TABLE_FULL = -1, -2
"""What :func:`record_window` returns instead of an episode count when the store (grown and
run again) or the table (cannot happen: :func:`record` makes room) is full."""
OBS, STEPS, EPISODES, VIS, UNITS, PIECES, LINES = range(7)
"""Indices of ``Store.fill``: entries in use of each kind."""


class Store(NamedTuple):
    """The recorded window, as flat arrays the replay kernels slice (``fill`` says how much is
    in use). Per observation ``o``: ``obs_count[o]`` = (near walls, visible intervals, units
    (lines of collinear walls, or walls), pieces, segments), ``obs_first[o]`` where its
    intervals, units, pieces and segments start in the flat arrays."""

    fill: np.ndarray  # (7,) int64
    obs_pose: np.ndarray  # (O, 3)
    obs_episode: np.ndarray  # (O,) int64
    obs_near: np.ndarray  # (O, num_walls) int64
    obs_count: np.ndarray  # (O, 5) int64
    obs_first: np.ndarray  # (O, 4) int64
    obs_key: np.ndarray  # (O, key_length) int32
    obs_code: np.ndarray  # (O,) int64 psi_r
    obs_q: np.ndarray  # (O, num_actions) Q(o, .) as the policy saw it
    vis_wall: np.ndarray  # (V,) int64 visible intervals
    vis_t0: np.ndarray
    vis_t1: np.ndarray
    unit_line: np.ndarray  # (U,) int64 the intervals as holes see them (merged into lines)
    unit_t0: np.ndarray
    unit_t1: np.ndarray
    piece_wall: np.ndarray  # (P,) int64 pieces after the holes (the units with perfect lines)
    piece_t0: np.ndarray
    piece_t1: np.ndarray
    jitter: np.ndarray  # (P, 4)
    lines_world: np.ndarray  # (L, 4) detected segments
    lines: np.ndarray  # (L, 4) ... in the robot frame
    step_pose: np.ndarray  # (S, 3) before the move
    step_int: np.ndarray  # (S, 7) int64: action, steps taken before, row, code, next action,
    #                       and the fine and coarse trace entries when the update began
    step_flags: np.ndarray  # (S, 3) bool: first of its episode, terminal, running
    step_reward: np.ndarray  # (S,)
    step_q_next: np.ndarray  # (S, num_actions)
    ep_holes: np.ndarray  # (E, num_walls, max_holes, 2) each episode's holes
    ep_hole_count: np.ndarray  # (E, num_walls) int64


def new_store(buf: SensorBuffers, key_length: int, num_actions: int, steps: int, episodes: int,
              flat: int) -> Store:
    """An empty store for ``steps`` steps, ``episodes`` episodes and ``flat`` entries of each
    flat array (intervals, units, pieces, segments)."""
    obs, walls = steps + episodes, buf.near.shape[0]

    def ints(*shape: int) -> np.ndarray:
        return np.zeros(shape, np.int64)

    def reals(*shape: int) -> np.ndarray:
        return np.zeros(shape, np.float64)

    return Store(
        fill=ints(7), obs_pose=reals(obs, 3), obs_episode=ints(obs), obs_near=ints(obs, walls),
        obs_count=ints(obs, 5), obs_first=ints(obs, 4),
        obs_key=np.zeros((obs, key_length), np.int32), obs_code=ints(obs),
        obs_q=reals(obs, num_actions),
        vis_wall=ints(flat), vis_t0=reals(flat), vis_t1=reals(flat),
        unit_line=ints(flat), unit_t0=reals(flat), unit_t1=reals(flat),
        piece_wall=ints(flat), piece_t0=reals(flat), piece_t1=reals(flat),
        jitter=reals(flat, 4), lines_world=reals(flat, 4), lines=reals(flat, 4),
        step_pose=reals(steps, 3), step_int=ints(steps, 7),
        step_flags=np.zeros((steps, 3), np.bool_), step_reward=reals(steps),
        step_q_next=reals(steps, num_actions),
        ep_holes=reals(episodes, *buf.holes.shape), ep_hole_count=ints(episodes, walls))


@njit(cache=True)
def _keep_observation(store: Store, pose: np.ndarray, episode: int, buf: SensorBuffers,
                      params: SimParams, key: np.ndarray, code: int, q: np.ndarray) -> bool:
    """Append what the last observation left in ``buf``; False when the store is full."""
    f, o = store.fill, store.fill[OBS]
    n_near, n_vis, n_lines = buf.counts[0], buf.counts[1], buf.counts[3]
    n_pieces = buf.counts[2] if params.rho >= 0 else 0
    v, u, p, seg = f[VIS], f[UNITS], f[PIECES], f[LINES]
    cap = store.vis_wall.shape[0]  # every flat array has this length
    if o == store.obs_pose.shape[0] or max(v, u) + n_vis > cap or p + n_pieces > cap \
            or seg + n_lines > cap:
        return False
    store.obs_pose[o] = pose
    store.obs_episode[o] = episode
    store.obs_near[o, :n_near] = buf.near[:n_near]
    store.vis_wall[v:v + n_vis] = buf.vis_wall[:n_vis]
    store.vis_t0[v:v + n_vis] = buf.vis_t0[:n_vis]
    store.vis_t1[v:v + n_vis] = buf.vis_t1[:n_vis]
    n_units = n_vis  # the merged count is not kept in buf: merge again (deterministic)
    if params.merge_collinear:
        n_units = merge_into_lines(buf.line_of_wall, buf.line_span, buf.vis_wall, buf.vis_t0,
                                   buf.vis_t1, n_vis, store.unit_line[u:], store.unit_t0[u:],
                                   store.unit_t1[u:], buf.line_tolerance)
    else:
        store.unit_line[u:u + n_vis] = buf.vis_wall[:n_vis]
        store.unit_t0[u:u + n_vis] = buf.vis_t0[:n_vis]
        store.unit_t1[u:u + n_vis] = buf.vis_t1[:n_vis]
    if params.rho >= 0:
        store.piece_wall[p:p + n_pieces] = buf.piece_wall[:n_pieces]
        store.piece_t0[p:p + n_pieces] = buf.piece_t0[:n_pieces]
        store.piece_t1[p:p + n_pieces] = buf.piece_t1[:n_pieces]
        store.jitter[p:p + n_pieces] = buf.jitter[:n_pieces]
    store.lines_world[seg:seg + n_lines] = buf.lines_world[:n_lines]
    store.lines[seg:seg + n_lines] = buf.lines[:n_lines]
    store.obs_count[o, 0], store.obs_count[o, 1], store.obs_count[o, 2] = n_near, n_vis, n_units
    store.obs_count[o, 3] = n_pieces if params.rho >= 0 else n_units
    store.obs_count[o, 4] = n_lines
    store.obs_first[o, 0], store.obs_first[o, 1], store.obs_first[o, 2] = v, u, p
    store.obs_first[o, 3] = seg
    store.obs_key[o] = key
    store.obs_code[o] = code
    store.obs_q[o] = q
    f[OBS], f[VIS], f[UNITS], f[PIECES], f[LINES] = o + 1, v + n_vis, u + n_units, \
        p + n_pieces, seg + n_lines
    return True


@njit(cache=True)
def _keep_step(store: Store, pose: np.ndarray, ints: tuple[int, int, int, int, int, int, int],
               flags: tuple[bool, bool, bool], reward: float, q_next: np.ndarray) -> None:
    s = store.fill[STEPS]
    store.step_pose[s] = pose
    for k in range(7):
        store.step_int[s, k] = ints[k]
    for k in range(3):
        store.step_flags[s, k] = flags[k]
    store.step_reward[s] = reward
    store.step_q_next[s] = q_next
    store.fill[STEPS] = s + 1


@njit(cache=True, nogil=True)
def record_window(world: WorldArrays, params: SimParams, rp: ReprParams, lp: LearnParams,
                  rng: np.random.Generator, buf: SensorBuffers, table: QTable, traces: Traces,
                  min_steps: int, store: Store) -> int:
    """Train whole episodes (random starts) until ``min_steps`` steps are done, recording them;
    returns the episodes, or :data:`OVERFLOW` / :data:`TABLE_FULL`. The loop is
    :func:`rlpr.episodes.learn_episodes`'s, line for line."""
    num_actions = table.values.shape[1]
    key = np.zeros(table.keys.shape[1], np.int32)
    q, q_next, pose, before = np.zeros(num_actions), np.zeros(num_actions), np.zeros(3), np.zeros(3)
    total, episode = 0, 0
    while total < min_steps:
        if episode == store.ep_hole_count.shape[0] or total + params.step_limit > \
                store.step_pose.shape[0]:
            return OVERFLOW
        random_start(rng, world.walls, world.start_vertices, world.start_offsets,
                     world.start_cdf, params.robot_radius + params.start_clearance, pose)
        draw_episode_holes(world.walls, params, rng, buf)
        store.ep_holes[episode] = buf.holes
        store.ep_hole_count[episode] = buf.hole_count
        code = sense_key(pose, world, params, rp, rng, buf, key)
        row = find_or_insert(table, key)
        if row == EMPTY:
            return TABLE_FULL
        q_values(table, row, code, lp.grlpr, q)
        if not _keep_observation(store, pose, episode, buf, params, key, code, q):
            return OVERFLOW
        action = epsilon_greedy(q, lp.epsilon, rng)
        clear_traces(traces)
        steps, status = 0, RUNNING
        while True:
            before[:] = pose
            taken = steps
            reward, status = advance(pose, action, steps, world.walls, world.goal, params, rng)
            steps += 1
            terminal = status != RUNNING and status != TIMEOUT
            next_row, next_code, next_action = EMPTY, 0, 0
            if not terminal:
                next_code = sense_key(pose, world, params, rp, rng, buf, key)
                next_row = find_or_insert(table, key)
                if next_row == EMPTY:
                    return TABLE_FULL
                q_values(table, next_row, next_code, lp.grlpr, q_next)
                if not _keep_observation(store, pose, episode, buf, params, key, next_code,
                                         q_next):
                    return OVERFLOW
                if status == RUNNING:
                    next_action = epsilon_greedy(q_next, lp.epsilon, rng)
            _keep_step(store, before, (action, taken, row, code, next_action, traces.length[0],
                                       traces.coarse_length[0]),
                       (taken == 0, terminal, status == RUNNING), reward, q_next)
            learn_step(table, traces, row, code, action, reward, q_next, next_action,
                       terminal, status == RUNNING, lp, q)
            if status != RUNNING:
                break
            row, code, action = next_row, next_code, next_action
        total += steps
        episode += 1
    store.fill[EPISODES] = episode
    return episode


def copy_table(table: QTable) -> QTable:
    """An independent copy (replays change tables: each starts from the window's own)."""
    return QTable(*(array.copy() for array in table))


@dataclass(frozen=True)
class Window:
    """A recorded stretch of training and everything needed to run it again: the kernels'
    parameters, the table and Generator at its start (copy them before use), the table at
    its end (the test blocks' policy) and the warm-up's share of test steps."""

    config: TrainConfig
    arrays: WorldArrays
    params: SimParams
    rp: ReprParams
    lp: LearnParams
    store: Store
    start_table: QTable
    start_rng: np.random.Generator
    end_table: QTable
    episodes: int
    steps: int
    test_starts: np.ndarray  # (t, 3) the test blocks' start poses
    test_ratio: float  # test steps per training step over the warm-up's test blocks

    def buffers(self) -> SensorBuffers:
        return make_buffers(self.arrays, self.params)

    def traces(self) -> Traces:
        return new_traces(self.config.learn.max_traces)


def record(config: TrainConfig, world: World, warm_up: int, min_steps: int) -> Window:
    """Train ``warm_up`` episodes (with the protocol's test blocks), then record whole episodes
    until ``min_steps`` steps; the store grows (and the window is run again from its saved
    start) until it holds them."""
    state = new_state(config, world)
    tests = test_starts(world, config.seed,
                        start_clearance=config.sim.robot_radius + config.sim.start_clearance)
    tested = [0.0]

    def count(_state: object, block: TestBlock) -> None:
        tested[0] += block.mean_steps * tests.shape[0]

    if warm_up:
        run_training(state, episodes=warm_up, on_block=count)
    arrays, params = world_arrays(world), config.sim.kernel_params()
    rp, lp = repr_params(config), config.learn.kernel_params()
    start = ensure_room(state.table, 2 * (min_steps + params.step_limit + 1))
    buf = make_buffers(arrays, params)
    steps, episodes, flat = min_steps + params.step_limit, 64, 16 * (min_steps + 64)
    while True:
        store = new_store(buf, start.keys.shape[1], start.values.shape[1], steps, episodes, flat)
        table = copy_table(start)
        done = record_window(arrays, params, rp, lp, copy.deepcopy(state.rng), buf, table,
                             new_traces(config.learn.max_traces), min_steps, store)
        if done >= 0:
            break
        if done == TABLE_FULL:
            raise RuntimeError("the Q table filled while recording (ensure_room was too small)")
        episodes, flat = 2 * episodes, 2 * flat
    ratio = tested[0] / state.steps_done if state.steps_done else 0.0
    return Window(config, arrays, params, rp, lp, store, start, state.rng, table, done,
                  int(store.fill[STEPS]), tests, ratio)
