"""Putting the robot somewhere by hand, and sensing there with the noise kept as it was.

The web visualiser lets a person drag the robot (docs/web.md, "Explore by hand"). Each new
pose needs a new observation, but no step of an episode: :func:`sense_at` moves the robot and
senses there. With :class:`FrozenNoise` (:func:`freeze`), the noise of the scan it was taken
from is kept: the same rho holes in every wall (they are intervals along the walls, so they
stay where they are in the world), the same endpoint jitter per piece, the same scans lost to
sigma. At the pose it was frozen at, sensing with it gives exactly that scan again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.arrays import WorldArrays
from sim.kernels.geometry import walls_near
from sim.kernels.robot import clearance
from sim.kernels.sensing import detect_lines, landmark_scan, observe
from sim.simulator import Simulator
from sim.validate import Reachability, reachability
from sim.world import World

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class FrozenNoise:
    """The random part of one scan (copies of the simulator's sensor buffers)."""

    holes: np.ndarray  # (num_walls, max_holes, 2) hole intervals along each wall
    hole_count: np.ndarray  # (num_walls,)
    jitter: np.ndarray  # (cap, 4) uniforms of the endpoint moves, by piece
    dropped: np.ndarray  # (num_rays,) bool, scans lost to sigma


def freeze(sim: Simulator) -> FrozenNoise:
    """The noise of the simulator's current observation."""
    b = sim.buffers
    return FrozenNoise(b.holes.copy(), b.hole_count.copy(), b.jitter.copy(),
                       b.ray_dropped.copy())


def fits(sim: Simulator, frozen: FrozenNoise) -> bool:
    """Whether ``frozen`` was taken from buffers shaped like the simulator's (a new noise
    level or world reshapes them)."""
    b = sim.buffers
    return (frozen.holes.shape == b.holes.shape and frozen.jitter.shape == b.jitter.shape
            and frozen.dropped.shape == b.ray_dropped.shape)


def placeable(arrays: WorldArrays, robot_radius: float, x: float, y: float) -> bool:
    """Whether the robot's disc fits at (x, y): inside the world's bounds and touching no
    wall (a person may put it anywhere the simulator could have driven it)."""
    xmin, ymin, xmax, ymax = (float(v) for v in arrays.bounds)
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        return False
    return bool(clearance(x, y, arrays.walls) > robot_radius)


@dataclass(frozen=True)
class FreeSpace:
    """The places the robot can drive to: the cells connected to the goal
    (``sim.validate.reachability``), not the insides of walled-off blocks."""

    reach: Reachability
    x0: float
    y0: float

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) is in a connected cell or next to one (cells are r / 4 wide)."""
        reached = self.reach.reached
        col = int((x - self.x0) / self.reach.cell_size)
        row = int((y - self.y0) / self.reach.cell_size)
        if not (0 <= row < reached.shape[0] and 0 <= col < reached.shape[1]):
            return False
        return bool(reached[max(0, row - 1):row + 2, max(0, col - 1):col + 2].any())


_FREE: dict[tuple[int, float], tuple[World, FreeSpace]] = {}
_FREE_KEPT = 16


def free_space(world: World, robot_radius: float) -> FreeSpace:
    """The world's :class:`FreeSpace` (computed once per world object and radius)."""
    key = (id(world), robot_radius)
    entry = _FREE.get(key)
    if entry is None or entry[0] is not world:
        if len(_FREE) >= _FREE_KEPT:
            _FREE.pop(next(iter(_FREE)))
        entry = (world, FreeSpace(reachability(world, robot_radius=robot_radius),
                                  world.bounds.xmin, world.bounds.ymin))
        _FREE[key] = entry
    return entry[1]


def sense_at(sim: Simulator, pose: Pose, frozen: FrozenNoise | None = None) -> None:
    """Put the robot at ``pose`` and observe there: fresh noise from the simulator's
    Generator, or the noise of ``frozen`` (no random draw at all). The episode's step count
    and status are the caller's business."""
    sim.pose[:] = pose
    a, b = sim.arrays, sim.buffers
    if frozen is None or not fits(sim, frozen):
        sim.num_lines = int(observe(sim.pose, a.walls, a.landmarks, sim.params, sim.rng, b))
        return
    params = sim.params
    b.counts[0] = walls_near(sim.pose[0], sim.pose[1], max(params.line_range,
                             params.landmark_range), a.walls, b.near)
    # sigma = 1: the scans hit what they hit, no draw; then the frozen losses
    landmark_scan(sim.pose, a.walls, a.landmarks, params._replace(sigma=1.0), sim.rng, b)
    b.ray_dropped[:] = frozen.dropped
    b.landmarks[frozen.dropped] = -1
    b.holes[:] = frozen.holes
    b.hole_count[:] = frozen.hole_count
    b.jitter[:] = frozen.jitter
    # the observation's own line detection (merged lines included), with nothing drawn
    sim.num_lines = int(detect_lines(sim.pose, a.walls, params, sim.rng, b, False, False))


