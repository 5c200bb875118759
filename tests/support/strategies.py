"""Hypothesis strategies (and small fixed worlds) shared by the simulator tests.

Random worlds are built as :class:`~sim.arrays.WorldArrays` directly. Degenerate inputs are
avoided by construction: coordinates are generic floats drawn from a seeded numpy Generator
(never exactly collinear with a pose, never exactly on a corner), walls never cross (checked
with shapely), and poses keep a clearance from every wall.
"""

from __future__ import annotations

import json
import math

import numpy as np
import shapely
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box
from shapely.ops import unary_union

from sim.arrays import WorldArrays
from sim.world import World

CLEARANCE = 0.26
"""Poses keep this far from every wall (the robot radius plus a little)."""


def arrays_from_walls(walls: np.ndarray, bounds: tuple[float, float, float, float],
                      start: list[tuple[float, float]] | None = None) -> WorldArrays:
    """WorldArrays with distinct, non-trivial landmark ids (3 i + 7) and a small goal."""
    walls = np.ascontiguousarray(walls, dtype=np.float64).reshape(-1, 4)
    xmin, ymin, xmax, ymax = bounds
    if start is None:
        start = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
    start_vertices = np.asarray(start, dtype=np.float64)
    cx, cy = xmin + 0.13 * (xmax - xmin), ymin + 0.17 * (ymax - ymin)
    goal = np.array([[cx, cy], [cx + 0.3, cy], [cx + 0.3, cy + 0.3], [cx, cy + 0.3]])
    return WorldArrays(
        walls=walls,
        landmarks=3 * np.arange(len(walls), dtype=np.int64) + 7,
        goal=goal,
        start_vertices=start_vertices,
        start_offsets=np.array([0, len(start_vertices)], dtype=np.int64),
        start_cdf=np.array([1.0]),
        bounds=np.array(bounds, dtype=np.float64),
        test_starts=np.zeros((0, 3)),
    )


def _allowed(candidate: LineString, lines: list[LineString], joint: Point | None) -> bool:
    """No crossing, no touching: except at ``joint`` (a T-junction or shared corner)."""
    if candidate.length < 0.2:
        return False
    for line in lines:
        if not candidate.intersects(line):
            continue
        if joint is None or candidate.intersection(line).distance(joint) > 1e-9:
            return False
        if candidate.intersection(line).geom_type != "Point":
            return False  # collinear overlap
    return True


def _new_segment(rng: np.random.Generator, walls: list[np.ndarray], size: tuple[float, float]
                 ) -> tuple[np.ndarray, Point | None]:
    """A segment: axis-aligned, oblique, or attached to an existing wall (T or corner)."""
    w, h = size
    kind = rng.integers(0, 4)
    length = rng.uniform(0.3, 0.6 * max(w, h))
    angle = rng.uniform(0, 2 * math.pi)
    if kind == 0:
        angle = rng.integers(0, 4) * math.pi / 2
    joint = None
    if kind >= 2 and walls:
        base = walls[rng.integers(0, len(walls))]
        if kind == 2:  # T-junction: start on the interior of an existing wall
            u = rng.uniform(0.1, 0.9)
            start = base[:2] + u * (base[2:] - base[:2])
        else:  # shared corner: start at an existing endpoint
            start = base[:2] if rng.random() < 0.5 else base[2:]
        joint = Point(*start)
    else:
        start = np.array([rng.uniform(0, w), rng.uniform(0, h)])
    end = start + length * np.array([math.cos(angle), math.sin(angle)])
    end = np.clip(end, [0.0, 0.0], [w, h])
    return np.concatenate([start, end]), joint


@st.composite
def segment_worlds(draw: st.DrawFn) -> WorldArrays:
    """Random non-crossing walls in a box (with or without the box's own walls), including
    axis-aligned and oblique walls, T-junctions and shared corners."""
    seed = draw(st.integers(0, 2**63 - 1))
    num_walls = draw(st.integers(1, 18))
    with_box = draw(st.booleans())
    rng = np.random.default_rng(seed)
    w, h = rng.uniform(3.0, 12.0), rng.uniform(3.0, 12.0)
    walls: list[np.ndarray] = []
    if with_box:
        walls += [np.array(s) for s in ([0, 0, w, 0], [w, 0, w, h], [w, h, 0, h], [0, h, 0, 0])]
    lines = [LineString([s[:2], s[2:]]) for s in walls]
    for _ in range(50 * num_walls):
        if len(walls) >= num_walls + 4 * with_box:
            break
        segment, joint = _new_segment(rng, walls, (w, h))
        candidate = LineString([segment[:2], segment[2:]])
        if _allowed(candidate, lines, joint):
            walls.append(segment)
            lines.append(candidate)
    return arrays_from_walls(np.array(walls), (0.0, 0.0, w, h))


@st.composite
def office_worlds(draw: st.DrawFn) -> WorldArrays:
    """Office-like worlds: the boundary of a union of 2-5 corridor rectangles (shared
    corners, collinear walls, sometimes a loop around an inner block)."""
    seed = draw(st.integers(0, 2**63 - 1))
    num_corridors = draw(st.integers(2, 5))
    rng = np.random.default_rng(seed)
    rects = []
    x, y = rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5)
    for k in range(num_corridors):
        width, length = rng.uniform(1.6, 2.4), rng.uniform(3.0, 8.0)
        if k % 2 == 0:
            rect = box(x, y, x + length, y + width)
            x, y = x + rng.uniform(0.3, 0.8) * length, y
        else:
            rect = box(x, y, x + width, y + length)
            y = y + rng.uniform(0.3, 0.8) * length
            x = x - rng.uniform(0.0, 0.5) * width
        rects.append(rect)
    free = unary_union(rects).simplify(0.0)
    walls = []
    for ring in [free.exterior, *free.interiors]:
        coords = np.asarray(ring.coords)
        walls += [np.concatenate([coords[i], coords[i + 1]]) for i in range(len(coords) - 1)]
    xmin, ymin, xmax, ymax = free.bounds
    first = rects[0].buffer(-0.3)
    start = [tuple(c) for c in np.asarray(first.exterior.coords)[:-1]]
    return arrays_from_walls(np.array(walls), (xmin, ymin, xmax, ymax), start)


def random_poses(arrays: WorldArrays, rng: np.random.Generator, count: int,
                 clearance: float = CLEARANCE) -> np.ndarray:
    """``count`` generic poses in the bounds, each at least ``clearance`` from every wall."""
    lines = shapely.linestrings(arrays.walls.reshape(-1, 2, 2))
    xmin, ymin, xmax, ymax = arrays.bounds
    poses: list[tuple[float, float, float]] = []
    while len(poses) < count:
        x, y = rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)
        if shapely.distance(Point(x, y), lines).min() >= clearance:
            poses.append((x, y, rng.uniform(0, 2 * math.pi)))
    return np.array(poses)


def small_office_world(name: str = "test-office") -> World:
    """A fixed two-corridor world (an L with a dead end holding the goal) as a pydantic World."""
    outline = [(0, 0), (8, 0), (8, 6), (6, 6), (6, 2), (0, 2)]
    walls = [
        {"start": list(outline[i]), "end": list(outline[(i + 1) % len(outline)]), "landmark": i}
        for i in range(len(outline))
    ]
    data = {
        "schema_version": 1,
        "name": name,
        "description": "Two corridors 2 m wide; the goal at the end of the second.",
        "bounds": {"xmin": 0, "ymin": 0, "xmax": 8, "ymax": 6},
        "landmarks": True,
        "walls": walls,
        "goal": [[6, 5], [8, 5], [8, 6], [6, 6]],
        "start_regions": [[[0, 0], [6, 0], [6, 2], [0, 2]]],
        "test_starts": [{"x": 1.0, "y": 1.0, "theta": 0.0}],
    }
    return World.model_validate_json(json.dumps(data))
