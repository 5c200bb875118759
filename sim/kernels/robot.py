"""The robot: noisy motion, collision with the true walls, goal test, random starts."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sim.config import BACK_UP, FORWARD, SPIN, TURN_LEFT, SimParams
from sim.kernels.geometry import (
    point_in_polygon,
    point_segment_distance2,
    segment_segment_distance2,
)

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def move(pose: np.ndarray, action: int, params: SimParams, rng: np.random.Generator) -> None:
    """Apply one action to ``pose`` (x, y, theta) in place.

    A turn changes the heading by ``turn_angle`` and moves ``turn_forward`` along the mean
    heading of the step; forward moves ``forward_step``. Gaussian noise: the distance by
    ``distance_noise`` (relative), the turn by ``turn_noise`` (relative), and every action's
    heading by ``heading_noise`` (absolute), three independent normals. All three are drawn
    every step, whatever the action, so the random stream does not depend on the actions.
    """
    n_distance = rng.standard_normal()
    n_turn = rng.standard_normal()
    n_heading = rng.standard_normal()
    if action == FORWARD:
        distance, turn = params.forward_step, 0.0
    elif action == TURN_LEFT:
        distance, turn = params.turn_forward, params.turn_angle
    elif action == SPIN:
        distance, turn = 0.0, params.spin_angle
    elif action == BACK_UP:
        distance, turn = -params.back_up_step, 0.0
    else:  # TURN_RIGHT
        distance, turn = params.turn_forward, -params.turn_angle
    distance *= 1.0 + params.distance_noise * n_distance
    turn = turn * (1.0 + params.turn_noise * n_turn) + params.heading_noise * n_heading
    mid = pose[2] + 0.5 * turn
    pose[0] += distance * math.cos(mid)
    pose[1] += distance * math.sin(mid)
    pose[2] = (pose[2] + turn) % TWO_PI


@njit(cache=True)
def collides(
    x0: float, y0: float, x1: float, y1: float, radius: float, walls: np.ndarray
) -> bool:
    """Whether the disc swept from (x0, y0) to (x1, y1) touches a true wall."""
    r2 = radius * radius
    lo_x, hi_x = min(x0, x1) - radius, max(x0, x1) + radius
    lo_y, hi_y = min(y0, y1) - radius, max(y0, y1) + radius
    for i in range(walls.shape[0]):
        wx0, wy0, wx1, wy1 = walls[i, 0], walls[i, 1], walls[i, 2], walls[i, 3]
        if max(wx0, wx1) < lo_x or min(wx0, wx1) > hi_x:
            continue
        if max(wy0, wy1) < lo_y or min(wy0, wy1) > hi_y:
            continue
        if segment_segment_distance2(x0, y0, x1, y1, wx0, wy0, wx1, wy1) < r2:
            return True
    return False


@njit(cache=True)
def clearance(x: float, y: float, walls: np.ndarray) -> float:
    """Distance from the robot centre to the nearest wall."""
    best = np.inf
    for i in range(walls.shape[0]):
        d2 = point_segment_distance2(x, y, walls[i, 0], walls[i, 1], walls[i, 2], walls[i, 3])
        best = min(best, d2)
    return math.sqrt(best)


@njit(cache=True)
def in_goal(x: float, y: float, goal: np.ndarray) -> bool:
    return point_in_polygon(x, y, goal)


@njit(cache=True)
def random_start(
    rng: np.random.Generator, walls: np.ndarray, start_vertices: np.ndarray,
    start_offsets: np.ndarray, start_cdf: np.ndarray, min_clearance: float, pose: np.ndarray,
) -> bool:
    """Draw a uniform pose in the start regions with ``min_clearance`` to every wall.

    Rejection sampling in the bounding box of a polygon chosen by area. Returns False if no
    pose was found in 100,000 tries (validation makes sure that does not happen).
    """
    for _ in range(100_000):
        u = rng.random()
        j = 0
        while j < start_cdf.shape[0] - 1 and start_cdf[j] < u:
            j += 1
        polygon = start_vertices[start_offsets[j] : start_offsets[j + 1]]
        lo_x, hi_x = polygon[:, 0].min(), polygon[:, 0].max()
        lo_y, hi_y = polygon[:, 1].min(), polygon[:, 1].max()
        x = lo_x + (hi_x - lo_x) * rng.random()
        y = lo_y + (hi_y - lo_y) * rng.random()
        theta = TWO_PI * rng.random()
        if not point_in_polygon(x, y, polygon):
            continue
        if clearance(x, y, walls) < min_clearance:
            continue
        pose[0], pose[1], pose[2] = x, y, theta
        return True
    return False
