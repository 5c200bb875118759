"""The shipped worlds, built from corridor pieces: ``python -m sim.worldgen`` rewrites them.

A plan is a set of hole-free pieces of free floor (corridors are centre lines thickened to a
width, rooms and doors are rectangles). Their union is the floor; each straight edge of its
outline (exterior and holes) becomes walls: collinear consecutive vertices are merged, then an
edge longer than ``max_wall_length`` is cut into equal walls ([choice] 3 m in ``office``, so a
landmark scan tells apart places along a long corridor and the office has 28 distinct
landmarks). Every wall gets its own landmark id; the transfer worlds number theirs from 1000,
2000, 3000 so that none is a landmark an ``office`` policy has seen.

Random starts are drawn from the floor shrunk by :data:`START_INSET` minus the goal's dead end
(the start regions). The fixed test starts are :data:`NUM_TEST_STARTS` poses drawn from
``numpy.random.default_rng(TEST_START_SEED)`` inside the start regions, at least
:data:`TEST_START_CLEARANCE` from every wall, headings uniform in [-pi, pi).
All coordinates are rounded to 1e-6 m; the output is byte-for-byte deterministic.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Polygon, box
from shapely.ops import split

from sim.world import Bounds, Pose, Wall, World

WORLDS_DIR = Path(__file__).resolve().parent.parent / "worlds"
START_INSET = 0.35
"""[choice] Start regions keep this far from every wall, m (robot radius 0.25 m + 0.1 m)."""
TEST_START_SEED = 2024
"""Seed of the numpy Generator that draws the fixed test starts."""
NUM_TEST_STARTS = 32
TEST_START_CLEARANCE = 0.5
"""Test starts are at least this far from every wall, m."""
MIN_START_PIECE_AREA = 0.05
"""Start-region pieces smaller than this (m²) are dropped."""
_DIGITS = 6


@dataclass(frozen=True)
class Plan:
    """What a world is made of, before it becomes walls."""

    name: str
    description: str
    pieces: Sequence[Polygon]
    """Hole-free pieces of floor; the floor is their union."""
    goal: Polygon
    no_starts: Polygon
    """Where random and test starts are not drawn (the goal and the end of its arm)."""
    landmark_base: int | None = 0
    """First landmark id; None = the world has no landmarks."""
    max_wall_length: float = 3.0


def corridor(points: Iterable[tuple[float, float]], width: float) -> Polygon:
    """A corridor of ``width`` m along the centre line ``points`` (flat ends, mitred bends)."""
    line = LineString(list(points))
    shape = line.buffer(width / 2, cap_style="flat", join_style="mitre", mitre_limit=10.0)
    assert isinstance(shape, Polygon)
    return shape


def _round(value: float) -> float:
    return round(float(value), _DIGITS) + 0.0  # + 0.0 turns -0.0 into 0.0


def _point(xy: Sequence[float]) -> tuple[float, float]:
    return (_round(xy[0]), _round(xy[1]))


def _ring_vertices(coords: Sequence[Sequence[float]]) -> list[tuple[float, float]]:
    """A closed ring's vertices without the repeat, collinear ones merged, lowest first."""
    points = [(float(x), float(y)) for x, y in coords[:-1]]
    changed = True
    while changed and len(points) > 3:
        changed = False
        for i in range(len(points)):
            (ax, ay), (bx, by), (cx, cy) = points[i - 1], points[i], points[(i + 1) % len(points)]
            cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            if abs(cross) <= 1e-7 * math.hypot(cx - ax, cy - ay):
                del points[i]
                changed = True
                break
    first = min(range(len(points)), key=lambda i: (points[i][1], points[i][0]))
    return points[first:] + points[:first]


def _floor(plan: Plan) -> Polygon:
    floor = shapely.set_precision(shapely.union_all(list(plan.pieces)), 1e-6)
    if not isinstance(floor, Polygon):
        raise ValueError(f"{plan.name}: the floor pieces do not form one connected polygon")
    return shapely.geometry.polygon.orient(floor, sign=1.0)


def _walls(floor: Polygon, plan: Plan) -> list[Wall]:
    walls: list[Wall] = []
    for ring in [floor.exterior, *floor.interiors]:
        vertices = _ring_vertices(ring.coords)
        for i, a in enumerate(vertices):
            b = vertices[(i + 1) % len(vertices)]
            parts = max(1, math.ceil(math.dist(a, b) / plan.max_wall_length - 1e-9))
            for k in range(parts):
                start = (a[0] + (b[0] - a[0]) * k / parts, a[1] + (b[1] - a[1]) * k / parts)
                end = (
                    a[0] + (b[0] - a[0]) * (k + 1) / parts,
                    a[1] + (b[1] - a[1]) * (k + 1) / parts,
                )
                landmark = None if plan.landmark_base is None else plan.landmark_base + len(walls)
                walls.append(Wall(start=_point(start), end=_point(end), landmark=landmark))
    return walls


def _without_holes(shape: shapely.Geometry) -> list[Polygon]:
    """Cut polygons with holes by vertical lines through a hole until none has holes."""
    todo = [g for g in getattr(shape, "geoms", [shape]) if isinstance(g, Polygon)]
    done: list[Polygon] = []
    while todo:
        polygon = todo.pop()
        if not polygon.interiors:
            done.append(polygon)
            continue
        x = Polygon(polygon.interiors[0]).centroid.x
        _, miny, _, maxy = polygon.bounds
        cut = split(polygon, LineString([(x, miny - 1.0), (x, maxy + 1.0)]))
        todo.extend(g for g in cut.geoms if isinstance(g, Polygon))
    return done


def _start_regions(floor: Polygon, plan: Plan) -> list[Polygon]:
    inner = floor.buffer(-START_INSET, join_style="mitre").difference(plan.no_starts)
    pieces = [p for p in _without_holes(inner) if p.area >= MIN_START_PIECE_AREA]
    pieces = [shapely.geometry.polygon.orient(p.simplify(1e-7), sign=1.0) for p in pieces]
    return sorted(pieces, key=lambda p: (round(p.bounds[1], 3), round(p.bounds[0], 3)))


def _polygon_vertices(polygon: Polygon) -> list[tuple[float, float]]:
    return [_point(xy) for xy in _ring_vertices(polygon.exterior.coords)]


def _test_starts(regions: list[Polygon], walls: list[Wall]) -> list[Pose]:
    rng = np.random.default_rng(TEST_START_SEED)
    lines = shapely.linestrings([[w.start, w.end] for w in walls])
    outline = shapely.union_all(lines)
    areas = np.cumsum([r.area for r in regions])
    poses: list[Pose] = []
    while len(poses) < NUM_TEST_STARTS:
        region = regions[int(np.searchsorted(areas, rng.random() * areas[-1], side="right"))]
        minx, miny, maxx, maxy = region.bounds
        x, y = minx + rng.random() * (maxx - minx), miny + rng.random() * (maxy - miny)
        theta = -math.pi + rng.random() * 2 * math.pi
        point = shapely.Point(x, y)
        if region.contains(point) and point.distance(outline) >= TEST_START_CLEARANCE:
            poses.append(Pose(x=_round(x), y=_round(y), theta=_round(theta)))
    return poses


def build_world(plan: Plan) -> World:
    """The world a plan describes (walls from the floor outline, starts, test starts)."""
    floor = _floor(plan)
    walls = _walls(floor, plan)
    xs = [c[0] for w in walls for c in (w.start, w.end)]
    ys = [c[1] for w in walls for c in (w.start, w.end)]
    regions = _start_regions(floor, plan)
    return World(
        schema_version=1,
        name=plan.name,
        description=plan.description,
        bounds=Bounds(xmin=min(xs), ymin=min(ys), xmax=max(xs), ymax=max(ys)),
        landmarks=plan.landmark_base is not None,
        walls=walls,
        goal=_polygon_vertices(shapely.geometry.polygon.orient(plan.goal, sign=1.0)),
        start_regions=[_polygon_vertices(r) for r in regions],
        test_starts=_test_starts(regions, walls),
    )


# --- the plans -----------------------------------------------------------------------------

_OFFICE_TEXT = (
    "Training world of the paper's Figure 1 and Section 4: a simplified office, 2 m corridors. "
    "Every wall is a distinct landmark. A horizontal corridor (x 0..14, y 4..6) is "
    "crossed by a vertical one (x 6..8, y 0..10); its left end turns up, its right end turns "
    "down. The goal is the dead end above the crossing (x 6..8, y 8.6..10), so reaching it "
    "needs a decision at the crossing. Random starts anywhere in the corridors except the goal "
    "arm above y = 8."
)


def office_plan(
    *,
    scale: float = 1.0,
    name: str = "office",
    description: str = _OFFICE_TEXT,
    landmark_base: int | None = 0,
) -> Plan:
    """The training office (optionally scaled about the origin)."""
    pieces = [
        corridor([(1, 10), (1, 5), (13, 5), (13, 0)], 2.0),  # left arm, main corridor, right arm
        corridor([(7, 0), (7, 10)], 2.0),  # the vertical corridor through the crossing
    ]
    goal, no_starts = box(6, 8.6, 8, 10), box(5, 8, 9, 11)

    def scaled(shape: Polygon) -> Polygon:
        result = affinity.scale(shape, scale, scale, origin=(0, 0))
        assert isinstance(result, Polygon)
        return result

    return Plan(
        name=name,
        description=description,
        pieces=[scaled(p) for p in pieces],
        goal=scaled(goal),
        no_starts=scaled(no_starts),
        landmark_base=landmark_base,
        max_wall_length=3.0 * scale,
    )


def office_angled_plan() -> Plan:
    """The office's topology with corridors meeting at 60 and 120 degrees."""
    up_left = (math.cos(math.radians(120)), math.sin(math.radians(120)))
    tilted = (math.sin(math.radians(30)), math.cos(math.radians(30)))  # 30 deg off vertical
    left, right, centre = (4.0, 5.0), (16.0, 5.0), (10.0, 5.0)
    arm = 5.0 / tilted[1]  # reach y = 0 and y = 10
    left_top = (left[0] + arm * up_left[0], left[1] + arm * up_left[1])
    right_bottom = (right[0] - arm * tilted[0], right[1] - arm * tilted[1])
    bottom = (centre[0] - arm * tilted[0], centre[1] - arm * tilted[1])
    top = (centre[0] + arm * tilted[0], centre[1] + arm * tilted[1])
    goal_start = (top[0] - 1.4 * tilted[0], top[1] - 1.4 * tilted[1])
    no_starts_start = (top[0] - 2.0 * tilted[0], top[1] - 2.0 * tilted[1])
    return Plan(
        name="office-angled",
        description="Transfer target: the office's topology with corridors meeting at "
        "non-right angles. A crossing, three dead-end arms, the goal in the dead end above the "
        "crossing; the crossing corridor is tilted 30 degrees from vertical, the left arm leaves "
        "the main corridor at 120 degrees, the right arm at 60 degrees. Corridors 2 m wide; "
        "landmark ids from 2000, none shared with office.",
        pieces=[corridor([left_top, left, right, right_bottom], 2.0), corridor([bottom, top], 2.0)],
        goal=corridor([goal_start, top], 2.0),
        no_starts=corridor([no_starts_start, top], 4.0).buffer(0.5, join_style="mitre"),
        landmark_base=2000,
    )


def floor_plan() -> Plan:
    """A larger office floor with a loop, rooms, a narrowing corridor and a sharp curve."""
    ring = box(2, 6, 20, 18).difference(box(4, 8, 18, 16))
    quarters = [box(2, 6, 20, 8), box(2, 16, 20, 18), box(2, 8, 4, 16), box(18, 8, 20, 16)]
    assert ring.equals(shapely.union_all(quarters))
    narrowing = Polygon(
        [(19, 8), (23, 8), (26, 8.4), (28.5, 8.4), (28.5, 9.6), (26, 9.6), (23, 10), (19, 10)]
    )
    turn = (26.0, 15.0)
    back = (math.cos(math.radians(135)), math.sin(math.radians(135)))  # a 135 degree left turn
    curve_end = (turn[0] + 4.0 * back[0], turn[1] + 4.0 * back[1])
    return Plan(
        name="floor",
        description="Transfer target: a larger office floor (about 27 x 18 m) unknown to an "
        "office policy. A ring corridor around a block (a loop), a room inside the block and "
        "one below the ring, each behind a 1.2 m door; a corridor narrowing from 2.0 m to "
        "1.2 m; a corridor with a sharp 135 degree bend; and a dead end below the ring holding "
        "the goal (x 14..16, y 1..2.4). The hard cases of Section 5.3. Landmark ids from 3000.",
        pieces=[
            *quarters,
            box(6, 8.3, 11, 13),
            box(8, 7.9, 9.2, 8.4),  # room in the block and its door
            box(4, 0.5, 10, 5.7),
            box(6, 5.6, 7.2, 6.1),  # room below the ring and its door
            box(14, 1, 16, 6.5),  # the dead end with the goal
            narrowing,
            corridor([(19.5, 15), turn, curve_end], 2.0),
        ],
        goal=box(14, 1, 16, 2.4),
        no_starts=box(13, 0, 17, 3),
        landmark_base=3000,
    )


def door(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    """A door: a box through the 0.2 m of wall between a corridor and a room (overlapping both
    by 0.1 m so that the floor is one polygon)."""
    return box(x0, y0, x1, y1)


OFFICE_LIKE = ("loop", "wing", "annex")
"""The office-like transfer targets: plain buildings of the kind the paper transfers to
(2 m corridors, L-corners, T-junctions, crossings, 2 m dead ends, rooms behind doors of at
least 1.5 m). None reuses office's layout; none has floor's hard cases."""


def loop_plan() -> Plan:
    """A ring corridor with a T-junction to the goal, a crossing arm and two rooms."""
    ring = [box(0, 0, 16, 2), box(0, 8, 16, 10), box(0, 2, 2, 8), box(14, 2, 16, 8)]
    return Plan(
        name="loop",
        description="Office-like transfer target: a ring corridor (16 x 10 m, 2 m wide, four "
        "L-corners) around a block; from its top a T-junction leads up a 2 m corridor to the "
        "goal in its dead end (x 7..9, y 13.6..15); from its right side an arm leads to a "
        "crossing with a corridor whose both ends are 2 m dead ends; a room below the ring "
        "(1.6 m door) and one inside the block (1.8 m door). Landmark ids from 4000.",
        pieces=[
            *ring,
            box(7, 10, 9, 15),  # T-junction up to the goal's dead end
            box(16, 4, 24, 6),  # arm to the right
            box(20, -1, 22, 11),  # crossing corridor, dead ends at both ends
            box(3, -6, 11, -0.2), door(5, -0.3, 6.6, 0.1),  # room below the ring
            box(4, 2.2, 9, 7.8), door(6, 7.7, 7.8, 8.1),  # room inside the block
        ],
        goal=box(7, 13.6, 9, 15),
        no_starts=box(6, 12.5, 10, 16),
        landmark_base=4000,
    )


def wing_plan() -> Plan:
    """A main corridor with two T-junctions, a crossing, an L-corner and rooms."""
    return Plan(
        name="wing",
        description="Office-like transfer target: a 20 m main corridor (y 4..6) with a "
        "T-junction up to a dead end (x 3..5), a crossing with a corridor (x 9..11) that turns "
        "right at an L-corner into an upper corridor ending in a dead end, and a T-junction "
        "down to the goal in a 2 m dead end (x 15..17, y 0..1.4); a room at the main "
        "corridor's left end (1.6 m door) and one beside it (1.6 m door). Landmark ids from "
        "5000.",
        pieces=[
            box(0, 4, 20, 6),  # main corridor
            box(3, 6, 5, 12),  # T-junction up, dead end
            corridor([(10, 0), (10, 11), (18, 11)], 2.0),  # crossing, L-corner, dead end
            box(15, 0, 17, 4),  # T-junction down to the goal
            box(-6, 1, -0.2, 9), door(-0.3, 4.2, 0.1, 5.8),  # room at the left end
            box(12, 6.2, 18, 9.8), door(13, 5.9, 14.6, 6.3),  # room beside the corridor
        ],
        goal=box(15, 0, 17, 1.4),
        no_starts=box(14, -1, 18, 2.5),
        landmark_base=5000,
    )


def annex_plan() -> Plan:
    """An L-shaped building with a crossing, a T-junction, dead ends and two rooms."""
    return Plan(
        name="annex",
        description="Office-like transfer target: an L-shaped corridor (x 1..3 up to y 15, "
        "then right to x 16) crossed at y 7..9 by a corridor from a 2 m dead end on the left to "
        "a T-junction at x 9..11, whose stem runs up into the L's top corridor; the top "
        "corridor's right end is the goal's dead end (x 14.6..16, y 13..15); two rooms behind "
        "1.5 m and 1.7 m doors. Landmark ids from 6000.",
        pieces=[
            corridor([(2, 0), (2, 14), (16, 14)], 2.0),  # the L
            box(-4, 7, 11, 9),  # crossing the L's leg, left end a dead end
            box(9, 1, 11, 13),  # T-junction stem: from a dead end below up to the top corridor
            box(4, 9.2, 8, 12.8), door(5, 8.9, 6.5, 9.3),  # room between the corridors
            box(11.2, 2, 17, 8), door(10.9, 4, 11.3, 5.7),  # room right of the stem
        ],
        goal=box(14.6, 13, 16, 15),
        no_starts=box(13.5, 12, 17, 16),
        landmark_base=6000,
    )


def plans() -> list[Plan]:
    """Every shipped world's plan."""
    scaled_text = (
        "Transfer target: the office plan scaled by 1.5 (corridors 3 m wide, 21 x 15 m). Goal "
        "in the dead end above the crossing (x 9..12, y 12.9..15). Landmark ids from 1000, "
        "none shared with office."
    )
    nolandmarks_text = (
        "Transfer target: the office plan without any landmark information. Every landmark "
        "scan reports none; only the structure seen by RLPR is left."
    )
    return [
        office_plan(),
        office_plan(scale=1.5, name="office-scaled", description=scaled_text, landmark_base=1000),
        office_angled_plan(),
        office_plan(name="office-nolandmarks", description=nolandmarks_text, landmark_base=None),
        floor_plan(),
        loop_plan(),
        wing_plan(),
        annex_plan(),
    ]


def world_json_text(world: World) -> str:
    """The canonical file text of a world: sorted keys, 2-space indent, newline at the end."""
    return json.dumps(world.model_dump(mode="json"), indent=2, sort_keys=True) + "\n"


def generated_files() -> dict[str, str]:
    """File name -> text of every shipped world."""
    return {f"{p.name}.json": world_json_text(build_world(p)) for p in plans()}


def main(out_dir: Path = WORLDS_DIR) -> None:
    """Rewrite the shipped worlds in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, text in generated_files().items():
        (out_dir / name).write_text(text, encoding="utf-8")
        print(f"wrote {out_dir / name}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else WORLDS_DIR)
