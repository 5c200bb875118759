"""Geometric checks of a well-formed :class:`~sim.world.World` (shapely + a grid flood fill).

:func:`validate_world` returns every :class:`~sim.world.Problem` it finds (empty = usable):

- no wall shorter than :data:`~sim.geometry_checks.MIN_WALL_LENGTH`; walls, goal, start
  regions and test starts inside the bounds;
- the goal a valid polygon with an area, no wall through its interior;
- no two walls crossing or overlapping (meeting at end points and T-junctions is fine);
- each start region a valid polygon with room for the robot disc; each test start with room;
- the goal reachable by the robot disc from every start region and test start, decided by a
  flood fill on a grid (:func:`reachability`).

The geometric checks (all but reachability) are :mod:`sim.geometry_checks`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numba
import numpy as np
import shapely

from sim.config import SimConfig
from sim.geometry_checks import (
    bounds_problems,
    capped,
    goal_problems,
    start_problems,
    start_room,
    wall_length_problems,
    wall_pair_problems,
)
from sim.world import Problem, World

ROBOT_RADIUS: float = SimConfig.model_fields["robot_radius"].default
"""Robot disc radius used by the checks, m (SimConfig's default)."""
START_CLEARANCE: float = ROBOT_RADIUS + SimConfig.model_fields["start_clearance"].default
"""How far from every wall a random episode start must be with SimConfig's defaults, m."""
MAX_GRID_CELLS = 4_000_000
"""The reachability grid grows its cells beyond robot_radius / 4 to stay under this."""
MAX_CUT_OFF = 0.01
"""Largest share of a start region's free cells allowed to be cut off from the goal."""


def validate_world(world: World, *, robot_radius: float = ROBOT_RADIUS,
                   start_clearance: float = START_CLEARANCE) -> list[Problem]:
    """Every geometric problem of ``world`` (empty when it is usable); ``start_clearance``:
    how far from every wall an episode's random start must be (SimConfig's
    ``robot_radius + start_clearance``)."""
    problems = [*bounds_problems(world), *wall_length_problems(world)]
    problems += goal_problems(world) + wall_pair_problems(world)
    problems += start_problems(world, robot_radius, max(start_clearance, robot_radius))
    if not problems:  # reachability only means something for sound geometry
        reach = reachability(world, robot_radius=robot_radius)
        problems += _reach_problems(reach, robot_radius)
    return problems


# --- reachability --------------------------------------------------------------------------


@dataclass(frozen=True)
class Reachability:
    """Result of the flood fill from the goal over the cells the robot centre may occupy."""

    cell_size: float
    """Grid cell edge, m."""
    reached: np.ndarray
    """(ny, nx) bool: free cells connected to the goal (row = y)."""
    region_free_cells: tuple[int, ...]
    """Per start region: free cells inside it."""
    region_reached_cells: tuple[int, ...]
    """Per start region: of those, the ones connected to the goal."""
    test_start_reached: tuple[bool, ...]
    """Per test start: whether a connected cell is within one cell of it."""
    goal_free_cells: int
    """Free cells inside the goal."""

    @property
    def reachable(self) -> bool:
        """The goal can be reached from some start region."""
        return any(self.region_reached_cells)

    @property
    def reached_share(self) -> float:
        """Share of all free start-region cells connected to the goal."""
        total = sum(self.region_free_cells)
        return sum(self.region_reached_cells) / total if total else 0.0


class _Grid:
    def __init__(self, world: World, robot_radius: float) -> None:
        b = world.bounds
        width, height = b.xmax - b.xmin, b.ymax - b.ymin
        self.cell = max(robot_radius / 4.0, math.sqrt(width * height / MAX_GRID_CELLS))
        self.nx = max(1, math.ceil(width / self.cell))
        self.ny = max(1, math.ceil(height / self.cell))
        while self.nx * self.ny > MAX_GRID_CELLS:  # ceil may push it over
            self.cell *= 1.01
            self.nx, self.ny = math.ceil(width / self.cell), math.ceil(height / self.cell)
        self.x0, self.y0 = b.xmin, b.ymin
        self.xs = self.x0 + (np.arange(self.nx) + 0.5) * self.cell
        self.ys = self.y0 + (np.arange(self.ny) + 0.5) * self.cell

    def window(self, lo: tuple[float, float], hi: tuple[float, float]) -> tuple[slice, slice]:
        """Rows and columns whose centres may lie in the box ``lo..hi``."""
        c0 = max(0, math.floor((lo[0] - self.x0) / self.cell - 0.5))
        c1 = min(self.nx, math.ceil((hi[0] - self.x0) / self.cell + 0.5))
        r0 = max(0, math.floor((lo[1] - self.y0) / self.cell - 0.5))
        r1 = min(self.ny, math.ceil((hi[1] - self.y0) / self.cell + 0.5))
        return slice(r0, max(r0, r1)), slice(c0, max(c0, c1))

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        col = min(self.nx - 1, max(0, int((x - self.x0) / self.cell)))
        row = min(self.ny - 1, max(0, int((y - self.y0) / self.cell)))
        return row, col

    def inside(self, polygon: shapely.Polygon) -> np.ndarray:
        """(ny, nx) bool: cells whose centre lies inside ``polygon``."""
        mask = np.zeros((self.ny, self.nx), dtype=bool)
        minx, miny, maxx, maxy = polygon.bounds
        rows, cols = self.window((minx, miny), (maxx, maxy))
        xx, yy = np.meshgrid(self.xs[cols], self.ys[rows])
        shapely.prepare(polygon)
        mask[rows, cols] = shapely.contains_xy(polygon, xx, yy)
        return mask


def _blocked(grid: _Grid, walls: np.ndarray, radius: float) -> np.ndarray:
    """Cells whose centre is within ``radius`` of a wall; long walls go in short pieces."""
    blocked = np.zeros((grid.ny, grid.nx), dtype=bool)
    piece = 64 * grid.cell
    for x0, y0, x1, y1 in walls:
        count = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / piece))
        ts = np.linspace(0.0, 1.0, count + 1)
        for a, b in itertools.pairwise(ts):
            _mark_segment(
                grid,
                blocked,
                (x0 + a * (x1 - x0), y0 + a * (y1 - y0)),
                (x0 + b * (x1 - x0), y0 + b * (y1 - y0)),
                radius,
            )
    return blocked


def _mark_segment(
    grid: _Grid, blocked: np.ndarray, p: tuple[float, float], q: tuple[float, float], radius: float
) -> None:
    rows, cols = grid.window(
        (min(p[0], q[0]) - radius, min(p[1], q[1]) - radius),
        (max(p[0], q[0]) + radius, max(p[1], q[1]) + radius),
    )
    px = grid.xs[cols][None, :] - p[0]
    py = grid.ys[rows][:, None] - p[1]
    dx, dy = q[0] - p[0], q[1] - p[1]
    length2 = dx * dx + dy * dy
    t = np.clip((px * dx + py * dy) / length2, 0.0, 1.0) if length2 > 0 else 0.0
    blocked[rows, cols] |= (px - t * dx) ** 2 + (py - t * dy) ** 2 <= radius * radius


@numba.njit(cache=True)
def _flood_fill(free: np.ndarray, seeds: np.ndarray) -> np.ndarray:  # pragma: no cover - numba
    """4-connected breadth-first fill of ``free`` cells from ``seeds``."""
    ny, nx = free.shape
    reached = np.zeros((ny, nx), dtype=np.bool_)
    queue = np.empty(ny * nx, dtype=np.int64)
    tail = 0
    for r in range(ny):
        for c in range(nx):
            if seeds[r, c] and free[r, c]:
                reached[r, c] = True
                queue[tail] = r * nx + c
                tail += 1
    step_r = np.array([1, -1, 0, 0])
    step_c = np.array([0, 0, 1, -1])
    head = 0
    while head < tail:
        r = queue[head] // nx
        c = queue[head] % nx
        head += 1
        for k in range(4):
            rr, cc = r + step_r[k], c + step_c[k]
            if 0 <= rr < ny and 0 <= cc < nx and free[rr, cc] and not reached[rr, cc]:
                reached[rr, cc] = True
                queue[tail] = rr * nx + cc
                tail += 1
    return reached


def reachability(world: World, *, robot_radius: float = ROBOT_RADIUS) -> Reachability:
    """Flood-fill from the goal over cells whose centre is > ``robot_radius`` from every wall.

    The cell edge is ``robot_radius / 4`` unless the bounds would need more than
    :data:`MAX_GRID_CELLS` cells; connectivity is 4-neighbour (conservative).
    """
    grid = _Grid(world, robot_radius)
    walls = np.array([[*w.start, *w.end] for w in world.walls], dtype=np.float64)
    free = ~_blocked(grid, walls, robot_radius)
    goal = shapely.Polygon(world.goal)
    seeds = grid.inside(goal)
    if not seeds.any():  # goal smaller than a cell
        point = goal.representative_point()
        seeds[grid.cell_of(point.x, point.y)] = True
    reached = _flood_fill(free, seeds)
    free_counts, reached_counts = [], []
    rooms: list[shapely.Geometry] | None = None
    for j, vertices in enumerate(world.start_regions):
        region = grid.inside(shapely.Polygon(vertices)) & free
        if not region.any():  # thinner than a cell: the cells around a point it has room at
            rooms = rooms or start_room(world, robot_radius)
            if not rooms[j].is_empty:
                point = rooms[j].representative_point()
                row, col = grid.cell_of(point.x, point.y)
                near = (slice(max(0, row - 1), row + 2), slice(max(0, col - 1), col + 2))
                region[near] = free[near]
        free_counts.append(int(region.sum()))
        reached_counts.append(int((region & reached).sum()))
    tests = []
    for pose in world.test_starts:
        row, col = grid.cell_of(pose.x, pose.y)
        tests.append(bool(reached[max(0, row - 1) : row + 2, max(0, col - 1) : col + 2].any()))
    return Reachability(
        cell_size=grid.cell,
        reached=reached,
        region_free_cells=tuple(free_counts),
        region_reached_cells=tuple(reached_counts),
        test_start_reached=tuple(tests),
        goal_free_cells=int((seeds & free).sum()),
    )


def _reach_problems(reach: Reachability, robot_radius: float) -> list[Problem]:
    if reach.goal_free_cells == 0:
        return [
            Problem(
                "goal",
                "room for the robot disc inside the goal",
                f"no point of it {robot_radius:g} m from every wall",
            )
        ]
    problems = []
    for j, (free, got) in enumerate(
        zip(reach.region_free_cells, reach.region_reached_cells, strict=True)
    ):
        where = f"start_regions[{j}]"
        if got == 0:
            problems.append(
                Problem(
                    where,
                    "a region from which the robot can reach the goal",
                    "the goal unreachable from it",
                )
            )
        elif free and (free - got) / free > MAX_CUT_OFF:
            share = 100.0 * (free - got) / free
            problems.append(
                Problem(
                    where,
                    "every part the robot fits in connected to the goal",
                    f"{share:.0f}% of it cut off",
                )
            )
    for i, ok in enumerate(reach.test_start_reached):
        if not ok:
            problems.append(
                Problem(
                    f"test_starts[{i}]",
                    "a start from which the goal can be reached",
                    "the goal unreachable from it",
                )
            )
    return capped(problems)
