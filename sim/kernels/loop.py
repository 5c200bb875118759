"""A compiled loop of episodes under a uniformly random policy (the simulator benchmark)."""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.config import RUNNING, SimParams
from sim.kernels.robot import random_start
from sim.kernels.sensing import SensorBuffers, advance, draw_episode_holes, observe


@njit(cache=True)
def random_policy_steps(
    walls: np.ndarray, landmarks: np.ndarray, goal: np.ndarray, start_vertices: np.ndarray,
    start_offsets: np.ndarray, start_cdf: np.ndarray, params: SimParams,
    rng: np.random.Generator, buf: SensorBuffers, num_steps: int,
) -> tuple[int, int]:
    """Run ``num_steps`` steps (sensing included) with random actions; (episodes, lines seen)."""
    pose = np.zeros(3)
    episodes, lines_seen, steps_in_episode = 0, 0, 0
    status = RUNNING + 1  # force a reset first
    min_clear = params.robot_radius + params.start_clearance
    for _ in range(num_steps):
        if status != RUNNING:
            random_start(rng, walls, start_vertices, start_offsets, start_cdf, min_clear, pose)
            draw_episode_holes(walls, params, rng, buf)
            lines_seen += observe(pose, walls, landmarks, params, rng, buf)
            episodes += 1
            steps_in_episode = 0
        action = int(rng.integers(0, params.num_actions))
        _, status = advance(pose, action, steps_in_episode, walls, goal, params, rng)
        steps_in_episode += 1
        if status == RUNNING:
            lines_seen += observe(pose, walls, landmarks, params, rng, buf)
    return episodes, lines_seen
