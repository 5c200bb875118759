"""Geometric validation: each rule reports the field, and the flood fill agrees with a plain BFS."""

from __future__ import annotations

import time
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.loading import load_world
from sim.validate import MAX_GRID_CELLS, _flood_fill, reachability, validate_world
from sim.world import Bounds, Pose, Wall, World

Segment = tuple[tuple[float, float], tuple[float, float]]


def box_walls(x0: float, y0: float, x1: float, y1: float) -> list[Segment]:
    return [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]


def make_world(
    walls: list[Segment],
    *,
    goal: list[tuple[float, float]] | None = None,
    starts: list[list[tuple[float, float]]] | None = None,
    test_starts: list[tuple[float, float, float]] = (),  # type: ignore[assignment]
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 10.0, 4.0),
) -> World:
    """A room 10 x 4 m by default: starts on the left, goal on the right."""
    return World(
        schema_version=1,
        name="test",
        bounds=Bounds(xmin=bounds[0], ymin=bounds[1], xmax=bounds[2], ymax=bounds[3]),
        landmarks=True,
        walls=[Wall(start=a, end=b, landmark=i) for i, (a, b) in enumerate(walls)],
        goal=goal or [(8.0, 1.0), (9.5, 1.0), (9.5, 3.0), (8.0, 3.0)],
        start_regions=starts or [[(0.5, 0.5), (3.0, 0.5), (3.0, 3.5), (0.5, 3.5)]],
        test_starts=[Pose(x=x, y=y, theta=t) for x, y, t in test_starts],
    )


ROOM = box_walls(0.0, 0.0, 10.0, 4.0)


def messages(world: World) -> list[str]:
    return [str(p) for p in validate_world(world)]


def test_plain_room_is_valid_and_reachable() -> None:
    world = make_world(ROOM, test_starts=[(1.0, 1.0, 0.0)])
    assert messages(world) == []
    reach = reachability(world)
    assert reach.reachable and reach.reached_share == 1.0 and reach.test_start_reached == (True,)


def test_zero_length_wall() -> None:
    world = make_world([*ROOM, ((5.0, 2.0), (5.0, 2.0))])
    assert "walls[4]: expected a wall at least 1e-06 m long, found 0 m" in messages(world)


def test_outside_bounds() -> None:
    world = make_world(ROOM, bounds=(0.0, 0.0, 9.0, 4.0), test_starts=[(9.5, 2.0, 0.0)])
    found = messages(world)
    assert (
        "walls[0].end: expected a point inside the bounds (x 0..9, y 0..4), found [10, 0]" in found
    )
    assert any(m.startswith("goal[1]: expected a point inside the bounds") for m in found)
    assert any(m.startswith("test_starts[0]: expected a point inside the bounds") for m in found)


def test_invalid_goal_polygon() -> None:
    bowtie = [(8.0, 1.0), (9.0, 3.0), (9.0, 1.0), (8.0, 3.0)]
    found = messages(make_world(ROOM, goal=bowtie))
    assert any(
        m.startswith("goal: expected a valid simple polygon, found an invalid one") for m in found
    )
    sliver = [(8.0, 1.0), (9.0, 1.0), (9.0, 1.0 + 1e-12)]
    found = messages(make_world(ROOM, goal=sliver))
    assert any(
        m.startswith("goal: expected a polygon with a positive area, found area 5") for m in found
    ), found


def test_wall_through_goal_but_not_along_its_edge() -> None:
    along_edge = make_world([*ROOM, ((8.0, 3.0), (9.5, 3.0))])
    assert messages(along_edge) == []
    through = make_world([*ROOM, ((8.5, 0.0), (8.5, 2.0))])
    assert any(
        m.startswith("walls[4]: expected no wall through the goal") for m in messages(through)
    )


def test_crossing_walls_must_be_split_but_touching_is_fine() -> None:
    crossing = make_world([*ROOM, ((5.0, 1.0), (5.0, 3.0)), ((4.0, 2.0), (6.0, 2.0))])
    found = messages(crossing)
    assert found == [
        "walls[4]: expected walls that meet only at their ends, found it crosses walls[5] at "
        "[5, 2] (split them where they cross)"
    ]
    t_junction = make_world([*ROOM, ((5.0, 0.0), (5.0, 2.0)), ((5.0, 2.0), (6.0, 2.0))])
    assert messages(t_junction) == []
    split = make_world(
        [
            *ROOM,
            ((5.0, 1.0), (5.0, 2.0)),
            ((5.0, 2.0), (5.0, 3.0)),
            ((4.0, 2.0), (5.0, 2.0)),
            ((5.0, 2.0), (6.0, 2.0)),
        ]
    )
    assert messages(split) == []


def test_near_t_junction_from_rounding_is_fine() -> None:
    # an end point that overshoots the other wall by 1e-9 m is a T-junction, not a crossing
    world = make_world([*ROOM, ((5.0, 1.0), (5.0, 3.0)), ((4.0, 2.0), (5.0 + 1e-9, 2.0))])
    assert messages(world) == []


def test_overlapping_walls() -> None:
    found = messages(make_world([*ROOM, ((2.0, 0.0), (4.0, 0.0))]))
    assert any("walls that do not overlap" in m and "walls[4]" in m for m in found), found


def test_start_region_without_room() -> None:
    # a start region squeezed into a 0.4 m gap between two walls
    walls = [*ROOM, ((4.0, 0.0), (4.0, 1.8)), ((4.4, 0.0), (4.4, 1.8))]
    starts = [
        [(0.5, 0.5), (3.0, 0.5), (3.0, 3.5), (0.5, 3.5)],
        [(4.1, 0.5), (4.3, 0.5), (4.3, 1.5)],
    ]
    found = messages(make_world(walls, starts=starts))
    expected = "start_regions[1]: expected room for a random start"
    assert any(m.startswith(expected) for m in found), found


def test_a_corridor_the_robot_fits_in_but_random_starts_do_not() -> None:
    """A 0.65 m corridor: the disc (0.25 m) fits, a random start (0.25 + 0.1 m from every
    wall) does not; it validated, and the run's starts never happened."""
    walls = [((0.0, 0.0), (10.0, 0.0)), ((10.0, 0.0), (10.0, 0.65)),
             ((10.0, 0.65), (0.0, 0.65)), ((0.0, 0.65), (0.0, 0.0))]
    world = make_world(walls, goal=[(8.0, 0.05), (9.9, 0.05), (9.9, 0.6), (8.0, 0.6)],
                       starts=[[(0.1, 0.05), (3.0, 0.05), (3.0, 0.6), (0.1, 0.6)]],
                       bounds=(0.0, 0.0, 10.0, 0.65))
    assert messages(world) == ["start_regions[0]: expected room for a random start (a point "
                               "0.35 m from every wall), found none"]
    assert validate_world(world, start_clearance=0.3) == []


def test_a_start_region_thinner_than_a_grid_cell_is_not_called_unreachable() -> None:
    """No cell centre fell inside a 3 cm strip of open floor: 'the goal unreachable from it'."""
    starts = [[(1.0, 1.5), (3.0, 1.5), (3.0, 1.53), (1.0, 1.53)]]
    assert messages(make_world(ROOM, starts=starts)) == []


def test_a_start_region_inside_the_goal() -> None:
    starts = [[(8.5, 1.5), (9.0, 1.5), (9.0, 2.5), (8.5, 2.5)]]
    found = messages(make_world(ROOM, starts=starts))
    assert found == ["start_regions[0]: expected a region outside the goal, found it lies "
                     "inside the goal (every episode would end at its first step)"]


def test_invalid_start_region() -> None:
    starts = [[(0.5, 0.5), (3.0, 3.5), (3.0, 0.5), (0.5, 3.5)]]
    found = messages(make_world(ROOM, starts=starts))
    assert any(m.startswith("start_regions[0]: expected a valid simple polygon") for m in found)


def test_test_start_clearance_and_goal() -> None:
    found = messages(make_world(ROOM, test_starts=[(0.1, 2.0, 0.0), (9.0, 2.0, 0.0)]))
    assert (
        "test_starts[0]: expected at least 0.25 m from every wall, found 0.1 m from walls[3]"
        in found
    )
    assert "test_starts[1]: expected a start outside the goal, found a start inside it" in found


def test_unreachable_goal_is_reported() -> None:
    world = make_world([*ROOM, ((6.0, 0.0), (6.0, 4.0))], test_starts=[(1.0, 1.0, 0.0)])
    found = messages(world)
    assert (
        "start_regions[0]: expected a region from which the robot can reach the goal, "
        "found the goal unreachable from it"
        in found
    )
    assert any(m.startswith("test_starts[0]: expected a start from which the goal") for m in found)
    assert not reachability(world).reachable


def test_gap_narrower_than_the_robot_blocks_it() -> None:
    # a 0.45 m door: the 0.5 m robot cannot pass; a 0.7 m door it can
    for door, passable in ((0.45, False), (0.7, True)):
        walls = [*ROOM, ((6.0, 0.0), (6.0, 2.0 - door / 2)), ((6.0, 2.0 + door / 2), (6.0, 4.0))]
        assert reachability(make_world(walls)).reachable is passable, door


def test_partly_cut_off_start_region() -> None:
    walls = [*ROOM, ((2.0, 0.0), (2.0, 4.0))]  # the left 2 m of the start region are sealed off
    found = messages(make_world(walls))
    assert any(
        m.startswith("start_regions[0]: expected every part the robot fits in connected")
        for m in found
    ), found


def test_goal_without_room_for_the_robot() -> None:
    walls = [*ROOM, ((8.0, 1.8), (9.5, 1.8)), ((8.0, 2.2), (9.5, 2.2))]  # a 0.4 m slot
    goal = [(8.2, 1.85), (9.3, 1.85), (9.3, 2.15), (8.2, 2.15)]
    found = messages(make_world(walls, goal=goal))
    assert any(m.startswith("goal: expected room for the robot disc") for m in found), found


def test_problems_are_capped_per_kind() -> None:
    walls = [*ROOM, *[((1.0 + 0.1 * i, 2.0), (1.0 + 0.1 * i, 2.0)) for i in range(30)]]
    found = messages(make_world(walls))
    assert len(found) == 21
    assert found[-1] == "walls: expected no more of these, found 10 more like the above"


def test_many_walls_stay_fast() -> None:
    # 5000 walls: a 10 x 8 m room whose upper half is full of short posts in rows
    posts: list[Segment] = []
    for i in range(4996):
        x, y = 0.5 + 0.11 * (i % 80), 4.5 + 0.05 * (i // 80)
        posts.append(((x, y), (x + 0.05, y)))
    world = make_world([*box_walls(0.0, 0.0, 10.0, 8.0), *posts], bounds=(0.0, 0.0, 10.0, 8.0))
    started = time.perf_counter()
    found = messages(world)
    elapsed = time.perf_counter() - started
    assert found == []
    assert elapsed < 20.0, f"validating 5000 walls took {elapsed:.1f} s"


def test_grid_is_capped_for_huge_bounds() -> None:
    walls = box_walls(-1000.0, -1000.0, 1000.0, 1000.0)
    world = make_world(
        walls,
        goal=[(900.0, 900.0), (950.0, 900.0), (950.0, 950.0)],
        starts=[[(-900.0, -900.0), (-800.0, -900.0), (-800.0, -800.0)]],
        bounds=(-1000.0, -1000.0, 1000.0, 1000.0),
    )
    reach = reachability(world)
    assert reach.reached.size <= MAX_GRID_CELLS
    assert reach.reachable


def plain_bfs(free: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    reached = np.zeros_like(free)
    queue = deque(zip(*np.nonzero(seeds & free), strict=True))
    for cell in queue:
        reached[cell] = True
    while queue:
        r, c = queue.popleft()
        for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if (
                0 <= rr < free.shape[0]
                and 0 <= cc < free.shape[1]
                and free[rr, cc]
                and not reached[rr, cc]
            ):
                reached[rr, cc] = True
                queue.append((rr, cc))
    return reached


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), st.integers(0, 2**32 - 1), st.floats(0.2, 0.9))
def test_flood_fill_matches_plain_bfs(ny: int, nx: int, seed: int, density: float) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((ny, nx)) < density
    seeds = rng.random((ny, nx)) < 0.1
    assert np.array_equal(_flood_fill(free, seeds), plain_bfs(free, seeds))


@pytest.mark.parametrize(
    ("name", "seal"), [("office", ((6.0, 8.3), (8.0, 8.3))), ("floor", ((14.0, 3.0), (16.0, 3.0)))]
)
def test_shipped_goal_sealed_off_is_unreachable(name: str, seal: Segment) -> None:
    world = load_world(name)
    assert validate_world(world) == []
    # a wall across the goal's dead end, meeting its side walls in T-junctions
    blocked = world.model_copy(
        update={"walls": [*world.walls, Wall(start=seal[0], end=seal[1], landmark=99_999)]}
    )
    found = [str(p) for p in validate_world(blocked)]
    assert any(
        m.startswith("start_regions[0]: expected a region from which the robot can reach")
        for m in found
    ), found
    assert not reachability(blocked).reachable
