"""The geometric checks of :func:`sim.validate.validate_world` (shapely), each a list of
:class:`~sim.world.Problem` capped at :data:`MAX_PER_KIND`:

- no wall shorter than :data:`MIN_WALL_LENGTH`; walls, goal, start regions and test starts
  inside the bounds;
- the goal a valid polygon with an area, no wall through its interior;
- no two walls crossing or overlapping (meeting at end points and T-junctions is fine);
- each start region a valid polygon with room for a random start (:func:`start_room`), outside
  the goal; each test start with room for the robot disc, outside the goal.

Reachability, decided on a grid, is :func:`sim.validate.reachability`.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from sim.world import Point, Problem, World

MIN_ROOM_SHARE = 1e-3
"""Random starts are drawn in a start region's bounding box until one is ``START_CLEARANCE``
from every wall, at most 100,000 times: the room must be at least this share of the box."""
MIN_WALL_LENGTH = 1e-6
"""Shortest allowed wall, m."""
MAX_PER_KIND = 20
"""At most this many problems of one kind are listed; one more line gives the count."""
_TOUCH_TOLERANCE = 1e-6


def capped(problems: list[Problem]) -> list[Problem]:
    if len(problems) <= MAX_PER_KIND:
        return problems
    extra = len(problems) - MAX_PER_KIND
    last = problems[MAX_PER_KIND - 1]
    return [
        *problems[:MAX_PER_KIND],
        Problem(last.location.split("[")[0], "no more of these", f"{extra} more like the above"),
    ]


def _fmt(point: Point | tuple[float, float]) -> str:
    return f"[{point[0]:g}, {point[1]:g}]"


def bounds_problems(world: World) -> list[Problem]:
    b = world.bounds
    expected = f"a point inside the bounds (x {b.xmin:g}..{b.xmax:g}, y {b.ymin:g}..{b.ymax:g})"

    def outside(p: Point | tuple[float, float]) -> bool:
        return not (b.xmin <= p[0] <= b.xmax and b.ymin <= p[1] <= b.ymax)

    named: list[tuple[str, Point | tuple[float, float]]] = []
    for i, wall in enumerate(world.walls):
        named += [(f"walls[{i}].start", wall.start), (f"walls[{i}].end", wall.end)]
    named += [(f"goal[{i}]", p) for i, p in enumerate(world.goal)]
    for j, region in enumerate(world.start_regions):
        named += [(f"start_regions[{j}][{i}]", p) for i, p in enumerate(region)]
    named += [(f"test_starts[{i}]", (p.x, p.y)) for i, p in enumerate(world.test_starts)]
    return capped([Problem(where, expected, _fmt(p)) for where, p in named if outside(p)])


def wall_length_problems(world: World) -> list[Problem]:
    problems = []
    for i, wall in enumerate(world.walls):
        length = math.dist(wall.start, wall.end)
        if length < MIN_WALL_LENGTH:
            problems.append(
                Problem(
                    f"walls[{i}]", f"a wall at least {MIN_WALL_LENGTH:g} m long", f"{length:g} m"
                )
            )
    return capped(problems)


def _polygon_problem(where: str, vertices: list[Point]) -> Problem | None:
    polygon = shapely.Polygon(vertices)
    if not polygon.is_valid:
        reason = shapely.is_valid_reason(polygon)
        return Problem(where, "a valid simple polygon", f"an invalid one ({reason})")
    if polygon.area <= 1e-9:
        return Problem(where, "a polygon with a positive area", f"area {polygon.area:g} m²")
    return None


def goal_problems(world: World) -> list[Problem]:
    problem = _polygon_problem("goal", world.goal)
    if problem is not None:
        return [problem]
    # shrunk by the rounding tolerance, so a wall along the goal's edge counts as touching
    core = shapely.Polygon(world.goal).buffer(-_TOUCH_TOLERANCE, join_style="mitre")
    lines = wall_lines(world)
    candidates = shapely.STRtree(lines).query(core, predicate="intersects")
    problems = [
        Problem(
            f"walls[{i}]",
            "no wall through the goal's interior (touching its edge is fine)",
            "a wall crossing the goal",
        )
        for i in sorted(candidates.tolist())
        if shapely.relate_pattern(lines[i], core, "T********")
    ]
    return capped(problems)


def wall_lines(world: World) -> np.ndarray:
    """The walls as an array of shapely LineStrings."""
    coords = np.array([[w.start, w.end] for w in world.walls], dtype=np.float64)
    return shapely.linestrings(coords)


def _near_end(point: shapely.Point, *lines: shapely.LineString) -> bool:
    ends = [shapely.Point(c) for line in lines for c in line.coords]
    return any(point.distance(end) <= _TOUCH_TOLERANCE for end in ends)


def wall_pair_problems(world: World) -> list[Problem]:
    lines = wall_lines(world)
    pairs = shapely.STRtree(lines).query(lines, predicate="intersects")
    problems = []
    for i, j in zip(pairs[0].tolist(), pairs[1].tolist(), strict=True):
        if i >= j:
            continue
        relation = shapely.relate(lines[i], lines[j])
        if relation[0] == "1":
            problems.append(
                Problem(
                    f"walls[{i}]",
                    "walls that do not overlap",
                    f"it runs along walls[{j}] (merge or shorten them)",
                )
            )
        elif relation[0] == "0":
            crossing = shapely.intersection(lines[i], lines[j])
            points = list(getattr(crossing, "geoms", [crossing]))
            if all(_near_end(p, lines[i], lines[j]) for p in points):
                continue  # an end point lying on the other wall, up to rounding
            where = _fmt(points[0].coords[0])
            problems.append(
                Problem(
                    f"walls[{i}]",
                    "walls that meet only at their ends",
                    f"it crosses walls[{j}] at {where} (split them where they cross)",
                )
            )
    return capped(problems)


def start_room(world: World, clearance: float) -> list[shapely.Geometry]:
    """Per start region (a sound polygon): the part of it ``clearance`` from every wall, where
    a random start can be (empty for a region that is not a sound polygon)."""
    lines = wall_lines(world)
    tree = shapely.STRtree(lines)
    rooms = []
    for j, vertices in enumerate(world.start_regions):
        if _polygon_problem(f"start_regions[{j}]", vertices) is not None:
            rooms.append(shapely.Polygon())
            continue
        region = shapely.Polygon(vertices)
        near = lines[tree.query(region.buffer(clearance))]
        blocked = shapely.union_all(shapely.buffer(near, clearance, quad_segs=8))
        rooms.append(region.difference(blocked))
    return rooms


def _room_problem(j: int, room: shapely.Geometry, vertices: list[Point],
                  clearance: float) -> Problem | None:
    """No room for a random start ``clearance`` from every wall that the sampler finds: less
    than :data:`MIN_ROOM_SHARE` of the region's bounding box."""
    xs = [p[0] for p in vertices]
    ys = [p[1] for p in vertices]
    box = (max(xs) - min(xs)) * (max(ys) - min(ys))
    if room.area >= max(1e-9, MIN_ROOM_SHARE * box):
        return None
    found = "none" if room.area <= 1e-9 else (
        f"{room.area:.2g} m² of it, {100 * room.area / box:.2g}% of its bounding box (at least "
        f"{100 * MIN_ROOM_SHARE:g}% needed)")
    return Problem(f"start_regions[{j}]",
                   f"room for a random start (a point {clearance:g} m from every wall)", found)


def start_problems(world: World, robot_radius: float, clearance: float) -> list[Problem]:
    lines = wall_lines(world)
    tree = shapely.STRtree(lines)
    goal = shapely.Polygon(world.goal)
    problems = []
    rooms = start_room(world, clearance)
    for j, vertices in enumerate(world.start_regions):
        problem = _polygon_problem(f"start_regions[{j}]", vertices)
        if problem is None:
            problem = _room_problem(j, rooms[j], vertices, clearance)
        if problem is None and goal.is_valid and \
                shapely.Polygon(vertices).difference(goal).area <= 1e-9:
            problem = Problem(f"start_regions[{j}]", "a region outside the goal",
                              "it lies inside the goal (every episode would end at its first "
                              "step)")
        if problem is not None:
            problems.append(problem)
    for i, pose in enumerate(world.test_starts):
        point = shapely.Point(pose.x, pose.y)
        nearest = int(tree.nearest(point))
        distance = float(point.distance(lines[nearest]))
        if distance < robot_radius:
            problems.append(
                Problem(
                    f"test_starts[{i}]",
                    f"at least {robot_radius:g} m from every wall",
                    f"{distance:.3g} m from walls[{nearest}]",
                )
            )
        elif goal.is_valid and goal.contains(point):
            problems.append(
                Problem(f"test_starts[{i}]", "a start outside the goal", "a start inside it")
            )
    return capped(problems)
