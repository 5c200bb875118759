"""The shipped worlds: valid, reachable, current with their generator, as the brief describes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from sim.arrays import world_arrays
from sim.geometry_checks import wall_lines
from sim.loading import WORLDS_DIR, list_worlds, load_world
from sim.validate import reachability, validate_world
from sim.world import World
from sim.worldgen import OFFICE_LIKE, START_INSET, TEST_START_CLEARANCE, generated_files

SHIPPED = ["annex", "floor", "loop", "office", "office-angled", "office-nolandmarks",
           "office-scaled", "wing"]
DOCS = Path(__file__).resolve().parents[2] / "docs" / "worlds"


def test_the_shipped_set() -> None:
    assert list_worlds() == SHIPPED


def test_files_are_what_worldgen_writes() -> None:
    files = generated_files()
    assert sorted(files) == sorted(f"{name}.json" for name in SHIPPED)
    for name, text in files.items():
        assert (WORLDS_DIR / name).read_text(encoding="utf-8") == text, (
            f"worlds/{name} is stale: run python -m sim.worldgen"
        )


@pytest.fixture(scope="module", params=SHIPPED)
def world(request: pytest.FixtureRequest) -> World:
    return load_world(request.param)


def test_valid_and_reachable(world: World) -> None:
    assert validate_world(world) == []
    reach = reachability(world)
    assert reach.reachable
    assert reach.reached_share == 1.0
    assert all(reach.test_start_reached)


def test_landmarks(world: World) -> None:
    ids = [w.landmark for w in world.walls]
    if world.landmarks:
        assert len(set(ids)) == len(ids) and all(i is not None and i >= 0 for i in ids)
    else:
        assert world.name == "office-nolandmarks" and all(i is None for i in ids)


def test_test_starts(world: World) -> None:
    assert len(world.test_starts) >= 24
    lines = wall_lines(world)
    regions = [shapely.Polygon(r) for r in world.start_regions]
    goal = shapely.Polygon(world.goal)
    for pose in world.test_starts:
        point = shapely.Point(pose.x, pose.y)
        assert min(shapely.distance(point, lines)) >= TEST_START_CLEARANCE - 1e-6
        assert any(r.covers(point) for r in regions)
        assert not goal.intersects(point)
        assert -math.pi <= pose.theta <= math.pi


def test_kernel_arrays(world: World) -> None:
    arrays = world_arrays(world)
    assert arrays.walls.shape == (len(world.walls), 4)
    assert arrays.start_offsets[-1] == len(arrays.start_vertices)
    assert np.all(np.diff(arrays.start_cdf) >= 0) and arrays.start_cdf[-1] == 1.0


def test_pictures_exist(world: World) -> None:
    picture = DOCS / f"{world.name}.png"
    assert picture.read_bytes().startswith(b"\x89PNG")


def test_office_is_the_paper_plan() -> None:
    office = load_world("office")
    assert 20 <= len(office.walls) <= 40
    b = office.bounds
    assert (b.xmin, b.ymin, b.xmax, b.ymax) == (0.0, 0.0, 14.0, 10.0)
    goal = shapely.Polygon(office.goal)
    assert goal.equals(shapely.box(6.0, 8.6, 8.0, 10.0))
    walls = shapely.union_all(wall_lines(office))
    # corridors 2 m wide: a cut across the main corridor meets walls at y = 4 and y = 6 only
    for x in (3.0, 4.0, 10.0):
        cut = shapely.intersection(walls, shapely.LineString([(x, 3.0), (x, 7.0)]))
        assert sorted(p.y for p in cut.geoms) == [4.0, 6.0]
    # ... and across the vertical corridor at x = 6 and x = 8, above and below the crossing
    for y in (2.0, 7.0, 9.0):
        cut = shapely.intersection(walls, shapely.LineString([(5.0, y), (9.0, y)]))
        assert sorted(p.x for p in cut.geoms) == [6.0, 8.0]
    # the goal is a dead end: walls on three sides, open only towards the crossing
    for side in ([(6.0, 8.6), (6.0, 10.0)], [(8.0, 8.6), (8.0, 10.0)], [(6.0, 10.0), (8.0, 10.0)]):
        assert walls.covers(shapely.LineString(side))
    assert not walls.intersects(shapely.LineString([(6.1, 8.6), (7.9, 8.6)]))
    starts = shapely.union_all([shapely.Polygon(r) for r in office.start_regions])
    assert starts.intersection(shapely.box(6.0, 8.0, 8.0, 10.0)).area == 0.0


def test_transfer_worlds_share_no_landmark_with_office() -> None:
    office_ids = {w.landmark for w in load_world("office").walls}
    for name in ("office-scaled", "office-angled", "floor", *OFFICE_LIKE):
        assert office_ids.isdisjoint({w.landmark for w in load_world(name).walls}), name


def test_scaled_is_the_office_times_one_and_a_half() -> None:
    office, scaled = load_world("office"), load_world("office-scaled")
    assert len(office.walls) == len(scaled.walls)
    for a, b in zip(office.walls, scaled.walls, strict=True):
        assert np.allclose(np.array([a.start, a.end]) * 1.5, [b.start, b.end], atol=1e-5)


def test_angled_has_non_right_angles() -> None:
    angled = load_world("office-angled")
    directions = {
        round(math.degrees(math.atan2(w.end[1] - w.start[1], w.end[0] - w.start[0])) % 180)
        for w in angled.walls
    }
    assert {60, 120} <= directions


def test_floor_has_a_loop_rooms_and_hard_cases() -> None:
    floor = load_world("floor")
    b = floor.bounds
    assert 25 <= b.xmax - b.xmin <= 32 and 15 <= b.ymax - b.ymin <= 22
    free = shapely.Polygon(floor.start_regions[0]).union(shapely.Polygon(floor.start_regions[1]))
    assert len(shapely.Polygon(floor.start_regions[0]).interiors) == 0
    assert isinstance(free.buffer(0.01), shapely.Polygon) and free.buffer(0.01).interiors  # a loop
    walls = shapely.union_all(wall_lines(floor))
    # the narrowing corridor: 2.0 m wide at x = 21, 1.2 m at x = 27
    for x, width in ((21.0, 2.0), (27.0, 1.2)):
        cut = shapely.LineString([(x, 7.0), (x, 11.0)])
        ys = sorted(p.y for p in shapely.intersection(cut, walls).geoms)
        assert math.isclose(ys[1] - ys[0], width, abs_tol=1e-6)
    # rooms behind doors of at least 1.2 m
    for x, y in ((8.0, 8.15), (6.0, 5.85)):  # left edge and mid-depth of each door
        inside = shapely.LineString([(x + 1e-3, y), (x + 1.2 - 1e-3, y)])
        across = shapely.LineString([(x - 1e-3, y), (x + 1.2 + 1e-3, y)])
        assert inside.distance(walls) > 0.0 and across.distance(walls) == 0.0


@pytest.mark.parametrize("name", OFFICE_LIKE)
def test_office_like_targets_are_plain_buildings(name: str) -> None:
    """Unknown to office, every passage at least 1.5 m wide (no hard case of Section 5.3)."""
    world = load_world(name)
    ids = {w.landmark for w in world.walls}
    for other in ("office", *[n for n in OFFICE_LIKE if n != name]):
        assert ids.isdisjoint({w.landmark for w in load_world(other).walls}), other
    # the start area (the floor shrunk by START_INSET) stays one piece when shrunk further by
    # what a 1.5 m passage leaves: every door and corridor is at least 1.5 m wide
    starts = shapely.union_all([shapely.Polygon(r) for r in world.start_regions])
    narrow = starts.buffer(-(0.75 - START_INSET) + 1e-3, join_style="mitre")
    assert narrow.geom_type == "Polygon", f"{name} has a passage narrower than 1.5 m"
    goal = shapely.Polygon(world.goal)
    walls = shapely.union_all(wall_lines(world))
    assert walls.intersection(goal.exterior).length > 0.6 * goal.exterior.length  # a dead end
    assert len(world.walls) >= 40
