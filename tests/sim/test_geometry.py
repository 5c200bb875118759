"""Geometry kernels (and their shapely twins) on hand-made cases with exact expectations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.kernels.geometry import (
    point_in_polygon,
    range_interval,
    ray_cast,
    segment_segment_distance2,
    shadow_interval,
    visible_intervals,
)
from sim.kernels.robot import collides
from sim.reference import reference_collides, reference_landmarks, reference_visible


def kernel_visible(walls: np.ndarray, pose: tuple[float, float], line_range: float) -> list:
    walls = np.asarray(walls, dtype=np.float64)
    n = len(walls)
    out_wall, out_t0, out_t1 = np.zeros(64, np.int64), np.zeros(64), np.zeros(64)
    count = visible_intervals(pose[0], pose[1], line_range, walls, np.arange(n), n,
                              out_wall, out_t0, out_t1, np.zeros((n, 2)))
    return [(int(out_wall[k]), float(out_t0[k]), float(out_t1[k])) for k in range(count)]


def reference_visible_at(walls: np.ndarray, pose: tuple[float, float], line_range: float) -> list:
    return reference_visible(np.asarray(walls, dtype=np.float64), np.array([*pose, 0.0]),
                             line_range)


BOTH_VISIBLE = pytest.mark.parametrize("visible", [kernel_visible, reference_visible_at],
                                       ids=["kernel", "reference"])


def assert_intervals(found: list, expected: list) -> None:
    assert [w for w, _, _ in found] == [w for w, _, _ in expected]
    for (_, t0, t1), (_, e0, e1) in zip(found, expected, strict=True):
        assert t0 == pytest.approx(e0, abs=1e-12)
        assert t1 == pytest.approx(e1, abs=1e-12)


# --- ray_cast ------------------------------------------------------------------------------
def test_ray_cast_nearest_wall_and_miss() -> None:
    walls = np.array([[3.0, -1.0, 3.0, 1.0], [2.0, -1.0, 2.0, 1.0]])
    everything = np.arange(2)
    assert ray_cast(0.0, 0.0, 1.0, 0.0, 10.0, walls, everything, 2) == (1, 2.0)
    assert ray_cast(0.0, 0.0, -1.0, 0.0, 10.0, walls, everything, 2) == (-1, 10.0)
    # out of range
    assert ray_cast(0.0, 0.0, 1.0, 0.0, 1.5, walls, everything, 2) == (-1, 1.5)
    # only candidates count
    assert ray_cast(0.0, 0.0, 1.0, 0.0, 10.0, walls, np.array([0]), 1) == (0, 3.0)


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_ray_cast_through_shared_corner_goes_to_lower_index(order: tuple[int, int]) -> None:
    pieces = [[2.0, 0.0, 2.0, 1.0], [2.0, 0.0, 2.0, -1.0]]
    walls = np.array([pieces[i] for i in order])
    assert ray_cast(0.0, 0.0, 1.0, 0.0, 5.0, walls, np.arange(2), 2) == (0, 2.0)
    ids, hits, distances = reference_landmarks(walls, np.array([10, 20]), np.zeros(3),
                                               np.array([0.0]), 5.0, np.zeros(1, bool))
    assert (ids[0], hits[0], distances[0]) == (10, 0, 2.0)


def test_ray_cast_oblique_distance() -> None:
    walls = np.array([[0.0, 2.0, 4.0, 2.0]])
    angle = math.radians(60)
    wall, distance = ray_cast(1.0, 0.0, math.cos(angle), math.sin(angle), 10.0, walls,
                              np.arange(1), 1)
    assert wall == 0
    assert distance == pytest.approx(2.0 / math.sin(angle), abs=1e-12)


# --- range_interval ------------------------------------------------------------------------
def test_range_interval_chord() -> None:
    t0, t1 = range_interval(0.0, 0.0, 2.0, -5.0, 1.0, 5.0, 1.0)
    assert t0 == pytest.approx((5 - math.sqrt(3)) / 10, abs=1e-14)
    assert t1 == pytest.approx((5 + math.sqrt(3)) / 10, abs=1e-14)


def test_range_interval_inside_and_outside() -> None:
    assert range_interval(0.0, 0.0, 2.0, -0.5, 0.0, 0.5, 0.5) == (0.0, 1.0)
    t0, t1 = range_interval(0.0, 0.0, 0.5, -5.0, 1.0, 5.0, 1.0)
    assert t0 >= t1
    # the disc only reaches the segment's first part
    t0, t1 = range_interval(0.0, 0.0, 1.0, 0.0, 0.0, 4.0, 0.0)
    assert (t0, t1) == (0.0, 0.25)


# --- shadows -------------------------------------------------------------------------------
def test_shadow_interval_simple() -> None:
    # viewer at the origin, A along y = 2 (x -2..2), occluder B along y = 1 (x 0..0.5);
    # orient = sign of cross(A0 - o, A1 - o) = sign(-8)
    h0, h1 = shadow_interval(0.0, 0.0, -2.0, 2.0, 2.0, 2.0, 0.0, 1.0, 0.5, 1.0, -1.0)
    assert (h0, h1) == pytest.approx((0.5, 0.75), abs=1e-14)


@BOTH_VISIBLE
def test_t_junction_in_front_hides_part_of_the_wall(visible) -> None:
    # B stands on A's interior (at x = 0) on the viewer's side; viewer at (1, 0).
    walls = [[-2.0, 2.0, 2.0, 2.0], [0.0, 1.0, 0.0, 2.0]]
    # B's near end (0, 1) projects from (1, 0) onto y = 2 at x = -1, i.e. t = 0.25
    assert_intervals(visible(walls, (1.0, 0.0), 10.0),
                     [(0, 0.0, 0.25), (0, 0.5, 1.0), (1, 0.0, 1.0)])


@BOTH_VISIBLE
def test_t_junction_behind_leaves_the_wall_whole(visible) -> None:
    # B stands on A's interior on the far side: A is seen whole, B not at all.
    walls = [[-2.0, 2.0, 2.0, 2.0], [0.0, 2.0, 0.0, 3.0]]
    assert_intervals(visible(walls, (1.0, 0.0), 10.0), [(0, 0.0, 1.0)])


@BOTH_VISIBLE
def test_t_junction_behind_with_generic_coordinates(visible) -> None:
    """Regression (found by the property test): B starts on A (rounded) and goes away from
    the viewer; the clipped occluder is a ~1e-15 m sliver, which must not split A in two."""
    a = [5.856331772760848, 3.512996718313301, 6.168776898535083, 3.8226403686787487]
    b = [6.119324222094627, 3.7736310995617495, 7.777391777656586, 5.068044489238245]
    found = visible([a, b], (3.782348220806049, 2.600328973470087), 4.0)
    of_a = [(t0, t1) for w, t0, t1 in found if w == 0]
    assert of_a == [pytest.approx((0.0, 1.0), abs=1e-12)]
    assert [w for w, _, _ in found] == [0, 1]  # B shows beyond A's end


@BOTH_VISIBLE
def test_shared_corner_hides_the_wall_behind(visible) -> None:
    # an L: A along y = 2 (x 0..2), B along x = 2 (y 2..4); the viewer at (3, 3) sees B,
    # and every sight line to A crosses B.
    walls = [[0.0, 2.0, 2.0, 2.0], [2.0, 2.0, 2.0, 4.0]]
    assert_intervals(visible(walls, (3.0, 3.0), 10.0), [(1, 0.0, 1.0)])


@BOTH_VISIBLE
def test_shared_corner_seen_from_inside(visible) -> None:
    walls = [[0.0, 2.0, 2.0, 2.0], [2.0, 2.0, 2.0, 0.0]]
    assert_intervals(visible(walls, (0.5, 0.5), 10.0), [(0, 0.0, 1.0), (1, 0.0, 1.0)])


@BOTH_VISIBLE
def test_edge_on_wall_is_not_seen(visible) -> None:
    walls = [[1.0, 0.0, 3.0, 0.0], [-1.0, 1.0, 1.0, 1.0]]
    assert_intervals(visible(walls, (0.0, 0.0), 10.0), [(1, 0.0, 1.0)])


@BOTH_VISIBLE
def test_range_cuts_the_wall(visible) -> None:
    walls = [[-5.0, 1.0, 5.0, 1.0]]
    t = math.sqrt(3) / 10
    assert_intervals(visible(walls, (0.0, 0.0), 2.0), [(0, 0.5 - t, 0.5 + t)])


# --- point_in_polygon ----------------------------------------------------------------------
def test_point_in_polygon_square_and_concave() -> None:
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert point_in_polygon(1.0, 1.0, square)
    assert not point_in_polygon(3.0, 1.0, square)
    assert not point_in_polygon(1.0, -0.1, square)
    ell = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]])
    assert point_in_polygon(0.5, 2.5, ell)
    assert point_in_polygon(2.5, 0.5, ell)
    assert not point_in_polygon(2.0, 2.0, ell)  # in the notch


# --- collision -----------------------------------------------------------------------------
THIN_WALL = np.array([[1.0, -1.0, 1.0, 1.0]])


@pytest.mark.parametrize("collide", [collides, reference_collides], ids=["kernel", "reference"])
@pytest.mark.parametrize(
    ("start", "end", "radius", "expected"),
    [
        ((0.0, 0.0), (2.0, 0.0), 0.1, True),  # both ends clear, the sweep goes through
        ((0.0, 0.0), (0.8, 0.0), 0.1, False),  # stops 0.2 short
        ((0.0, 0.0), (0.95, 0.0), 0.1, True),  # stops 0.05 short
        ((0.0, 1.2), (2.0, 1.2), 0.1, False),  # passes 0.2 beyond the wall's end
        ((0.0, 1.2), (2.0, 1.2), 0.25, True),
        ((0.8, 0.0), (0.8, 0.0), 0.1, False),  # turning on the spot
        ((0.95, 0.0), (0.95, 0.0), 0.1, True),
    ],
)
def test_collides_swept_disc(collide, start, end, radius, expected) -> None:
    assert collide(*start, *end, radius, THIN_WALL) is expected


def test_segment_distance() -> None:
    assert segment_segment_distance2(0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 2.0) == 1.0
    assert segment_segment_distance2(0.0, 0.0, 2.0, 2.0, 0.0, 2.0, 2.0, 0.0) == 0.0  # crossing
    assert segment_segment_distance2(0.0, 0.0, 1.0, 0.0, 4.0, 4.0, 5.0, 4.0) == 25.0
