"""The slow, obviously-right twin of the sensing kernels, written with shapely 2.x.

Nothing here reuses the geometry of ``sim/kernels``: visibility is polygon clipping (each
wall within range minus the shadow polygons of all other walls), landmark scans intersect
shapely rays, collision is a shapely distance. Only the *random draws* come from the kernels
(:func:`~sim.kernels.robot.move`, :func:`~sim.kernels.robot.random_start`,
:func:`~sim.kernels.noise.draw_holes`), in the kernels' order, so that with the same seed
:class:`ReferenceSimulator` follows exactly the trajectory of the compiled simulator and the
tests can compare the two step by step. :func:`reference_random_policy_steps` is the twin of
:func:`sim.kernels.loop.random_policy_steps` (the benchmark's yardstick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from sim.arrays import WorldArrays
from sim.config import BACK_UP, COLLISION, GOAL, RUNNING, SPIN, TIMEOUT, SimConfig
from sim.kernels.noise import draw_holes, max_holes_per_wall
from sim.kernels.robot import move, random_start
from sim.lines import JOINT_TOLERANCE, collinear_chains

MIN_PIECE = 1e-9
"""Visible pieces shorter than this (metres) are dropped, as in the kernels."""
TOUCH = 1e-12
"""Pieces closer than this (metres) are one piece: shapely splits a line where a shadow
polygon merely touches it, a range finder does not."""

Interval = tuple[int, float, float]
"""(wall index, t0, t1): the part of a wall between parameters t0 < t1 (0 = start, 1 = end)."""


def wall_lines(walls: np.ndarray) -> np.ndarray:
    """The walls as an array of shapely LineStrings."""
    return shapely.linestrings(np.asarray(walls, dtype=np.float64).reshape(-1, 2, 2))


def _in_range(wall: np.ndarray, o: np.ndarray, line_range: float) -> tuple[float, float] | None:
    """Parameter interval of the wall inside the disc (o, line_range): foot point +- half chord."""
    a, d = wall[:2], wall[2:] - wall[:2]
    length2 = float(d @ d)
    t_foot = float((o - a) @ d) / length2
    foot = a + t_foot * d
    h2 = float((o - foot) @ (o - foot))
    if h2 >= line_range * line_range:
        return None
    half = math.sqrt(line_range * line_range - h2) / math.sqrt(length2)
    t0, t1 = max(0.0, t_foot - half), min(1.0, t_foot + half)
    return (t0, t1) if t0 < t1 else None


def shadow_polygon(wall: np.ndarray, o: np.ndarray, line_range: float) -> Polygon | None:
    """The region a wall hides from the viewer o: the quad (B0, B1, F1, F0) behind it.

    F_i lies on the ray from o through B_i, far enough that the far edge F0-F1 stays beyond
    the range circle. None when o is on the wall's line (the wall hides nothing).
    """
    b0, b1 = wall[:2], wall[2:]
    r0, r1 = b0 - o, b1 - o
    n0, n1 = math.hypot(*r0), math.hypot(*r1)
    if n0 == 0.0 or n1 == 0.0 or abs(r0[0] * r1[1] - r0[1] * r1[0]) < 1e-12 * n0 * n1:
        return None
    cos_half = math.sqrt(max(0.0, (1.0 + float(r0 @ r1) / (n0 * n1)) / 2.0))
    far = max(2.0 * line_range / max(cos_half, 1e-9), 2.0 * max(n0, n1))
    f0, f1 = o + far * r0 / n0, o + far * r1 / n1
    return Polygon([tuple(b0), tuple(b1), tuple(f1), tuple(f0)])


def _parameters(geometry: shapely.Geometry, wall: np.ndarray) -> list[tuple[float, float]]:
    """The line parts of ``geometry`` (lying on ``wall``) as sorted parameter intervals."""
    a, d = wall[:2], wall[2:] - wall[:2]
    length2 = float(d @ d)
    out = []
    for part in shapely.get_parts(geometry):
        if part.geom_type != "LineString" or part.is_empty:
            continue
        ts = (np.asarray(part.coords) - a) @ d / length2
        out.append((float(ts.min()), float(ts.max())))
    return sorted(out)


def _merge_and_drop(
    wall: int, intervals: list[tuple[float, float]], length: float
) -> list[Interval]:
    merged: list[list[float]] = []
    for t0, t1 in intervals:
        if merged and (t0 - merged[-1][1]) * length < TOUCH:
            merged[-1][1] = max(merged[-1][1], t1)
        else:
            merged.append([t0, t1])
    return [(wall, t0, t1) for t0, t1 in merged if (t1 - t0) * length >= MIN_PIECE]


def reference_visible(walls: np.ndarray, pose: np.ndarray, line_range: float) -> list[Interval]:
    """What a range finder at the pose sees: per wall, its part within range minus the shadow
    of every other wall. A wall whose line passes through the viewer (seen edge-on) is not
    seen. Ordered by wall, then t; pieces shorter than :data:`MIN_PIECE` are dropped."""
    walls = np.asarray(walls, dtype=np.float64)
    o = np.asarray(pose[:2], dtype=np.float64)
    shadows = [shadow_polygon(w, o, line_range) for w in walls]
    shadow_array = np.array([s if s is not None else Polygon() for s in shadows], dtype=object)
    result: list[Interval] = []
    for a, wall in enumerate(walls):
        if shadows[a] is None:
            continue  # edge-on
        span = _in_range(wall, o, line_range)
        if span is None:
            continue
        d = wall[2:] - wall[:2]
        seen: shapely.Geometry = LineString([tuple(wall[:2] + span[0] * d),
                                             tuple(wall[:2] + span[1] * d)])
        hit = np.flatnonzero(shapely.intersects(seen, shadow_array))
        for b in hit:
            if b != a:
                seen = seen.difference(shadow_array[b])
        result.extend(_merge_and_drop(a, _parameters(seen, wall), math.hypot(*d)))
    return result


def reference_line_intervals(walls: np.ndarray, lines: np.ndarray, line_of_wall: np.ndarray,
                             visible: list[Interval]) -> list[Interval]:
    """The visible wall intervals as intervals of their lines (``sim/lines.py``), joined where
    they touch: each interval's end points are projected onto its line by shapely, sorted,
    and intervals less than ``JOINT_TOLERANCE`` apart merged. Ordered by line, then t."""
    by_line: dict[int, list[tuple[float, float]]] = {}
    for wall, t0, t1 in visible:
        line = int(line_of_wall[wall])
        axis = LineString(lines[line].reshape(2, 2))
        a, d = walls[wall, :2], walls[wall, 2:] - walls[wall, :2]
        ends = [axis.project(Point(*(a + t * d)), normalized=True) for t in (t0, t1)]
        by_line.setdefault(line, []).append((min(ends), max(ends)))
    result: list[Interval] = []
    for line in sorted(by_line):
        length = math.hypot(*(lines[line, 2:] - lines[line, :2]))
        merged: list[list[float]] = []
        for t0, t1 in sorted(by_line[line]):
            if merged and (t0 - merged[-1][1]) * length <= JOINT_TOLERANCE:
                merged[-1][1] = max(merged[-1][1], t1)
            else:
                merged.append([t0, t1])
        result.extend((line, t0, t1) for t0, t1 in merged)
    return result


def reference_pieces(
    walls: np.ndarray, visible: list[Interval], holes: np.ndarray, hole_count: np.ndarray
) -> list[Interval]:
    """Each visible interval minus the holes of its wall (``holes[w, :hole_count[w]]``,
    parameter intervals), by subtracting one hole after the other from a list of intervals."""
    pieces: list[Interval] = []
    for wall, t0, t1 in visible:
        length = math.hypot(walls[wall, 2] - walls[wall, 0], walls[wall, 3] - walls[wall, 1])
        remaining = [(t0, t1)]
        for h0, h1 in holes[wall, : hole_count[wall]]:
            next_remaining = []
            for a, b in remaining:
                if h1 <= a or h0 >= b:
                    next_remaining.append((a, b))
                    continue
                if h0 > a:
                    next_remaining.append((a, float(h0)))
                if h1 < b:
                    next_remaining.append((float(h1), b))
            remaining = next_remaining
        pieces.extend((wall, a, b) for a, b in remaining if (b - a) * length >= MIN_PIECE)
    return pieces


def to_robot_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points (n, 2) in the robot frame (+y heading, +x right), by complex rotation."""
    z = (points[:, 0] - pose[0]) + 1j * (points[:, 1] - pose[1])
    w = z * np.exp(-1j * pose[2])  # real part along the heading, imaginary part to the left
    return np.stack([-w.imag, w.real], axis=1)


def reference_lines(
    walls: np.ndarray, pieces: list[Interval], pose: np.ndarray, jitter: np.ndarray,
    jitter_size: float, prolongation: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The detected segments (world frame, robot frame), both (n, 4).

    Piece p's endpoints move by ``jitter_size * jitter[p, 0]`` in direction
    ``2 pi jitter[p, 1]`` (start) and likewise with ``jitter[p, 2:]`` (end): the uniforms the
    kernel drew. Then each segment grows by ``prolongation`` at both ends.
    """
    world = np.zeros((len(pieces), 4))
    for p, (wall, t0, t1) in enumerate(pieces):
        a, d = walls[wall, :2], walls[wall, 2:] - walls[wall, :2]
        start, end = a + t0 * d, a + t1 * d
        if jitter_size > 0.0:
            for point, (u_r, u_phi) in ((start, jitter[p, :2]), (end, jitter[p, 2:])):
                point += jitter_size * u_r * np.array([math.cos(2 * math.pi * u_phi),
                                                       math.sin(2 * math.pi * u_phi)])
        direction = end - start
        norm = math.hypot(*direction)
        if prolongation > 0.0 and norm > 0.0:
            step = prolongation * direction / norm
            start, end = start - step, end + step
        world[p] = (*start, *end)
    robot = to_robot_frame(world.reshape(-1, 2), pose).reshape(-1, 4)
    return world, robot


def reference_landmarks(
    walls: np.ndarray, landmarks: np.ndarray, pose: np.ndarray, ray_angles: np.ndarray,
    landmark_range: float, dropped: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Landmark scans: (reported ids, -1 none; true wall hit, -1 none; distance, range if none).

    Each ray is a shapely LineString of length ``landmark_range``; the nearest intersection
    wins, ties to the lower wall index. ``dropped`` marks scans lost to sigma.
    """
    lines = wall_lines(walls)
    origin = Point(pose[0], pose[1])
    n = len(ray_angles)
    ids, hits, distances = np.full(n, -1), np.full(n, -1), np.full(n, float(landmark_range))
    for k, angle in enumerate(ray_angles):
        heading = pose[2] + angle
        end = (pose[0] + landmark_range * math.cos(heading),
               pose[1] + landmark_range * math.sin(heading))
        crossings = shapely.intersection(LineString([(pose[0], pose[1]), end]), lines)
        found = ~shapely.is_empty(crossings)
        if not found.any():
            continue
        d = np.where(found, shapely.distance(origin, crossings), np.inf)
        best = int(np.argmin(d))
        if d[best] >= landmark_range:
            continue
        hits[k], distances[k] = best, d[best]
        ids[k] = -1 if dropped[k] else landmarks[best]
    return ids, hits, distances


def reference_collides(
    x0: float, y0: float, x1: float, y1: float, radius: float, walls: np.ndarray
) -> bool:
    """Whether the disc swept from (x0, y0) to (x1, y1) comes closer than ``radius`` to a wall."""
    path = Point(x0, y0) if (x0, y0) == (x1, y1) else LineString([(x0, y0), (x1, y1)])
    return bool((shapely.distance(path, wall_lines(walls)) < radius).any())


@dataclass(frozen=True)
class ReferenceObservation:
    landmarks: np.ndarray  # (num_rays,) reported ids, -1 none
    ray_walls: np.ndarray  # (num_rays,) true wall hit, -1 none
    ray_distances: np.ndarray  # (num_rays,)
    visible: list[Interval]
    pieces: list[Interval]
    lines_world: np.ndarray  # (n, 4)
    lines: np.ndarray  # (n, 4) robot frame


class ReferenceSimulator:
    """One robot in one world, stepping like ``sim/kernels/loop.py`` but sensing with shapely.

    Draws its random numbers from ``rng`` in the kernels' order (start, motion, sigma, holes,
    jitter), so it reproduces the compiled simulator's trajectory for the same seed.
    """

    def __init__(self, arrays: WorldArrays, config: SimConfig, rng: np.random.Generator) -> None:
        self.arrays, self.config, self.rng = arrays, config, rng
        self.params = config.kernel_params()
        self.pose = np.zeros(3)
        self.steps = 0
        self.status = RUNNING
        self._lines = wall_lines(arrays.walls)
        self._goal = Polygon(arrays.goal)
        shapely.prepare(self._goal)
        self.chains = collinear_chains(arrays.walls)
        self.units = self.chains.lines if config.merge_collinear else arrays.walls
        capacity = max_holes_per_wall(self.chains.lines, self.params.rho, config.hole_unit_length)
        self.holes = np.zeros((len(arrays.walls), capacity, 2))
        self.hole_count = np.zeros(len(arrays.walls), dtype=np.int64)

    def reset(self, pose: np.ndarray | None = None) -> ReferenceObservation:
        a = self.arrays
        if pose is None:
            min_clear = self.config.robot_radius + self.config.start_clearance
            if not random_start(self.rng, a.walls, a.start_vertices, a.start_offsets,
                                a.start_cdf, min_clear, self.pose):
                raise RuntimeError("no collision-free start found")
        else:
            self.pose[:] = pose
        self.steps, self.status = 0, RUNNING
        if self.params.rho >= 0 and not self.params.redraw_per_step:
            self._draw_holes(np.arange(len(self.units)))
        return self.observe()

    def step(self, action: int) -> tuple[float, int]:
        """Move, then collision (true walls), goal, step limit: (reward, status)."""
        x0, y0 = self.pose[0], self.pose[1]
        move(self.pose, action, self.params, self.rng)
        self.steps += 1
        reward, status = self.config.reward_step, RUNNING
        if action == SPIN:
            reward = self.config.reward_spin
        elif action == BACK_UP:
            reward = self.config.reward_back_up
        if reference_collides(x0, y0, self.pose[0], self.pose[1], self.config.robot_radius,
                              self.arrays.walls):
            reward, status = self.config.reward_collision, COLLISION
        elif self._goal.contains(Point(self.pose[0], self.pose[1])):
            reward, status = self.config.reward_goal, GOAL
        elif self.steps >= self.config.step_limit:
            status = TIMEOUT
        self.status = status
        return reward, status

    def _draw_holes(self, indices: np.ndarray) -> None:
        draw_holes(self.rng, self.units, indices.astype(np.int64), len(indices), self.params,
                   self.holes, self.hole_count)

    def observe(self) -> ReferenceObservation:
        c, a, pose = self.config, self.arrays, self.pose
        sensor_range = max(c.line_range, c.landmark_range)
        near = np.flatnonzero(shapely.dwithin(self._lines, Point(pose[0], pose[1]), sensor_range))
        if c.sigma < 1.0:
            dropped = self.rng.random(c.num_rays) >= c.sigma
        else:
            dropped = np.zeros(c.num_rays, dtype=bool)
        ids, hits, distances = reference_landmarks(
            a.walls, a.landmarks, pose, self.params.ray_angles, c.landmark_range, dropped
        )
        visible = reference_visible(a.walls, pose, c.line_range)
        seen = visible
        if c.merge_collinear:
            seen = reference_line_intervals(a.walls, self.chains.lines, self.chains.line_of_wall,
                                            visible)
            # the kernel draws holes for the lines of the near walls, in order of appearance
            near = np.array(list(dict.fromkeys(self.chains.line_of_wall[near].tolist())),
                            dtype=np.int64)
        if c.rho is None:
            pieces, jitter, jitter_size = seen, np.zeros((len(seen), 4)), 0.0
        else:
            if self.params.redraw_per_step:
                self._draw_holes(near)
            pieces = reference_pieces(self.units, seen, self.holes, self.hole_count)
            jitter, jitter_size = self.rng.random((len(pieces), 4)), c.endpoint_jitter
        world, robot = reference_lines(self.units, pieces, pose, jitter, jitter_size,
                                       c.prolongation)
        return ReferenceObservation(ids, hits, distances, visible, pieces, world, robot)


def reference_random_policy_steps(
    arrays: WorldArrays, config: SimConfig, rng: np.random.Generator, num_steps: int
) -> tuple[int, int]:
    """Twin of :func:`sim.kernels.loop.random_policy_steps`: (episodes, lines seen)."""
    sim = ReferenceSimulator(arrays, config, rng)
    episodes, lines_seen, status = 0, 0, RUNNING + 1
    for _ in range(num_steps):
        if status != RUNNING:
            lines_seen += len(sim.reset().lines)
            episodes += 1
        action = int(rng.integers(0, config.num_actions))
        _, status = sim.step(action)
        if status == RUNNING:
            lines_seen += len(sim.observe().lines)
    return episodes, lines_seen
