"""One robot in one world: the Python face of the kernels.

Used by the Gymnasium env, the web app and evaluation. The training loop does not go
through this class; it calls the same kernels from compiled code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.arrays import WorldArrays, world_arrays
from sim.config import RUNNING, SimConfig, SimParams
from sim.kernels.noise import max_holes_per_wall
from sim.kernels.robot import clearance, random_start
from sim.kernels.sensing import (
    SensorBuffers,
    advance_and_observe,
    draw_episode_holes,
    make_buffers,
    observe,
)
from sim.world import Pose, World


@dataclass(frozen=True)
class StepResult:
    reward: float
    status: int  # sim.config RUNNING, GOAL, COLLISION or TIMEOUT

    @property
    def done(self) -> bool:
        return self.status != RUNNING


@dataclass(frozen=True)
class Observation:
    """What the robot perceived at one step (arrays are copies, safe to keep)."""

    landmarks: np.ndarray  # (num_rays,) int64, -1 = no landmark
    lines_robot: np.ndarray  # (n, 4) detected segments, robot frame (+y heading, +x right)
    lines_world: np.ndarray  # (n, 4) the same segments in the world frame
    ray_ends: np.ndarray  # (num_rays, 2) world point where each scan ends (hit or range)
    ray_walls: np.ndarray  # (num_rays,) int64 true wall hit, -1 none
    ray_dropped: np.ndarray  # (num_rays,) bool, scan lost to sigma


class Simulator:
    """A robot in a world, with all randomness from one seeded numpy Generator."""

    def __init__(self, world: World, config: SimConfig | None = None, seed: int = 0) -> None:
        self.world = world
        self.arrays: WorldArrays = world_arrays(world)
        self.rng = np.random.default_rng(seed)
        self.pose = np.zeros(3)
        self.steps = 0
        self.status = RUNNING
        self.config = config or SimConfig()
        self._params = self.config.kernel_params()
        self.buffers: SensorBuffers = make_buffers(self.arrays, self._params)
        self.num_lines = 0

    # --- configuration -----------------------------------------------------------------
    def set_config(self, config: SimConfig) -> None:
        """Change parameters (rho, sigma, ...) from the next step on."""
        old = self._params
        self.config = config
        self._params = config.kernel_params()
        holes = max_holes_per_wall(self.buffers.lines_geometry, self._params.rho,
                                   self._params.hole_unit_length)
        lines = self.buffers.lines.shape[0]
        if holes > self.buffers.holes.shape[1] or self._params.max_lines != lines:
            self.buffers = make_buffers(self.arrays, self._params)
        hole_fields = ("rho", "hole_width", "hole_unit_length", "redraw_per_step",
                       "holes_per_line", "holes_separate", "merge_collinear")
        noise_changed = any(getattr(old, f) != getattr(self._params, f) for f in hole_fields)
        if noise_changed:  # holes drawn once per episode must match the new noise now
            draw_episode_holes(self.arrays.walls, self._params, self.rng, self.buffers)

    @property
    def params(self) -> SimParams:
        return self._params

    # --- episode -----------------------------------------------------------------------
    def reset(self, pose: Pose | tuple[float, float, float] | None = None) -> None:
        """Start an episode at ``pose``, or at a random collision-free pose of the start regions."""
        if pose is None:
            a = self.arrays
            min_clear = self.config.robot_radius + self.config.start_clearance
            if not random_start(self.rng, a.walls, a.start_vertices, a.start_offsets,
                                a.start_cdf, min_clear, self.pose):
                raise RuntimeError(f"world {self.world.name!r}: no collision-free start found")
        elif isinstance(pose, Pose):
            self.pose[:] = (pose.x, pose.y, pose.theta)
        else:
            self.pose[:] = pose
        self.steps = 0
        self.status = RUNNING
        draw_episode_holes(self.arrays.walls, self._params, self.rng, self.buffers)
        self._sense()

    def step(self, action: int) -> StepResult:
        if self.status != RUNNING:
            raise RuntimeError("the episode has ended: call reset() first")
        if not 0 <= action < self.config.num_actions:
            raise ValueError(f"action must be in 0..{self.config.num_actions - 1}, got {action}")
        a = self.arrays
        # like the training loop: no observation after a terminal step (goal, collision), so
        # the random stream stays the same as there; the last observation stays shown
        reward, status, num_lines = advance_and_observe(
            self.pose, action, self.steps, a.walls, a.goal, a.landmarks, self._params,
            self.rng, self.buffers)
        self.steps += 1
        self.status = int(status)
        if num_lines >= 0:
            self.num_lines = int(num_lines)
        return StepResult(float(reward), self.status)

    def _sense(self) -> None:
        a = self.arrays
        self.num_lines = int(observe(self.pose, a.walls, a.landmarks, self._params,
                                     self.rng, self.buffers))

    # --- what the robot sees -----------------------------------------------------------
    def observe(self) -> Observation:
        b, n = self.buffers, self.num_lines
        angles = self.pose[2] + self._params.ray_angles
        directions = np.stack([np.cos(angles), np.sin(angles)], 1)
        ends = self.pose[:2] + b.ray_distance[:, None] * directions
        return Observation(
            landmarks=b.landmarks.copy(),
            lines_robot=b.lines[:n].copy(),
            lines_world=b.lines_world[:n].copy(),
            ray_ends=ends,
            ray_walls=b.ray_wall.copy(),
            ray_dropped=b.ray_dropped.copy(),
        )

    def clearance(self) -> float:
        """Distance from the robot centre to the nearest true wall, m."""
        return float(clearance(self.pose[0], self.pose[1], self.arrays.walls))
