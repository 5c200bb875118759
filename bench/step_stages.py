"""Each stage of a training step as its own compiled replay over a recorded window.

The step profile (:mod:`bench.step_profile`) times these. Each kernel runs one stage's engine
kernel on exactly the inputs it had in the window (:mod:`bench.step_recording`), ``passes``
times over the window inside one compiled call, so neither Python nor numba's handling of the
arguments (~50 µs a call that takes a Generator) is in the clock. The outputs go to scratch
buffers and are summed into a return value, so the compiler cannot drop the work.

Two kernels change the table (:func:`replay_table`, :func:`replay_learn`): they make one pass,
on a copy of the window's starting table, and insert and update exactly what the window did.

:func:`replay_observation` is the engine's whole observation (:func:`rlpr.episodes.sense_key`)
at the recorded poses; against the sum of the sensing stages it shows what the engine's call
chain costs beyond the kernels' own work.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bench.step_recording import EPISODES, OBS, STEPS, Store
from rlpr.episodes import ReprParams, sense_key
from rlpr.kernels import rlpr_code
from rlpr.qlambda import LearnParams, Traces, clear_traces, epsilon_greedy, learn_step, q_values
from rlpr.qtable import QTable, find_or_insert
from sim.arrays import WorldArrays
from sim.config import SimParams
from sim.kernels.geometry import visible_intervals, walls_near
from sim.kernels.noise import cut_holes, draw_jitter, merge_into_lines, pieces_to_lines
from sim.kernels.robot import random_start
from sim.kernels.sensing import (
    SensorBuffers,
    advance,
    draw_episode_holes,
    landmark_scan,
    to_robot_frame,
)

STAGES: dict[str, str] = {
    "start": "episode starts (random_start)",
    "cull": "walls in sensor range (walls_near)",
    "scans": "7 landmark scans (landmark_scan)",
    "visibility": "visibility, range clipping (visible_intervals)",
    "merge": "collinear walls to lines (merge_into_lines)",
    "holes_draw": "holes, once per episode (draw_episode_holes)",
    "holes_cut": "holes cut out (cut_holes)",
    "jitter": "endpoint jitter draws (draw_jitter)",
    "segments": "segments, robot frame (pieces_to_lines, to_robot_frame)",
    "regions": "psi_r region bits (rlpr_code)",
    "table": "Q table find/insert, Q(o, .) (find_or_insert, q_values)",
    "policy": "epsilon-greedy choice (epsilon_greedy)",
    "advance": "motion, collision, goal (advance)",
    "learn": "Q(lambda) update and traces (learn_step)",
}
"""The stages in the order of a step, with what they run; the holes and jitter only with rho."""


@njit(cache=True)
def replay_start(store: Store, world: WorldArrays, params: SimParams,
                 rng: np.random.Generator, passes: int) -> None:
    pose = np.zeros(3)
    for _ in range(passes):
        for _e in range(store.fill[EPISODES]):
            random_start(rng, world.walls, world.start_vertices, world.start_offsets,
                         world.start_cdf, params.robot_radius + params.start_clearance, pose)


@njit(cache=True)
def replay_cull(store: Store, walls: np.ndarray, params: SimParams, out: np.ndarray,
                passes: int) -> int:
    reach, found = max(params.line_range, params.landmark_range), 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            found += walls_near(store.obs_pose[o, 0], store.obs_pose[o, 1], reach, walls, out)
    return found


@njit(cache=True)
def replay_scans(store: Store, walls: np.ndarray, landmarks: np.ndarray, params: SimParams,
                 rng: np.random.Generator, buf: SensorBuffers, passes: int) -> None:
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            n = store.obs_count[o, 0]
            for k in range(n):  # landmark_scan reads the near walls from buf (~1 ns a wall)
                buf.near[k] = store.obs_near[o, k]
            buf.counts[0] = n
            landmark_scan(store.obs_pose[o], walls, landmarks, params, rng, buf)


@njit(cache=True)
def replay_visibility(store: Store, walls: np.ndarray, params: SimParams, buf: SensorBuffers,
                      passes: int) -> int:
    seen = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            seen += visible_intervals(store.obs_pose[o, 0], store.obs_pose[o, 1],
                                      params.line_range, walls, store.obs_near[o],
                                      store.obs_count[o, 0], buf.vis_wall, buf.vis_t0,
                                      buf.vis_t1, buf.scratch)
    return seen


@njit(cache=True)
def replay_merge(store: Store, buf: SensorBuffers, passes: int) -> int:
    merged = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            v, n = store.obs_first[o, 0], store.obs_count[o, 1]
            merged += merge_into_lines(buf.line_of_wall, buf.line_span, store.vis_wall[v:v + n],
                                       store.vis_t0[v:v + n], store.vis_t1[v:v + n], n,
                                       buf.merged_line, buf.merged_t0, buf.merged_t1,
                                       buf.line_tolerance)
    return merged


@njit(cache=True)
def replay_holes_draw(store: Store, walls: np.ndarray, params: SimParams,
                      rng: np.random.Generator, buf: SensorBuffers, passes: int) -> None:
    for _ in range(passes):
        for _e in range(store.fill[EPISODES]):
            draw_episode_holes(walls, params, rng, buf)


@njit(cache=True)
def replay_holes_cut(store: Store, units: np.ndarray, buf: SensorBuffers, passes: int) -> int:
    pieces = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            e, u, n = store.obs_episode[o], store.obs_first[o, 1], store.obs_count[o, 2]
            pieces += cut_holes(units, store.unit_line[u:u + n], store.unit_t0[u:u + n],
                                store.unit_t1[u:u + n], n, store.ep_holes[e],
                                store.ep_hole_count[e], buf.piece_wall, buf.piece_t0,
                                buf.piece_t1)
    return pieces


@njit(cache=True)
def replay_jitter(store: Store, rng: np.random.Generator, buf: SensorBuffers,
                  passes: int) -> None:
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            draw_jitter(rng, store.obs_count[o, 3], buf.jitter)


@njit(cache=True)
def replay_segments(store: Store, units: np.ndarray, params: SimParams, buf: SensorBuffers,
                    passes: int) -> int:
    made = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            if params.rho >= 0:  # the pieces and their jitter, as detect_lines has them
                p, n = store.obs_first[o, 2], store.obs_count[o, 3]
                m = pieces_to_lines(units, store.piece_wall[p:p + n], store.piece_t0[p:p + n],
                                    store.piece_t1[p:p + n], n, store.jitter[p:p + n],
                                    params.endpoint_jitter, params.prolongation, buf.lines_world)
            else:
                u, n = store.obs_first[o, 1], store.obs_count[o, 2]
                m = pieces_to_lines(units, store.unit_line[u:u + n], store.unit_t0[u:u + n],
                                    store.unit_t1[u:u + n], n, buf.jitter, 0.0,
                                    params.prolongation, buf.lines_world)
            to_robot_frame(store.obs_pose[o], buf.lines_world, m, buf.lines)
            made += m
    return made


@njit(cache=True)
def replay_regions(store: Store, split: bool, r: float, depth: float, passes: int) -> int:
    codes = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            s, n = store.obs_first[o, 3], store.obs_count[o, 4]
            codes |= int(rlpr_code(store.lines[s:s + n], n, split, r, depth))
    return codes


@njit(cache=True)
def replay_table(store: Store, table: QTable, grlpr: bool, q: np.ndarray) -> None:
    for o in range(store.fill[OBS]):  # one pass: it inserts what the window inserted
        row = find_or_insert(table, store.obs_key[o])
        q_values(table, row, store.obs_code[o], grlpr, q)


@njit(cache=True)
def replay_policy(store: Store, epsilon: float, rng: np.random.Generator, passes: int) -> int:
    chosen = 0
    for _ in range(passes):
        for o in range(store.fill[OBS]):
            chosen += epsilon_greedy(store.obs_q[o], epsilon, rng)
    return chosen


@njit(cache=True)
def replay_advance(store: Store, world: WorldArrays, params: SimParams,
                   rng: np.random.Generator, passes: int) -> float:
    pose, rewards = np.zeros(3), 0.0
    for _ in range(passes):
        for s in range(store.fill[STEPS]):
            pose[:] = store.step_pose[s]
            rewards += advance(pose, store.step_int[s, 0], store.step_int[s, 1], world.walls,
                               world.goal, params, rng)[0]
    return rewards


@njit(cache=True)
def replay_learn(store: Store, table: QTable, traces: Traces, lp: LearnParams,
                 q: np.ndarray) -> None:
    for s in range(store.fill[STEPS]):  # one pass: the updates change the table
        if store.step_flags[s, 0]:
            clear_traces(traces)
        i = store.step_int[s]
        learn_step(table, traces, i[2], i[3], i[0], store.step_reward[s], store.step_q_next[s],
                   i[4], store.step_flags[s, 1], store.step_flags[s, 2], lp, q)




@njit(cache=True)
def replay_observation(store: Store, world: WorldArrays, params: SimParams, rp: ReprParams,
                       rng: np.random.Generator, buf: SensorBuffers, key: np.ndarray,
                       passes: int) -> int:
    """The engine's own observation (sense_key) at every recorded pose, with its episode's
    holes put in place (a copy once per episode)."""
    codes = 0
    for _ in range(passes):
        last = -1
        for o in range(store.fill[OBS]):
            e = store.obs_episode[o]
            if e != last:
                buf.holes[:] = store.ep_holes[e]
                buf.hole_count[:] = store.ep_hole_count[e]
                last = e
            codes |= sense_key(store.obs_pose[o], world, params, rp, rng, buf, key)
    return codes


@njit(cache=True)
def replay_empty_observation(pose: np.ndarray, world: WorldArrays, params: SimParams,
                             rp: ReprParams, rng: np.random.Generator, buf: SensorBuffers,
                             key: np.ndarray, count: int) -> int:
    """sense_key ``count`` times at a pose with no wall in range: what an observation costs
    when there is nothing to see (the call chain, 7 sines and cosines, one cull)."""
    codes = 0
    for _ in range(count):
        codes |= sense_key(pose, world, params, rp, rng, buf, key)
    return codes
