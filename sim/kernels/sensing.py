"""One observation of the robot, and one step of an episode, compiled with numba.

An observation is the landmark scan (which wall each of the ``num_rays`` rays hits first,
or -1) and the detected line segments in the robot frame (+y along the heading, +x to the
right). Line detection sees what a laser range finder on the robot could see: the parts of
walls within ``line_range`` that no nearer wall hides; then the rho noise model and
prolongation apply (``sim/kernels/noise.py``). Landmark reliability ``sigma``: each scan is
correct with probability sigma, else it reports -1.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from sim.arrays import WorldArrays
from sim.config import (
    BACK_UP,
    COLLISION,
    GOAL,
    RUNNING,
    SPIN,
    TIMEOUT,
    SimParams,
)
from sim.kernels.geometry import ray_cast, visible_intervals, walls_near
from sim.kernels.noise import (
    cut_holes,
    draw_holes,
    draw_jitter,
    max_holes_per_wall,
    merge_into_lines,
    pieces_to_lines,
)
from sim.kernels.robot import collides, in_goal, move
from sim.lines import JOINT_TOLERANCE, collinear_chains


class SensorBuffers(NamedTuple):
    """Preallocated arrays one observation is written into (see docs/architecture.md)."""

    near: np.ndarray  # (num_walls,) int64 indices of walls within sensor range
    landmarks: np.ndarray  # (num_rays,) int64 reported landmark id, -1 = none
    ray_wall: np.ndarray  # (num_rays,) int64 true wall hit, -1 = none within range
    ray_distance: np.ndarray  # (num_rays,) float64 distance to the hit (range when none)
    ray_dropped: np.ndarray  # (num_rays,) bool: scan lost to sigma
    vis_wall: np.ndarray  # (cap,) int64 visible pieces: wall index
    vis_t0: np.ndarray  # (cap,) float64 ... and parameter interval along the wall
    vis_t1: np.ndarray
    holes: np.ndarray  # (num_walls, max_holes, 2) float64 hole intervals along each wall
    hole_count: np.ndarray  # (num_walls,) int64
    piece_wall: np.ndarray  # (cap,) int64 pieces after cutting the holes
    piece_t0: np.ndarray
    piece_t1: np.ndarray
    jitter: np.ndarray  # (cap, 4) float64 uniforms of the endpoint moves
    lines_world: np.ndarray  # (cap, 4) float64 detected segments, world frame
    lines: np.ndarray  # (cap, 4) float64 detected segments, robot frame
    counts: np.ndarray  # (4,) int64: near walls, visible pieces, noisy pieces, lines
    scratch: np.ndarray  # (num_walls, 2) float64
    # the lines of collinear walls (sim/lines.py), used when params.merge_collinear is on
    lines_geometry: np.ndarray  # (num_lines, 4) float64 the lines, as walls are
    line_of_wall: np.ndarray  # (num_walls,) int64
    line_span: np.ndarray  # (num_walls, 2) float64 a wall's ends as parameters of its line
    line_tolerance: np.ndarray  # (num_lines,) float64 JOINT_TOLERANCE as a parameter
    near_lines: np.ndarray  # (num_lines,) int64 lines of the near walls
    line_marked: np.ndarray  # (num_lines,) bool scratch
    merged_line: np.ndarray  # (cap,) int64 visible intervals of lines, merged
    merged_t0: np.ndarray
    merged_t1: np.ndarray


def make_buffers(arrays: WorldArrays, params: SimParams) -> SensorBuffers:
    """Buffers sized for ``arrays`` and ``params`` (rho decides the hole capacity)."""
    num_walls = arrays.walls.shape[0]
    cap = params.max_lines
    num_rays = params.ray_angles.shape[0]
    chains = collinear_chains(arrays.walls)
    num_lines = chains.lines.shape[0]
    lengths = np.hypot(chains.lines[:, 2] - chains.lines[:, 0],
                       chains.lines[:, 3] - chains.lines[:, 1])
    holes = max_holes_per_wall(chains.lines, params.rho, params.hole_unit_length)
    return SensorBuffers(
        near=np.zeros(num_walls, np.int64),
        landmarks=np.full(num_rays, -1, np.int64),
        ray_wall=np.full(num_rays, -1, np.int64),
        ray_distance=np.zeros(num_rays, np.float64),
        ray_dropped=np.zeros(num_rays, np.bool_),
        vis_wall=np.zeros(cap, np.int64),
        vis_t0=np.zeros(cap, np.float64),
        vis_t1=np.zeros(cap, np.float64),
        holes=np.zeros((num_walls, holes, 2), np.float64),
        hole_count=np.zeros(num_walls, np.int64),
        piece_wall=np.zeros(cap, np.int64),
        piece_t0=np.zeros(cap, np.float64),
        piece_t1=np.zeros(cap, np.float64),
        jitter=np.zeros((cap, 4), np.float64),
        lines_world=np.zeros((cap, 4), np.float64),
        lines=np.zeros((cap, 4), np.float64),
        counts=np.zeros(4, np.int64),
        scratch=np.zeros((max(num_walls, 1), 2), np.float64),
        lines_geometry=chains.lines,
        line_of_wall=chains.line_of_wall,
        line_span=chains.span,
        line_tolerance=JOINT_TOLERANCE / np.maximum(lengths, JOINT_TOLERANCE),
        near_lines=np.zeros(num_lines, np.int64),
        line_marked=np.zeros(num_lines, np.bool_),
        merged_line=np.zeros(cap, np.int64),
        merged_t0=np.zeros(cap, np.float64),
        merged_t1=np.zeros(cap, np.float64),
    )


@njit(cache=True, inline="always")
def landmark_scan(
    pose: np.ndarray, walls: np.ndarray, landmarks: np.ndarray, params: SimParams,
    rng: np.random.Generator, buf: SensorBuffers,
) -> None:
    """The landmark scans, with sigma reliability (one uniform per ray if sigma < 1)."""
    n_near = buf.counts[0]
    for k in range(params.ray_angles.shape[0]):
        angle = pose[2] + params.ray_angles[k]
        wall, distance = ray_cast(
            pose[0], pose[1], math.cos(angle), math.sin(angle), params.landmark_range,
            walls, buf.near, n_near,
        )
        buf.ray_wall[k] = wall
        buf.ray_distance[k] = distance
        dropped = params.sigma < 1.0 and rng.random() >= params.sigma
        buf.ray_dropped[k] = dropped
        buf.landmarks[k] = -1 if (wall < 0 or dropped) else landmarks[wall]


@njit(cache=True, inline="always")
def to_robot_frame(pose: np.ndarray, world: np.ndarray, n: int, out: np.ndarray) -> None:
    """Robot frame: +y along the heading, +x to the right."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for i in range(n):
        for e in range(2):
            dx, dy = world[i, 2 * e] - pose[0], world[i, 2 * e + 1] - pose[1]
            out[i, 2 * e] = dx * s - dy * c
            out[i, 2 * e + 1] = dx * c + dy * s


@njit(cache=True, inline="always")
def _near_lines(buf: SensorBuffers) -> int:
    """The lines of the near walls, each once, in order of first appearance."""
    n = 0
    for k in range(buf.counts[0]):
        line = buf.line_of_wall[buf.near[k]]
        if not buf.line_marked[line]:
            buf.line_marked[line] = True
            buf.near_lines[n] = line
            n += 1
    for k in range(n):
        buf.line_marked[buf.near_lines[k]] = False
    return n


@njit(cache=True, inline="always")
def detect_lines(
    pose: np.ndarray, walls: np.ndarray, params: SimParams, rng: np.random.Generator,
    buf: SensorBuffers, redraw_holes: bool, draw_jitter_too: bool,
) -> int:
    """Visible parts of the walls, cut by the rho holes, jittered, prolonged, robot frame.

    ``redraw_holes`` / ``draw_jitter_too`` False: the holes / the jitter already in ``buf``
    are used as they are (frozen noise, ``sim.placement``), nothing is drawn for them.

    With ``merge_collinear`` the visible parts are first joined into the lines of collinear
    walls (sim/lines.py), and holes, jitter and prolongation apply to those lines.
    """
    n_near = buf.counts[0]
    n_vis = visible_intervals(
        pose[0], pose[1], params.line_range, walls, buf.near, n_near,
        buf.vis_wall, buf.vis_t0, buf.vis_t1, buf.scratch,
    )
    buf.counts[1] = n_vis
    units, unit, t0, t1, n_units = walls, buf.vis_wall, buf.vis_t0, buf.vis_t1, n_vis
    if params.merge_collinear:
        units, unit, t0, t1 = buf.lines_geometry, buf.merged_line, buf.merged_t0, buf.merged_t1
        n_units = merge_into_lines(buf.line_of_wall, buf.line_span, buf.vis_wall, buf.vis_t0,
                                   buf.vis_t1, n_vis, unit, t0, t1, buf.line_tolerance)
    if params.rho >= 0:
        if redraw_holes:
            if params.merge_collinear:
                draw_holes(rng, units, buf.near_lines, _near_lines(buf), params, buf.holes,
                           buf.hole_count)
            else:
                draw_holes(rng, units, buf.near, n_near, params, buf.holes, buf.hole_count)
        n_pieces = cut_holes(
            units, unit, t0, t1, n_units, buf.holes, buf.hole_count,
            buf.piece_wall, buf.piece_t0, buf.piece_t1,
        )
        if draw_jitter_too:
            draw_jitter(rng, n_pieces, buf.jitter)
        n_lines = pieces_to_lines(
            units, buf.piece_wall, buf.piece_t0, buf.piece_t1, n_pieces, buf.jitter,
            params.endpoint_jitter, params.prolongation, buf.lines_world,
        )
    else:
        n_pieces = n_units
        n_lines = pieces_to_lines(
            units, unit, t0, t1, n_units, buf.jitter, 0.0, params.prolongation, buf.lines_world,
        )
    buf.counts[2] = n_pieces
    buf.counts[3] = n_lines
    to_robot_frame(pose, buf.lines_world, n_lines, buf.lines)
    return n_lines


@njit(cache=True, inline="always")
def observe(
    pose: np.ndarray, walls: np.ndarray, landmarks: np.ndarray, params: SimParams,
    rng: np.random.Generator, buf: SensorBuffers,
) -> int:
    """Fill ``buf`` with the observation at ``pose``; returns the number of detected lines.

    Random draws, in this order: sigma (one per ray, only if sigma < 1), holes (per near
    wall, only with rho noise drawn per step), jitter (four per noisy piece).
    """
    sensor_range = max(params.line_range, params.landmark_range)
    buf.counts[0] = walls_near(pose[0], pose[1], sensor_range, walls, buf.near)
    landmark_scan(pose, walls, landmarks, params, rng, buf)
    return detect_lines(pose, walls, params, rng, buf, params.redraw_per_step, True)


@njit(cache=True)
def draw_episode_holes(walls: np.ndarray, params: SimParams, rng: np.random.Generator,
                       buf: SensorBuffers) -> None:
    """With ``noise_redraw = "episode"``: the holes of every wall, once per episode."""
    if params.rho >= 0 and not params.redraw_per_step:
        units = buf.lines_geometry if params.merge_collinear else walls
        everything = np.arange(units.shape[0])
        draw_holes(rng, units, everything, units.shape[0], params, buf.holes, buf.hole_count)


@njit(cache=True, inline="always")
def advance(
    pose: np.ndarray, action: int, steps_taken: int, walls: np.ndarray, goal: np.ndarray,
    params: SimParams, rng: np.random.Generator,
) -> tuple[float, int]:
    """One step of an episode: move, then collision (true walls), goal, step limit.

    ``steps_taken`` counts the steps before this one. Returns (reward, status).
    """
    x0, y0 = pose[0], pose[1]
    move(pose, action, params, rng)
    if collides(x0, y0, pose[0], pose[1], params.robot_radius, walls):
        return params.reward_collision, COLLISION
    if in_goal(pose[0], pose[1], goal):
        return params.reward_goal, GOAL
    reward = params.reward_step
    if action == SPIN:
        reward = params.reward_spin
    elif action == BACK_UP:
        reward = params.reward_back_up
    if steps_taken + 1 >= params.step_limit:
        return reward, TIMEOUT
    return reward, RUNNING


@njit(cache=True, inline="always")
def advance_and_observe(
    pose: np.ndarray, action: int, steps_taken: int, walls: np.ndarray, goal: np.ndarray,
    landmarks: np.ndarray, params: SimParams, rng: np.random.Generator, buf: SensorBuffers,
) -> tuple[float, int, int]:
    """:func:`advance`, then :func:`observe` unless the step ended at a goal or a collision
    (as the training loop does, so the random stream is the same): one call from Python
    instead of two. A call that takes a ``Generator`` costs numba ~50 µs of argument handling
    (typing and unboxing it; measured here: 48 µs against 1.5 µs for a trivial function
    without one). Returns (reward, status, detected lines; -1 when not observed)."""
    reward, status = advance(pose, action, steps_taken, walls, goal, params, rng)
    n_lines = -1
    if status in (RUNNING, TIMEOUT):
        n_lines = observe(pose, walls, landmarks, params, rng, buf)
    return reward, status, n_lines
